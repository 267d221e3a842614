"""The one door to a results folder: every read, write and deletion rwp does in one passes here.

A results folder is input as soon as it exists: a user, a checkout or another tool may have
put links, pipes or edited files in it. So this module is the only code that opens a path
in one (a test holds the rest of the package to that), and it applies one set of rules:

- *Names* are relative, normalised and confined (:func:`parts_of`): an absolute name, ``..``,
  ``~`` or a NUL is refused (bad input), whatever the manifest or record it came from.
- *The walk*: each folder on the way is opened with ``O_NOFOLLOW | O_DIRECTORY`` relative
  to its parent's descriptor, the last component with ``O_NOFOLLOW | O_NONBLOCK``, and what
  was opened is checked with ``fstat``. No symbolic link is followed anywhere below the
  folder the user named, a named pipe or a device is never read, and there is no window
  between the check and the open. The folder the user named (``--out``, ``rwp report DIR``)
  is taken as named.
- *Reads* of a result file can carry the digest its manifest recorded
  (``read_bytes(name, digest=...)``): the bytes are hashed as read and refused if they differ.
- *Writes* go to a temporary file in the target's folder and are renamed into place, so a
  reader sees the old file or the new one; a folder is swapped in whole
  (:meth:`Folder.exchange`). Deletion (:meth:`Folder.remove`, :meth:`Folder.remove_tree`)
  never follows a link: a link is removed itself, never what it names.
- *Caches* (:class:`Cache`): an entry is a header with the SHA-256 of its content, then the
  content; an entry that cannot be read or whose digest differs is deleted and reported
  absent (recomputed by the caller), never trusted and never fatal.
- *Errors*: :class:`FolderError`, naming the file relative to the folder, with the exit
  status of the command line's error boundary: 2 for bad input (a name, a link, a pipe, a
  changed file), 1 for an input/output failure (a full disk, a permission).

The standard library has the pieces (``os.open`` with ``dir_fd``, ``os.fstat``,
``shutil.rmtree`` with ``dir_fd``) but no function combining them; these are those functions.
"""

from __future__ import annotations

import contextlib
import ctypes
import errno
import hashlib
import io
import os
import secrets
import shutil
import stat
from collections.abc import Iterator
from pathlib import Path, PurePosixPath
from typing import Any

#: Permissions of every file rwp writes (and of its folders), independent of the umask.
FILE_MODE = 0o644
DIR_MODE = 0o755
#: Exit statuses of :class:`FolderError` (the command line's table).
EXIT_BAD_INPUT = 2
EXIT_FAILED = 1

_DIR_FLAGS = os.O_RDONLY | os.O_DIRECTORY | os.O_NOFOLLOW | os.O_CLOEXEC
_FILE_FLAGS = os.O_RDONLY | os.O_NOFOLLOW | os.O_NONBLOCK | os.O_CLOEXEC
_RENAME_EXCHANGE = 2
#: ``errno`` values of an input/output failure (exit 1) rather than of a folder that cannot
#: be used as named (exit 2: no permission, read-only), as in ``rwp.cli.EXIT_TABLE``.
_IO_ERRNOS = frozenset(
    {errno.ENOSPC, errno.EDQUOT, errno.EFBIG, errno.EIO, errno.ENOMEM, errno.EMFILE, errno.ENFILE}
)


class FolderError(Exception):
    """A file of a results folder that rwp may not or could not use, in one line.

    Attributes
    ----------
    root : Path
        The results folder.
    name : str
        The file's name relative to ``root`` (as given, when the name itself is refused).
    reason : str
        Why, in words (``"is a symbolic link"``, ``"changed since it was written"`` ...).
    missing : bool
        The file (or a folder on its way) does not exist.
    exit_code : int
        2 for bad input, 1 for an input/output failure.
    """

    def __init__(
        self, root: Path | str, name: str, reason: str, *, missing: bool = False,
        exit_code: int = EXIT_BAD_INPUT,
    ) -> None:  # fmt: skip
        self.root = Path(root)
        self.name = name
        self.reason = reason
        self.missing = missing
        self.exit_code = exit_code
        super().__init__(f"{self.root / name if name else self.root}: {reason}")


