"""Atomic writes of result files and of whole experiment folders, through the door.

Every file operation here goes through :mod:`rwp.folder` (names confined to the results
folder, no link followed on any path, regular files only). A single file is written to a
temporary name beside it and renamed into place (:func:`write_bytes_atomic`), so a reader
sees the old file or the new one, never a part. An experiment's file is read for use
(:func:`result_bytes`, :func:`digested_bytes`) with the digest its ``manifest.json`` records.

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

import errno
import fcntl
import json
import os
import re
import secrets
from pathlib import Path
from types import TracebackType
from typing import Any

from rwp import folder as door
from rwp.folder import DIR_MODE, FILE_MODE, Folder, FolderError  # noqa: F401 - re-exported

CACHE_DIR = ".cache"
_STAGING = "staging"
_OLD = "old"
_NAME = re.compile(r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")
_ENTRY = re.compile(r"^(?P<name>.+)-(?P<pid>\d+)-[0-9a-f]+$")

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


def _fail(exc: FolderError) -> RunError:
    return RunError(str(exc))


def inside(root: Path | str, relative: object) -> Path | None:
    """``<root>/<relative>`` if ``relative`` is a relative name that stays inside ``root``
    with no link on the way (:func:`rwp.folder.confined`, :meth:`rwp.folder.Folder.kind`),
    else None. For messages and for callers that pass the name on to the door."""
    name = door.confined(relative)
    if name is None:
        return None
    parents = name.rpartition("/")[0]
    try:
        if parents and Folder(root).kind(parents) not in ("dir", None):
            return None
        Folder(root).kind(name)
    except FolderError:
        return None
    return Path(root) / name


def read_bytes_regular(path: Path | str) -> bytes:
    """The bytes of the regular file ``path`` (its last component not a link; the door).

    Raises
    ------
    OSError
        ``ENOENT`` where missing, ``EINVAL`` for a link, a pipe or anything refused.
    """
    path = Path(path)
    try:
        return Folder(path.parent).read_bytes(path.name)
    except FolderError as exc:
        raise _as_os_error(exc, path) from None


def sha256_of(path: Path | str) -> str:
    """SHA-256 of the regular file ``path`` (a link, a pipe or a device: OSError)."""
    path = Path(path)
    try:
        return Folder(path.parent).sha256(path.name)
    except FolderError as exc:
        raise _as_os_error(exc, path) from None


def _as_os_error(exc: FolderError, path: Path) -> OSError:
    """The door's refusal of ``path`` as the OSError callers of a plain file read expect:
    ``ENOENT`` (FileNotFoundError) where missing, else ``EINVAL``."""
    code = errno.ENOENT if exc.missing else errno.EINVAL
    return (FileNotFoundError if exc.missing else OSError)(code, exc.reason, str(path))


def experiment_digests(folder: Folder) -> dict[str, str] | None:
    """``files`` of the experiment folder's ``manifest.json`` (relative name -> SHA-256),
    None where the manifest is unreadable or lists none."""
    manifest = read_manifest(folder)
    files = manifest.get("files") if manifest is not None else None
    return files if isinstance(files, dict) else None


def digested_bytes(folder: Path | str | Folder, name: str) -> bytes:
    """The bytes of ``name`` of the experiment folder ``folder``, if it is one of the outputs
    its ``manifest.json`` digests and still has that digest: what a report may embed.

    Raises
    ------
    RunError
        ``name`` is not a relative name inside the folder, is not among the digested
        outputs, is not a regular file (a link, a pipe) or changed since it was written.
    """
    where = folder if isinstance(folder, Folder) else door.at(folder)
    files = experiment_digests(where)
    if files is None or not isinstance(name, str) or name not in files:
        raise RunError(
            f"{where.path / str(name)}: not among the digested outputs of "
            f"{where.path}/manifest.json; run the experiment again"
        )
    try:
        return where.read_bytes(name, digest=str(files[name]))
    except FolderError as exc:
        raise _fail(exc) from None


def result_bytes(path: Path | str) -> bytes:
    """The bytes of the result file ``path`` (``<experiment folder>/<name>``) through the
    door: the experiment folder and the file not links, and, where the folder's manifest
    digests its files, only a listed file with its recorded digest (a hand-made folder with
    no manifest is read as it is).

    Raises
    ------
    FolderError
        A link, a pipe, missing (``missing``), not among the digested outputs, or changed.
    """
    path = Path(path)
    where = door.at(path.parent)
    files = experiment_digests(where)
    if files is not None and path.name not in files and path.name not in UNLISTED:
        raise FolderError(where.root, where.label(path.name), "not among the digested outputs "
                          "of its manifest.json; run the experiment again")  # fmt: skip
    digest = None if files is None or path.name in UNLISTED else str(files[path.name])
    return where.read_bytes(path.name, digest=digest)


def result_frame(path: Path | str, **options: Any) -> Any:
    """A pandas frame of the result CSV ``path`` (:func:`result_bytes`; ``options`` go to
    ``pandas.read_csv``)."""
    import io

    import pandas as pd

    return pd.read_csv(io.BytesIO(result_bytes(path)), **options)


def result_exists(path: Path | str) -> bool:
    """Whether ``path`` is a regular file with no link on its last two components (its
    experiment folder and itself); not read."""
    path = Path(path)
    return door.at(path.parent).is_file(path.name)


def digested_file(folder: Path | str, name: str) -> Path:
    """:func:`digested_bytes` checked, then the file's path (for a page that links it)."""
    digested_bytes(folder, name)
    return Path(folder) / name


