"""Atomic writes of result files and of whole experiment folders.

A single file is written to a temporary name beside it and renamed into place
(:func:`write_bytes_atomic`), so a reader sees the old file or the new one, never a part.

An experiment folder ``<root>/<name>/`` is built complete in a staging folder under
``<root>/.cache/`` (same file system) and then swapped in (:class:`Staging`). On Linux the
swap is one ``renameat2(RENAME_EXCHANGE)`` call, so ``<root>/<name>`` always names a complete
folder, old or new. Where that call is missing, the swap is two renames; a process killed
between them leaves the old folder under ``.cache/`` and :func:`recover` (run at the start of
every run) moves it back. A staging folder left by a killed process is removed by
:func:`recover` once its process is gone. Nothing here fsyncs: the guarantee is against
interrupted processes (SIGINT, SIGKILL), not against power loss.
"""

from __future__ import annotations

import ctypes
import errno
import os
import re
import secrets
import shutil
from pathlib import Path
from types import TracebackType

CACHE_DIR = ".cache"
_STAGING = "staging"
_OLD = "old"
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_ENTRY = re.compile(r"^(?P<name>.+)-(?P<pid>\d+)-[0-9a-f]+$")


def write_bytes_atomic(path: Path | str, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        with open(tmp, "wb") as handle:
            handle.write(data)
        os.replace(tmp, path)
    except BaseException:
        tmp.unlink(missing_ok=True)
        raise


def write_text_atomic(path: Path | str, text: str) -> None:
    """:func:`write_bytes_atomic` for UTF-8 text (``\\n`` line ends kept as given)."""
    write_bytes_atomic(path, text.encode("utf-8"))


def _exchange(a: Path, b: Path) -> bool:
    """Atomically exchange two paths with ``renameat2``; False where unsupported."""
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        renameat2 = libc.renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_int,
        ctypes.c_char_p,
        ctypes.c_uint,
    ]
    renameat2.restype = ctypes.c_int
    result = renameat2(_AT_FDCWD, os.fsencode(a), _AT_FDCWD, os.fsencode(b), _RENAME_EXCHANGE)
    if result == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), str(b))


def _token(name: str) -> str:
    return f"{name}-{os.getpid()}-{secrets.token_hex(4)}"


def swap_in(staged: Path, final: Path) -> None:
    """Replace the folder ``final`` by the complete folder ``staged`` (see module docs)."""
    if not final.exists():
        os.rename(staged, final)
        return
    if _exchange(staged, final):
        shutil.rmtree(staged)  # now holds the previous results
        return
    old = final.parent / CACHE_DIR / _OLD / _token(final.name)
    old.parent.mkdir(parents=True, exist_ok=True)
    os.rename(final, old)
    os.rename(staged, final)
    shutil.rmtree(old)


def _alive(pid: int) -> bool:
    if pid == os.getpid():
        return True
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        return True
    return True


def recover(root: Path | str) -> None:
    """Undo what an interrupted run left under ``<root>/.cache/`` (see module docs)."""
    root = Path(root)
    old_dir = root / CACHE_DIR / _OLD
    for entry in sorted(old_dir.glob("*")) if old_dir.is_dir() else []:
        match = _ENTRY.match(entry.name)
        if match is None or _alive(int(match["pid"])):
            continue
        target = root / match["name"]
        if not target.exists():
            os.rename(entry, target)
        else:
            shutil.rmtree(entry, ignore_errors=True)
    staging_dir = root / CACHE_DIR / _STAGING
    for entry in sorted(staging_dir.glob("*")) if staging_dir.is_dir() else []:
        match = _ENTRY.match(entry.name)
        if match is not None and not _alive(int(match["pid"])):
            shutil.rmtree(entry, ignore_errors=True)


class Staging:
    """Build ``<root>/<name>/`` in a staging folder; :meth:`commit` swaps it in.

    Used as a context manager: on an exception (or without :meth:`commit`) the staging
    folder is removed and ``<root>/<name>/`` is left as it was.
    """

    def __init__(self, root: Path | str, name: str) -> None:
        if not _NAME.match(name):
            raise ValueError(f"not a valid experiment folder name: {name!r}")
        self.root = Path(root)
        self.name = name
        self.final = self.root / name
        self.dir = self.root / CACHE_DIR / _STAGING / _token(name)
        self.committed = False

    def __enter__(self) -> Staging:
        self.dir.mkdir(parents=True)
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if not self.committed:
            shutil.rmtree(self.dir, ignore_errors=True)

    def path(self, relative: str) -> Path:
        """Path of a file inside the staging folder (its parents created)."""
        target = self.dir / relative
        target.parent.mkdir(parents=True, exist_ok=True)
        return target

    def write_bytes(self, relative: str, data: bytes) -> None:
        write_bytes_atomic(self.path(relative), data)

    def write_text(self, relative: str, text: str) -> None:
        write_text_atomic(self.path(relative), text)

    def commit(self) -> Path:
        """Swap the staged folder in as ``<root>/<name>/``."""
        swap_in(self.dir, self.final)
        self.committed = True
        return self.final