def parts_of(name: object) -> tuple[str, ...]:
    """The components of a relative name, normalised (``a//b/./c`` -> ``a, b, c``).

    Raises
    ------
    ValueError
        ``name`` is not a string (or path), is absolute, starts with ``~``, holds ``..`` or a
        NUL: a name that could leave its folder.
    """
    if isinstance(name, PurePosixPath):
        name = name.as_posix()
    if not isinstance(name, str):
        raise ValueError(f"not a file name: {name!r}")
    if "\0" in name:
        raise ValueError("a file name holds a NUL character")
    if name.startswith(("/", "~")):
        raise ValueError(f"{name!r} is not a relative name")
    parts = tuple(p for p in name.split("/") if p not in ("", "."))
    if ".." in parts:
        raise ValueError(f"{name!r} leads out of its folder ('..')")
    return parts


def confined(name: object) -> str | None:
    """``name`` normalised if it is a relative name that stays in its folder, else None."""
    try:
        parts = parts_of(name)
    except ValueError:
        return None
    return "/".join(parts) or None


def sha256_bytes(data: bytes) -> str:
    """SHA-256 of ``data`` as hex."""
    return hashlib.sha256(data).hexdigest()


def _exchange_at(fa: int, a: str, fb: int, b: str) -> bool:
    """Exchange two names (each relative to its folder's descriptor) with ``renameat2``;
    False where unsupported."""
    try:
        renameat2 = ctypes.CDLL(None, use_errno=True).renameat2
    except (OSError, AttributeError):
        return False
    renameat2.argtypes = [ctypes.c_int, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p,
                          ctypes.c_uint]  # fmt: skip
    renameat2.restype = ctypes.c_int
    if renameat2(fa, os.fsencode(a), fb, os.fsencode(b), _RENAME_EXCHANGE) == 0:
        return True
    err = ctypes.get_errno()
    if err in (errno.ENOSYS, errno.EINVAL, errno.ENOTSUP, errno.EOPNOTSUPP):
        return False
    raise OSError(err, os.strerror(err), b)


def _kind_of(mode: int) -> str:
    """The kind of :meth:`Folder.kind` of an ``lstat`` mode."""
    if stat.S_ISLNK(mode):
        return "link"
    if stat.S_ISREG(mode):
        return "file"
    return "dir" if stat.S_ISDIR(mode) else "other"