def embedded_bytes(root: Path | str, relative: str) -> bytes:
    """A file of the results folder ``root`` that a report may embed: ``<experiment>/<name>``
    among that experiment's digested outputs (:func:`digested_bytes`), or a regular file of
    the report's own ``figures/`` folder. Nothing outside ``root`` (an absolute name, ``..``,
    a symbolic link anywhere on the way) is ever read.

    Raises
    ------
    RunError
        Anything else (one line naming the file).
    """
    name = door.confined(relative)
    parts = name.split("/") if name else []
    if len(parts) < 2:
        raise RunError(f"{Path(root) / str(relative)}: not a file of {root}; not embedded")
    if parts[0] == "figures":
        try:
            return Folder(root).read_bytes(name)
        except FolderError as exc:
            raise RunError(f"{exc}; not embedded") from None
    return digested_bytes(Folder(root, parts[0]), "/".join(parts[1:]))


def embedded_file(root: Path | str, relative: str) -> Path:
    """:func:`embedded_bytes` checked, then the file's path."""
    embedded_bytes(root, relative)
    return Path(root) / str(door.confined(relative))


def read_manifest(folder: Path | str | Folder) -> dict | None:
    """The folder's ``manifest.json`` as a dict, or None if missing, not a regular file,
    reached through a link or unreadable."""
    where = folder if isinstance(folder, Folder) else door.at(folder)
    try:
        data = json.loads(where.read_bytes("manifest.json").decode("utf-8"))
    except (FolderError, ValueError, RecursionError):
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
        kind = Folder(root).kind(name)
    except FolderError as exc:
        return f"{final}: cannot inspect: {exc.reason}"
    if kind is None:
        return None
    if kind == "link":
        return f"{final}: is a symbolic link; rwp replaces only folders it wrote itself"
    if kind != "dir":
        return f"{final}: is a file, not an experiment folder; rwp leaves it alone"
    here = Folder(root, name)
    manifest = read_manifest(here)
    if manifest is None or manifest.get("name") != name:
        return (
            f"{final}: not an experiment folder written by rwp (no manifest.json naming "
            f"{name!r}); move it away or choose another --out"
        )
    known = manifest_files(manifest)
    try:
        found = list(here.walk())
    except FolderError as exc:
        return f"{final}: cannot inspect: {exc}"
    foreign = [rel for rel, kind in found
               if kind == "link" or (kind != "dir" and rel not in known)]  # fmt: skip
    if foreign:
        shown = ", ".join(sorted(foreign)[:3]) + (" ..." if len(foreign) > 3 else "")
        return (
            f"{final}: holds files rwp did not write ({shown}); move them away or choose "
            "another --out"
        )
    return None


def write_bytes_atomic(path: Path | str, data: bytes) -> None:
    """Write ``data`` to ``path`` through the door (a temporary file beside it, a rename; the
    last component never written through a link)."""
    path = Path(path)
    Folder(path.parent).write_bytes(path.name, data)


def write_text_atomic(path: Path | str, text: str) -> None:
    """:func:`write_bytes_atomic` for UTF-8 text (``\\n`` line ends kept as given)."""
    write_bytes_atomic(path, text.encode("utf-8"))


def _token(name: str) -> str:
    return f"{name}-{os.getpid()}-{secrets.token_hex(4)}"


