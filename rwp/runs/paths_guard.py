"""Reading only what rwp made: regular files, by relative names inside a folder.

Every result file rwp reads is opened by :func:`open_regular` (``O_NOFOLLOW``: a symbolic
link is refused, not followed; ``O_NONBLOCK``: a named pipe or a device cannot block the
open; then ``fstat``: what was opened is what is checked), and every name read from a
manifest or a record is resolved by :func:`inside` (a relative name that stays inside its
folder, no link on the way). The standard library has the pieces (``os.open`` flags,
``os.fstat``) but no function that combines them; these are those functions.
"""

from __future__ import annotations

import errno
import hashlib
import os
import stat
from pathlib import Path


def open_regular(path: Path | str) -> int:
    """A read-only descriptor of ``path``, which must be a regular file, not a symbolic link.

    Opened with ``O_NOFOLLOW`` (a link is refused, not followed) and ``O_NONBLOCK`` (a named
    pipe or a device does not block the open), then checked with ``fstat``: what is opened is
    what is checked, so the file cannot be swapped in between.

    Raises
    ------
    OSError
        ``ELOOP`` for a symbolic link, ``EINVAL`` ("not a regular file") for anything else
        that is not a regular file, or the error of the open.
    """
    fd = os.open(path, os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC)
    try:
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            raise OSError(errno.EINVAL, "not a regular file", str(path))
        os.set_blocking(fd, True)
    except BaseException:
        os.close(fd)
        raise
    return fd


def read_bytes_regular(path: Path | str) -> bytes:
    """The bytes of ``path``, a regular file and not a symbolic link (:func:`open_regular`)."""
    with os.fdopen(open_regular(path), "rb") as handle:
        return handle.read()


def sha256_of(path: Path | str) -> str:
    """SHA-256 of the regular file ``path`` (a link, a pipe or a device: OSError)."""
    digest = hashlib.sha256()
    with os.fdopen(open_regular(path), "rb") as handle:
        for block in iter(lambda: handle.read(1 << 20), b""):
            digest.update(block)
    return digest.hexdigest()


def inside(root: Path | str, relative: object) -> Path | None:
    """``<root>/<relative>`` if ``relative`` is a relative name that stays inside ``root``
    (no absolute path, no ``..``, no symbolic link on the way), else None."""
    if not isinstance(relative, str) or not relative or "\0" in relative:
        return None
    rel = Path(relative)
    if rel.is_absolute() or ".." in rel.parts or relative.startswith("~"):
        return None
    base = Path(root)
    target = base / rel
    here = base
    for part in rel.parts[:-1]:
        here = here / part
        if os.path.islink(here):
            return None
    try:
        if not target.resolve().is_relative_to(base.resolve()):
            return None
    except (OSError, RuntimeError):
        return None
    return target