class Folder:
    """A results folder (or a folder below it, :meth:`sub`), reached only through this door.

    ``root`` is the folder as the user named it; ``base`` (a relative name) a folder below
    it, walked like every other name (no link followed).
    """

    def __init__(self, root: Path | str, base: str = "") -> None:
        self.root = Path(root)
        try:
            self.base = parts_of(base)
        except ValueError as exc:
            raise FolderError(root, str(base), str(exc)) from None

    def __repr__(self) -> str:
        return f"Folder({str(self.root)!r}, {self.prefix!r})"

    @property
    def prefix(self) -> str:
        """``base`` as a relative name ('' for the folder itself)."""
        return "/".join(self.base)

    @property
    def path(self) -> Path:
        """The folder's path (for messages and for people; never opened by others)."""
        return self.root.joinpath(*self.base)

    def sub(self, name: str) -> Folder:
        """The folder ``name`` below this one (walked without following links)."""
        return Folder(self.root, "/".join((*self.base, *self._parts(name))))

    def label(self, name: str = "") -> str:
        """``name`` relative to the root folder."""
        return "/".join((*self.base, *self._parts(name)))

    # -- the walk ---------------------------------------------------------------------

    def _parts(self, name: object) -> tuple[str, ...]:
        try:
            return parts_of(name)
        except ValueError as exc:
            raise FolderError(self.root, "/".join((*self.base, str(name))), str(exc)) from None

    def _error(
        self, parts: tuple[str, ...], exc: OSError, dir_fd: int | None = None
    ) -> FolderError:
        """``exc`` of the name ``parts`` (from the root) as a :class:`FolderError`; ``dir_fd``:
        the descriptor of the folder holding the name's last component, to say what is there
        (a link, a file where a folder is expected) where the system says only ``ELOOP`` or
        ``ENOTDIR``."""
        label = "/".join(parts)
        if exc.errno == errno.ENOENT:
            return FolderError(self.root, label, "not found", missing=True)
        if exc.errno in (errno.ELOOP, errno.ENOTDIR, errno.EMLINK) and dir_fd is not None:
            try:
                mode = os.stat(parts[-1], dir_fd=dir_fd, follow_symlinks=False).st_mode
            except OSError:
                mode = 0
            if stat.S_ISLNK(mode):
                return FolderError(self.root, label, "is a symbolic link; rwp follows none "
                                   "in a results folder")  # fmt: skip
            if mode and not stat.S_ISDIR(mode):
                return FolderError(self.root, label, "is not a folder")
        if exc.errno in _IO_ERRNOS:
            return FolderError(self.root, label, exc.strerror or str(exc), exit_code=EXIT_FAILED)
        return FolderError(self.root, label, exc.strerror or str(exc))

    def _open_dir(self, parts: tuple[str, ...], create: bool = False) -> int:
        """A descriptor of the folder ``parts`` below the root (created where asked)."""
        try:
            if create:
                self.root.mkdir(parents=True, exist_ok=True)
            fd = os.open(self.root, os.O_RDONLY | os.O_DIRECTORY | os.O_CLOEXEC)
        except OSError as exc:
            raise self._error((), exc) from None
        walked: tuple[str, ...] = ()
        for part in (*self.base, *parts):
            walked = (*walked, part)
            try:
                try:
                    child = os.open(part, _DIR_FLAGS, dir_fd=fd)
                except FileNotFoundError:
                    if not create:
                        raise
                    try:
                        os.mkdir(part, DIR_MODE, dir_fd=fd)
                    except FileExistsError:
                        pass
                    child = os.open(part, _DIR_FLAGS, dir_fd=fd)
                    os.fchmod(child, DIR_MODE)
            except OSError as exc:
                error = self._error(walked, exc, fd)
                os.close(fd)
                raise error from None
            os.close(fd)
            fd = child
        return fd

    def _split(self, name: str) -> tuple[tuple[str, ...], str]:
        parts = self._parts(name)
        if not parts:
            raise FolderError(self.root, self.prefix, "a file name is needed, not the folder")
        return parts[:-1], parts[-1]

    def _open_file(self, name: str) -> int:
        """A read-only descriptor of the regular file ``name`` (no link on the way)."""
        parents, last = self._split(name)
        label = (*self.base, *parents, last)
        dfd = self._open_dir(parents)
        try:
            try:
                fd = os.open(last, _FILE_FLAGS, dir_fd=dfd)
            except OSError as exc:
                raise self._error(label, exc, dfd) from None
            info = os.fstat(fd)
            if not stat.S_ISREG(info.st_mode):
                os.close(fd)
                what = "a folder" if stat.S_ISDIR(info.st_mode) else "a pipe, a device or a socket"
                raise FolderError(self.root, "/".join(label),
                                  f"is {what}, not a regular file")  # fmt: skip
            os.set_blocking(fd, True)
            return fd
        finally:
            os.close(dfd)

    # -- reads ------------------------------------------------------------------------

    def kind(self, name: str = "") -> str | None:
        """``"file"``, ``"dir"``, ``"link"`` or ``"other"`` (a pipe, a device) for ``name``,
        None where it (or a folder on its way) does not exist.

        Raises
        ------
        FolderError
            A folder on the way is a link or not a folder.
        """
        parts = self._parts(name)
        if not parts:
            try:
                os.close(self._open_dir(()))
            except FolderError as exc:
                if exc.missing:
                    return None
                if exc.reason.startswith("is a symbolic link"):
                    return "link"
                raise
            return "dir"
        try:
            dfd = self._open_dir(parts[:-1])
        except FolderError as exc:
            if exc.missing:
                return None
            raise
        try:
            mode = os.stat(parts[-1], dir_fd=dfd, follow_symlinks=False).st_mode
        except FileNotFoundError:
            return None
        except OSError as exc:
            raise self._error((*self.base, *parts), exc) from None
        finally:
            os.close(dfd)
        return _kind_of(mode)

    def is_file(self, name: str) -> bool:
        """Whether ``name`` is a regular file reached without a link (a link, a pipe: False)."""
        try:
            return self.kind(name) == "file"
        except FolderError:
            return False

    def is_dir(self, name: str = "") -> bool:
        """Whether ``name`` is a folder reached without a link."""
        try:
            return self.kind(name) == "dir"
        except FolderError:
            return False

    def read_bytes(self, name: str, *, digest: str | None = None,
                   max_bytes: int | None = None) -> bytes:  # fmt: skip
        """The bytes of the regular file ``name``; checked against ``digest`` (SHA-256 hex,
        from a manifest) where given.

        Raises
        ------
        FolderError
            The name leaves the folder; the file or a folder on its way is a link, a pipe or
            missing (``missing``); it is larger than ``max_bytes``; or its digest differs.
        """
        fd = self._open_file(name)
        label = self.label(name)
        with os.fdopen(fd, "rb") as handle:
            if max_bytes is not None and os.fstat(handle.fileno()).st_size > max_bytes:
                raise FolderError(self.root, label, f"larger than {max_bytes} bytes")
            try:
                data = handle.read()
            except OSError as exc:
                raise self._error(tuple(label.split("/")), exc) from None
        if digest is not None and sha256_bytes(data) != digest:
            raise FolderError(self.root, label, "changed since it was written (its digest "
                              "differs from its manifest's); run the experiment again")  # fmt: skip
        return data

    def read_text(self, name: str, *, digest: str | None = None) -> str:
        """:meth:`read_bytes` decoded as UTF-8 (a bad byte: :class:`FolderError`)."""
        data = self.read_bytes(name, digest=digest)
        try:
            return data.decode("utf-8")
        except UnicodeDecodeError:
            raise FolderError(self.root, self.label(name), "is not UTF-8 text") from None

    def read_csv(self, name: str, *, digest: str | None = None, **options: Any) -> Any:
        """A pandas frame of the CSV file ``name`` (:meth:`read_bytes`; ``options`` go to
        ``pandas.read_csv``)."""
        import pandas as pd

        return pd.read_csv(io.BytesIO(self.read_bytes(name, digest=digest)), **options)

    def sha256(self, name: str) -> str:
        """SHA-256 of the regular file ``name`` (hex)."""
        with os.fdopen(self._open_file(name), "rb") as handle:
            return hashlib.file_digest(handle, "sha256").hexdigest()

    def entries(self, name: str = "") -> list[tuple[str, str]]:
        """``(entry, kind)`` of the folder ``name``, sorted (kinds as :meth:`kind`); empty
        where the folder does not exist."""
        try:
            fd = self._open_dir(self._parts(name))
        except FolderError as exc:
            if exc.missing:
                return []
            raise
        out = []
        try:
            with os.scandir(fd) as listing:
                for entry in listing:
                    try:
                        mode = entry.stat(follow_symlinks=False).st_mode
                    except FileNotFoundError:  # removed since it was listed
                        continue
                    out.append((entry.name, _kind_of(mode)))
        finally:
            os.close(fd)
        return sorted(out)

    def walk(self, name: str = "") -> Iterator[tuple[str, str]]:
        """``(relative name, kind)`` of everything below the folder ``name`` (relative to
        it), depth first and sorted; links and pipes are listed, never entered."""
        base = self._parts(name)
        for entry, kind in self.entries("/".join(base)):
            yield entry, kind
            if kind == "dir":
                for rel, sub in self.walk("/".join((*base, entry))):
                    yield f"{entry}/{rel}", sub

    # -- writes -----------------------------------------------------------------------

    def mkdir(self, name: str) -> None:
        """Make the folder ``name`` (and its parents) where absent; no link on the way."""
        os.close(self._open_dir(self._parts(name), create=True))

    def _temp(self, parents: tuple[str, ...], last: str) -> tuple[int, int, str]:
        """A new temporary file beside ``last`` in the folder ``parents`` (made where absent),
        owner-writable and readable by all: its descriptor, the folder's descriptor and its
        name. Never an existing file or a link (``O_EXCL | O_NOFOLLOW``)."""
        dfd = self._open_dir(parents, create=True)
        tmp = f".{last}.{os.getpid()}.{secrets.token_hex(4)}.tmp"
        try:
            fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL | os.O_NOFOLLOW | os.O_CLOEXEC,
                         FILE_MODE, dir_fd=dfd)  # fmt: skip
        except OSError as exc:
            error = self._error((*self.base, *parents, last), exc, dfd)
            os.close(dfd)
            raise error from None
        try:
            os.fchmod(fd, FILE_MODE)
        except OSError as exc:
            os.close(fd)
            with contextlib.suppress(OSError):
                os.unlink(tmp, dir_fd=dfd)
            os.close(dfd)
            raise self._error((*self.base, *parents, last), exc) from None
        return fd, dfd, tmp

    def write_bytes(self, name: str, data: bytes) -> None:
        """Write ``data`` as ``name``: a temporary file beside it, then a rename (its folders
        made where absent). An existing link at ``name`` is replaced, never written through."""
        parents, last = self._split(name)
        fd, dfd, tmp = self._temp(parents, last)
        try:
            with os.fdopen(fd, "wb") as handle:
                handle.write(data)
            os.replace(tmp, last, src_dir_fd=dfd, dst_dir_fd=dfd)
        except BaseException as exc:
            with contextlib.suppress(OSError):
                os.unlink(tmp, dir_fd=dfd)
            if isinstance(exc, OSError):
                raise self._error((*self.base, *parents, last), exc, dfd) from None
            raise
        finally:
            os.close(dfd)

    def write_text(self, name: str, text: str) -> None:
        """:meth:`write_bytes` of UTF-8 text (line ends kept as given)."""
        self.write_bytes(name, text.encode("utf-8"))

    def remove(self, name: str, *, missing_ok: bool = True) -> None:
        """Delete the file ``name`` (a link: the link itself, never what it names)."""
        parents, last = self._split(name)
        try:
            dfd = self._open_dir(parents)
        except FolderError as exc:
            if exc.missing and missing_ok:
                return
            raise
        try:
            os.unlink(last, dir_fd=dfd)
        except FileNotFoundError as exc:
            if not missing_ok:
                raise self._error((*self.base, *parents, last), exc) from None
        except OSError as exc:
            raise self._error((*self.base, *parents, last), exc, dfd) from None
        finally:
            os.close(dfd)

    def remove_tree(self, name: str) -> None:
        """Delete the folder ``name`` and everything in it, following no link (a link there is
        removed itself); absent: nothing to do."""
        parents, last = self._split(name)
        try:
            dfd = self._open_dir(parents)
        except FolderError as exc:
            if exc.missing:
                return
            raise
        try:
            mode = os.stat(last, dir_fd=dfd, follow_symlinks=False).st_mode
            if stat.S_ISDIR(mode):
                shutil.rmtree(last, dir_fd=dfd)
            else:
                os.unlink(last, dir_fd=dfd)
        except FileNotFoundError:
            pass
        except OSError as exc:
            raise self._error((*self.base, *parents, last), exc, dfd) from None
        finally:
            os.close(dfd)

    def _pair(self, a: str, b: str) -> tuple[int, str, str]:
        pa, la = self._split(a)
        pb, lb = self._split(b)
        if pa != pb:
            raise FolderError(self.root, self.label(b), "not in the folder of " + self.label(a))
        return self._open_dir(pa), la, lb

    def rename(self, a: str, b: str) -> None:
        """Rename ``a`` to ``b`` (names of one folder), replacing a file ``b``."""
        dfd, la, lb = self._pair(a, b)
        try:
            os.rename(la, lb, src_dir_fd=dfd, dst_dir_fd=dfd)
        except OSError as exc:
            raise self._error(tuple(self.label(a).split("/")), exc) from None
        finally:
            os.close(dfd)

    def move(self, a: str, b: str) -> None:
        """Rename ``a`` to ``b`` across folders of this one (each walked without links)."""
        pa, la = self._split(a)
        pb, lb = self._split(b)
        fa, fb = self._open_dir(pa), self._open_dir(pb, create=True)
        try:
            os.rename(la, lb, src_dir_fd=fa, dst_dir_fd=fb)
        except OSError as exc:
            raise self._error(tuple(self.label(a).split("/")), exc) from None
        finally:
            os.close(fa)
            os.close(fb)

    def exchange(self, a: str, b: str) -> bool:
        """Exchange ``a`` and ``b`` (folders or files anywhere below this one, each walked
        without links) atomically; False where the system cannot (then nothing is done)."""
        pa, la = self._split(a)
        pb, lb = self._split(b)
        fa = self._open_dir(pa)
        try:
            fb = self._open_dir(pb)
        except BaseException:
            os.close(fa)
            raise
        try:
            return _exchange_at(fa, la, fb, lb)
        except OSError as exc:
            raise self._error(tuple(self.label(b).split("/")), exc) from None
        finally:
            os.close(fa)
            os.close(fb)

    def open_write(self, name: str) -> _Writer:
        """A binary file to stream ``name`` into: a temporary file beside it, renamed into
        place when closed without error (removed on an error); for writers that take a file
        object (CSV blocks, Parquet row groups)."""
        parents, last = self._split(name)
        fd, dfd, tmp = self._temp(parents, last)
        return _Writer(fd, dfd, tmp, last)

    def open_read(self, name: str) -> io.BufferedReader:
        """A binary file of the regular file ``name`` for a reader that takes a file object
        (Parquet); no link on the way, checked with ``fstat``."""
        return os.fdopen(self._open_file(name), "rb")

    def open_lock(self, name: str) -> int:
        """A read-write descriptor of the regular file ``name``, created where absent (for
        ``flock``); a link or a pipe there is refused, never truncated."""
        parents, last = self._split(name)
        dfd = self._open_dir(parents, create=True)
        try:
            try:
                fd = os.open(last, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_NONBLOCK
                             | os.O_CLOEXEC, FILE_MODE, dir_fd=dfd)  # fmt: skip
            except OSError as exc:
                raise self._error((*self.base, *parents, last), exc, dfd) from None
            if not stat.S_ISREG(os.fstat(fd).st_mode):
                os.close(fd)
                raise FolderError(self.root, self.label(name), "is not a regular file")
            os.set_blocking(fd, True)
            return fd
        finally:
            os.close(dfd)