def swap_in(staged: Path, final: Path) -> None:
    """Replace the folder ``final`` by the complete folder ``staged`` (see module docs);
    ``staged`` is ``<root>/.cache/staging/<token>`` and ``final`` ``<root>/<name>``.

    Raises
    ------
    RunError
        If ``final`` may not be replaced (:func:`replace_problem`); nothing is touched.
    """
    root = Path(final).parent
    problem = replace_problem(root, final.name)
    if problem:
        raise RunError(problem)
    here = Folder(root)
    staged_rel = Path(staged).relative_to(root).as_posix()
    try:
        problem = cache_problem(root)
        if problem:
            raise RunError(problem)
        if here.kind(final.name) is None:
            here.move(staged_rel, final.name)
            return
        if here.exchange(staged_rel, final.name):
            here.remove_tree(staged_rel)  # now holds the previous results
            return
        old = f"{CACHE_DIR}/{_OLD}/{_token(final.name)}"
        here.mkdir(f"{CACHE_DIR}/{_OLD}")
        here.move(final.name, old)
        here.move(staged_rel, final.name)
        here.remove_tree(old)
    except FolderError as exc:
        raise _fail(exc) from None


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
    here = Folder(root)
    for rel, folder in ((CACHE_DIR, True), (f"{CACHE_DIR}/{_STAGING}", True),
                        (f"{CACHE_DIR}/{_OLD}", True), (f"{CACHE_DIR}/lock", False)):  # fmt: skip
        path = Path(root) / rel
        try:
            kind = here.kind(rel)
        except FolderError as exc:
            return f"{path}: cannot inspect: {exc.reason}"
        if kind is None:
            continue
        if kind == "link":
            return f"{path}: is a symbolic link; remove it (rwp makes its cache folder itself)"
        if folder and kind != "dir":
            return f"{path}: is not a folder; remove it (rwp makes its cache folder itself)"
        if not folder and kind != "file":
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
    here = Folder(root)
    old_dir = f"{CACHE_DIR}/{_OLD}"
    for entry, kind in here.entries(old_dir):
        match = _ENTRY.match(entry)
        if match is None or kind != "dir" or _alive(int(match["pid"])):
            continue
        if not valid_name(match["name"]) or reserved_name(match["name"]):
            continue
        try:
            if here.kind(match["name"]) is None:
                here.move(f"{old_dir}/{entry}", match["name"])
            else:
                here.remove_tree(f"{old_dir}/{entry}")
        except FolderError:
            continue
    staging_dir = f"{CACHE_DIR}/{_STAGING}"
    for entry, _kind in here.entries(staging_dir):
        match = _ENTRY.match(entry)
        if match is None or _alive(int(match["pid"])):
            continue
        try:
            here.remove_tree(f"{staging_dir}/{entry}")  # a link: the link only
        except FolderError:
            continue


class Staging:
    """Build ``<root>/<name>/`` in a staging folder; :meth:`commit` swaps it in.

    Used as a context manager: on an exception (or without :meth:`commit`) the staging
    folder is removed and ``<root>/<name>/`` is left as it was. Its files are written
    through :attr:`folder` (the door).
    """

    def __init__(self, root: Path | str, name: str) -> None:
        if not valid_name(name):
            raise ValueError(f"not a valid experiment folder name: {name!r}")
        self.root = Path(root)
        self.name = name
        self.final = self.root / name
        self.rel = f"{CACHE_DIR}/{_STAGING}/{_token(name)}"
        self.dir = self.root / self.rel
        self.folder = Folder(self.root, self.rel)
        self.committed = False

    def __enter__(self) -> Staging:
        problem = cache_problem(self.root)
        if problem:
            raise RunError(problem)
        try:
            Folder(self.root).mkdir(self.rel)
        except FolderError as exc:
            raise _fail(exc) from None
        return self

    def __exit__(
        self,
        exc_type: type[BaseException] | None,
        exc: BaseException | None,
        tb: TracebackType | None,
    ) -> None:
        if not self.committed:
            try:
                Folder(self.root).remove_tree(self.rel)
            except FolderError:
                pass

    def digests(self) -> dict[str, str]:
        """SHA-256 of every file staged so far (relative POSIX path -> hex), except
        :data:`UNLISTED`; what ``manifest.json`` records and the cache verifies."""
        return {
            rel: self.folder.sha256(rel)
            for rel, kind in sorted(self.folder.walk(), key=lambda e: e[0].split("/"))
            if kind == "file" and rel not in UNLISTED
        }

    def path(self, relative: str) -> Path:
        """Path of a file inside the staging folder (its folders made), for a writer that
        streams through the door (:meth:`rwp.folder.Folder.open_write`)."""
        parts = door.parts_of(relative)
        if len(parts) > 1:
            self.folder.mkdir("/".join(parts[:-1]))
        return self.dir.joinpath(*parts)

    def write_bytes(self, relative: str, data: bytes) -> None:
        self.folder.write_bytes(relative, data)

    def write_text(self, relative: str, text: str) -> None:
        self.folder.write_text(relative, text)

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
        # O_NOFOLLOW, through the door: a link planted at the lock's name is refused
        try:
            fd = Folder(root).open_lock(f"{CACHE_DIR}/lock")
        except FolderError as exc:
            raise _fail(exc) from None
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
