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

rwp replaces only what it wrote itself: :func:`replace_problem` says why ``<root>/<name>``
may not be replaced — a reserved name (the report's files and figures, the claims table,
the cache), a symbolic link, a file, or a folder that is not an experiment folder written by
rwp (its ``manifest.json`` names it and lists every file in it). Every file is written with
one permission policy, :data:`FILE_MODE` (folders :data:`DIR_MODE`), whatever the umask.
:class:`OutputLock` keeps two runs from writing to the same results folder at once.
"""

from __future__ import annotations

import ctypes
import errno
import fcntl
import json
import os
import re
import secrets
import shutil
import stat
from pathlib import Path
from types import TracebackType

from rwp.runs.paths_guard import (  # noqa: F401 - re-exported: the store's readers
    inside,
    open_regular,
    read_bytes_regular,
    sha256_of,
)

CACHE_DIR = ".cache"
_STAGING = "staging"
_OLD = "old"
_AT_FDCWD = -100
_RENAME_EXCHANGE = 2
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_ENTRY = re.compile(r"^(?P<name>.+)-(?P<pid>\d+)-[0-9a-f]+$")

#: Permissions of every file rwp writes (and of its folders), independent of the umask.
FILE_MODE = 0o644
DIR_MODE = 0o755
#: Names at the top of a results folder that belong to the report, the claims check or the
#: cache: never an experiment folder (compared case-insensitively).
RESERVED_NAMES = frozenset(
    {
        CACHE_DIR,
        "figures",
        "REPORT.md",
        "report.html",
        "claims.csv",
        "claims.yaml",
        "deviations.yaml",
        "claims",
        "deviations",
    }
)
#: Files of an experiment folder whose manifest predates the ``files`` digests.
_LEGACY_FILES = frozenset(
    {
        "manifest.json",
        "provenance.json",
        "run.log",
        "summary.json",
        "metrics.csv",
        "trajectories.csv",
    }  # fmt: skip
)
#: Files written into an experiment folder but not listed in the manifest's digests.
UNLISTED = frozenset({"manifest.json", "run.log"})


class RunError(Exception):
    """An experiment cannot run with the inputs it was given (one-line message)."""


def valid_name(name: str) -> bool:
    """Whether ``name`` can name an experiment folder: ASCII letters, digits, ``_.-``,
    starting with a letter or digit (no spaces, no path separators, no leading dash)."""
    return bool(_NAME.fullmatch(name))


def reserved_name(name: str) -> bool:
    """Whether ``name`` is reserved at the top of a results folder (:data:`RESERVED_NAMES`)."""
    return name.casefold() in {n.casefold() for n in RESERVED_NAMES}


def digested_file(folder: Path | str, name: str) -> Path:
    """The file ``name`` of the experiment folder ``folder``, if it is one of the outputs its
    ``manifest.json`` digests and it still has that digest: what a report may embed.

    Raises
    ------
    RunError
        ``name`` is not a relative name inside the folder, is not among the digested
        outputs, is not a regular file (a link, a pipe) or changed since it was written.
    """
    folder = Path(folder)
    manifest = read_manifest(folder)
    files = manifest.get("files") if manifest is not None else None
    path = inside(folder, name)
    if path is None or not isinstance(files, dict) or name not in files:
        raise RunError(
            f"{folder / str(name)}: not among the digested outputs of {folder}/manifest.json; "
            "run the experiment again"
        )
    try:
        actual = sha256_of(path)
    except OSError as exc:
        raise RunError(f"{path}: cannot be read ({exc.strerror or exc})") from None
    if actual != files[name]:
        raise RunError(f"{path}: changed since it was written; run the experiment again")
    return path


def embedded_file(root: Path | str, relative: str) -> Path:
    """A file of the results folder ``root`` that a report may embed: ``<experiment>/<name>``
    among that experiment's digested outputs (:func:`digested_file`), or a regular file of
    the report's own ``figures/`` folder. Nothing outside ``root`` (an absolute name, ``..``,
    a symbolic link) is ever returned.

    Raises
    ------
    RunError
        Anything else (one line naming the file).
    """
    root = Path(root)
    path = inside(root, relative)
    parts = Path(relative).parts if isinstance(relative, str) else ()
    if path is None or len(parts) < 2:
        raise RunError(f"{root / str(relative)}: not a file of {root}; not embedded")
    if parts[0] == "figures":
        try:
            os.close(open_regular(path))
        except OSError as exc:
            raise RunError(f"{path}: cannot be embedded ({exc.strerror or exc})") from None
        return path
    return digested_file(root / parts[0], Path(*parts[1:]).as_posix())


def read_manifest(folder: Path) -> dict | None:
    """The folder's ``manifest.json`` as a dict, or None if missing, not a regular file or
    unreadable."""
    path = Path(folder) / "manifest.json"
    try:
        data = json.loads(read_bytes_regular(path).decode("utf-8"))
    except (OSError, ValueError, RecursionError):
        return None
    return data if isinstance(data, dict) else None


def manifest_files(manifest: dict) -> set[str]:
    """Every file a manifest accounts for: its digests, or (older manifests) its tables,
    figures and the fixed file names."""
    files = manifest.get("files")
    if isinstance(files, dict):
        return set(files) | UNLISTED
    known = set(_LEGACY_FILES)
    for key in ("tables", "figures"):
        for entry in manifest.get(key) or []:
            if isinstance(entry, dict):
                known.update(str(entry[k]) for k in ("file", "svg") if entry.get(k))
    return known


def replace_problem(root: Path | str, name: str) -> str | None:
    """Why ``<root>/<name>`` may not be replaced by an experiment folder, or None if it may.

    It may if it does not exist, or if it is a real folder whose ``manifest.json`` was
    written by rwp for ``name`` and accounts for every entry of the folder.
    """
    final = Path(root) / name
    if reserved_name(name):
        return f"{final}: {name!r} is a reserved name in a results folder; rename the spec"
    try:
        info = os.lstat(final)
    except FileNotFoundError:
        return None
    except OSError as exc:
        return f"{final}: cannot inspect: {exc.strerror or exc}"
    if stat.S_ISLNK(info.st_mode):
        return f"{final}: is a symbolic link; rwp replaces only folders it wrote itself"
    if not stat.S_ISDIR(info.st_mode):
        return f"{final}: is a file, not an experiment folder; rwp leaves it alone"
    manifest = read_manifest(final)
    if manifest is None or manifest.get("name") != name:
        return (
            f"{final}: not an experiment folder written by rwp (no manifest.json naming "
            f"{name!r}); move it away or choose another --out"
        )
    known = manifest_files(manifest)
    foreign = []
    for folder, dirs, files in os.walk(final):
        base = Path(folder).relative_to(final)
        for entry in [*dirs, *files]:
            path = Path(folder) / entry
            relative = (base / entry).as_posix()
            if path.is_symlink() or (entry in files and relative not in known):
                foreign.append(relative)
    if foreign:
        shown = ", ".join(sorted(foreign)[:3]) + (" ..." if len(foreign) > 3 else "")
        return (
            f"{final}: holds files rwp did not write ({shown}); move them away or choose "
            "another --out"
        )
    return None


def write_bytes_atomic(path: Path | str, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    tmp = path.with_name(f".{path.name}.{os.getpid()}.{secrets.token_hex(4)}.tmp")
    try:
        fd = os.open(tmp, os.O_WRONLY | os.O_CREAT | os.O_EXCL, FILE_MODE)
        with os.fdopen(fd, "wb") as handle:
            os.fchmod(handle.fileno(), FILE_MODE)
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
    """Replace the folder ``final`` by the complete folder ``staged`` (see module docs).

    Raises
    ------
    RunError
        If ``final`` may not be replaced (:func:`replace_problem`); nothing is touched.
    """
    problem = replace_problem(final.parent, final.name)
    if problem:
        raise RunError(problem)
    os.chmod(staged, DIR_MODE)
    if not os.path.lexists(final):
        os.rename(staged, final)
        return
    if _exchange(staged, final):
        shutil.rmtree(staged)  # now holds the previous results
        return
    old = final.parent / CACHE_DIR / _OLD / _token(final.name)
    problem = cache_problem(final.parent)
    if problem:
        raise RunError(problem)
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


def cache_problem(root: Path | str) -> str | None:
    """Why ``<root>/.cache`` (or its ``staging``, ``old`` or ``lock``) cannot be used: a
    symbolic link, or not a folder (a regular file for the lock); None if it can (or is
    absent). A link there would make rwp write, move or delete outside the results folder."""
    cache = Path(root) / CACHE_DIR
    for path, folder in ((cache, True), (cache / _STAGING, True), (cache / _OLD, True),
                         (cache / "lock", False)):  # fmt: skip
        try:
            mode = os.lstat(path).st_mode
        except FileNotFoundError:
            continue
        except OSError as exc:
            return f"{path}: cannot inspect: {exc.strerror or exc}"
        if stat.S_ISLNK(mode):
            return f"{path}: is a symbolic link; remove it (rwp makes its cache folder itself)"
        if folder and not stat.S_ISDIR(mode):
            return f"{path}: is not a folder; remove it (rwp makes its cache folder itself)"
        if not folder and not stat.S_ISREG(mode):
            return f"{path}: is not a regular file; remove it (rwp makes its lock itself)"
    return None


def recover(root: Path | str) -> None:
    """Undo what an interrupted run left under ``<root>/.cache/`` (see module docs); a cache
    folder that is not rwp's own (:func:`cache_problem`) is refused, not followed.

    Raises
    ------
    RunError
        :func:`cache_problem`.
    """
    root = Path(root)
    problem = cache_problem(root)
    if problem:
        raise RunError(problem)
    old_dir = root / CACHE_DIR / _OLD
    for entry in sorted(old_dir.glob("*")) if old_dir.is_dir() else []:
        match = _ENTRY.match(entry.name)
        if match is None or entry.is_symlink() or _alive(int(match["pid"])):
            continue
        target = root / match["name"]
        if not valid_name(match["name"]) or reserved_name(match["name"]):
            continue
        if not os.path.lexists(target):
            os.rename(entry, target)
        else:
            shutil.rmtree(entry, ignore_errors=True)
    staging_dir = root / CACHE_DIR / _STAGING
    for entry in sorted(staging_dir.glob("*")) if staging_dir.is_dir() else []:
        match = _ENTRY.match(entry.name)
        if match is None or _alive(int(match["pid"])):
            continue
        if entry.is_symlink():
            entry.unlink()  # the link only, never what it names
        else:
            shutil.rmtree(entry, ignore_errors=True)


class Staging:
    """Build ``<root>/<name>/`` in a staging folder; :meth:`commit` swaps it in.

    Used as a context manager: on an exception (or without :meth:`commit`) the staging
    folder is removed and ``<root>/<name>/`` is left as it was.
    """

    def __init__(self, root: Path | str, name: str) -> None:
        if not valid_name(name):
            raise ValueError(f"not a valid experiment folder name: {name!r}")
        self.root = Path(root)
        self.name = name
        self.final = self.root / name
        self.dir = self.root / CACHE_DIR / _STAGING / _token(name)
        self.committed = False

    def __enter__(self) -> Staging:
        problem = cache_problem(self.root)
        if problem:
            raise RunError(problem)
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

    def digests(self) -> dict[str, str]:
        """SHA-256 of every file staged so far (relative POSIX path -> hex), except
        :data:`UNLISTED`; what ``manifest.json`` records and the cache verifies."""
        found = {}
        for path in sorted(p for p in self.dir.rglob("*") if p.is_file()):
            relative = path.relative_to(self.dir).as_posix()
            if relative not in UNLISTED:
                found[relative] = sha256_of(path)
        return found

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


class OutputLock:
    """An exclusive lock on a results folder (``<root>/.cache/lock``, ``flock``).

    Held while experiments are written, so that two runs into one folder do not race; a
    second run fails at once with :class:`RunError` naming the process that holds it.
    The lock goes with the process (also when it is killed).
    """

    def __init__(self, root: Path | str) -> None:
        self.path = Path(root) / CACHE_DIR / "lock"
        self._fd: int | None = None

    def __enter__(self) -> OutputLock:
        root = self.path.parent.parent
        problem = cache_problem(root)
        if problem:
            raise RunError(problem)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        problem = cache_problem(root)  # made by another process meanwhile
        if problem:
            raise RunError(problem)
        # O_NOFOLLOW: a link planted at the lock's name is refused, never truncated
        try:
            fd = os.open(
                self.path, os.O_RDWR | os.O_CREAT | os.O_NOFOLLOW | os.O_CLOEXEC, FILE_MODE
            )
        except OSError as exc:
            if exc.errno == errno.ELOOP:
                raise RunError(f"{self.path}: is a symbolic link; remove it") from None
            raise
        if not stat.S_ISREG(os.fstat(fd).st_mode):
            os.close(fd)
            raise RunError(f"{self.path}: is not a regular file; remove it")
        try:
            fcntl.flock(fd, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            holder = os.read(fd, 32).decode("ascii", "replace").strip() or "another process"
            os.close(fd)
            raise RunError(
                f"{self.path.parent.parent}: another rwp run (pid {holder}) is writing "
                "there; wait for it to finish or choose another --out"
            ) from None
        os.ftruncate(fd, 0)
        os.write(fd, str(os.getpid()).encode("ascii"))
        self._fd = fd
        return self

    def descriptors(self) -> tuple[int, ...]:
        """The descriptor that holds the lock (for a forked worker to close)."""
        return () if self._fd is None else (self._fd,)

    def __exit__(self, *exc: object) -> None:
        if self._fd is not None:
            os.close(self._fd)
            self._fd = None