class _Writer(io.FileIO):
    """The file of :meth:`Folder.open_write`: renamed into place on :meth:`close`."""

    def __init__(self, fd: int, dir_fd: int, tmp: str, final: str) -> None:
        super().__init__(fd, "wb", closefd=True)
        self._dir_fd, self._tmp, self._final = dir_fd, tmp, final
        self.failed = False

    def close(self) -> None:
        if self.closed:
            return
        try:
            super().close()
            if self.failed:
                os.unlink(self._tmp, dir_fd=self._dir_fd)
            else:
                os.replace(self._tmp, self._final, src_dir_fd=self._dir_fd,
                           dst_dir_fd=self._dir_fd)  # fmt: skip
        finally:
            os.close(self._dir_fd)

    def __exit__(self, exc_type: Any, *rest: Any) -> None:
        self.failed = self.failed or exc_type is not None
        self.close()


def at(path: Path | str) -> Folder:
    """The folder ``path`` as a :class:`Folder` whose last component is walked like every
    name below it (a link there is refused): ``Folder(path.parent, path.name)``."""
    path = Path(path)
    if path.name in ("", ".", ".."):
        return Folder(path)
    return Folder(path.parent, path.name)


#: First bytes of a cache entry; the SHA-256 of the content follows, then a newline.
CACHE_MAGIC = b"rwp-cache-1 sha256="


class Cache:
    """Entries ``<folder>/<key><suffix>``: the header :data:`CACHE_MAGIC`, the SHA-256 of the
    content and a newline, then the content. :meth:`get` returns the content only where the
    digest matches; an entry that cannot be read, is malformed, does not match or is larger
    than ``max_bytes`` (64 MiB by default: not even read) is deleted and reported absent, so
    the caller computes it again. Never fatal: a failed write is skipped."""

    def __init__(self, folder: Folder, suffix: str = ".entry", max_bytes: int = 64 * 2**20):
        self.folder = folder
        self.suffix = suffix
        self.max_bytes = max_bytes

    def _name(self, key: str) -> str | None:
        name = f"{key}{self.suffix}"
        return name if confined(name) == name and "/" not in name else None

    def get(self, key: str) -> bytes | None:
        """The content stored under ``key``, or None (absent, unreadable or corrupt)."""
        name = self._name(key)
        if name is None:
            return None
        try:
            data = self.folder.read_bytes(name, max_bytes=self.max_bytes)
        except FolderError as exc:
            if not exc.missing:
                self._drop(name)
            return None
        head, sep, content = data.partition(b"\n")
        if not (sep and head.startswith(CACHE_MAGIC)) or head[len(CACHE_MAGIC):] != (
            sha256_bytes(content).encode("ascii")
        ):
            self._drop(name)
            return None
        return content

    def put(self, key: str, content: bytes) -> None:
        """Store ``content`` under ``key`` (staged and renamed); a failure is skipped."""
        name = self._name(key)
        if name is None:
            return
        header = CACHE_MAGIC + sha256_bytes(content).encode("ascii") + b"\n"
        try:
            self.folder.write_bytes(name, header + content)
        except FolderError:
            pass

    def _drop(self, name: str) -> None:
        try:
            self.folder.remove(name)
        except FolderError:
            pass
