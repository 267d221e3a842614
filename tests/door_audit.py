"""An audit hook (``sys.addaudithook``) that fails any file operation by path inside a
watched results folder unless it comes from the door (``rwp/folder.py``).

The door itself opens the folder the user named by path and everything below it by name
relative to a folder descriptor; any other code that opens, removes, renames, lists or
makes a path under a watched folder is a violation: recorded, and refused (the operation
raises), so the run fails where it happened. "Comes from" is the first frame outside the
standard library (``pathlib``, ``shutil``, ``os`` and ``io`` called by the door are the
door's). Operations of C++ libraries that raise no audit event (Parquet files opened by
Arrow by path) are outside this hook; the architecture test covers those calls.
"""

from __future__ import annotations

import contextlib
import os
import sys
import sysconfig
from collections.abc import Iterator
from pathlib import Path

#: Audit events of file operations by path and the position of their path argument.
EVENTS = {
    "open": 0, "os.remove": 0, "os.rename": 0, "os.rmdir": 0, "os.mkdir": 0,
    "os.listdir": 0, "os.scandir": 0, "shutil.rmtree": 0, "os.chmod": 0, "os.truncate": 0,
    "os.symlink": 1, "os.link": 1, "os.utime": 0, "shutil.copyfile": 1, "shutil.move": 0,
}  # fmt: skip
DOOR = str(Path(__file__).resolve().parents[1] / "rwp" / "folder.py")
_STDLIB = tuple(
    {str(Path(sysconfig.get_paths()[k]).resolve()) for k in ("stdlib", "platstdlib")}
)
_watched: list[str] = []
violations: list[tuple[str, str, str]] = []


class OutsideTheDoor(RuntimeError):
    """A file operation inside a watched results folder that did not come from the door."""


def _inside(path: object) -> str | None:
    if isinstance(path, int) or path is None:
        return None
    try:
        text = os.fsdecode(path)
    except TypeError:
        return None
    full = os.path.abspath(text)
    for root in _watched:
        if full == root or full.startswith(root + os.sep):
            return full
    return None


def _caller() -> str:
    """The file of the first frame outside the standard library (a library such as pandas
    or matplotlib counts: it opened the path, so whoever handed it the path did not use
    the door)."""
    frame = sys._getframe(2)
    while frame is not None:
        name = frame.f_code.co_filename
        stdlib = name.startswith("<frozen") or (
            name.startswith(_STDLIB) and "site-packages" not in name
        )
        if not stdlib:
            return name
        frame = frame.f_back
    return "?"


def _hook(event: str, args: tuple) -> None:
    if not _watched or event not in EVENTS:
        return
    index = EVENTS[event]
    where = _inside(args[index]) if len(args) > index else None
    if where is None:
        return
    caller = _caller()
    if caller != DOOR:
        violations.append((event, where, caller))
        raise OutsideTheDoor(f"{event} {where} from {caller}, not through rwp/folder.py")


sys.addaudithook(_hook)


@contextlib.contextmanager
def watching(*roots: Path) -> Iterator[list[tuple[str, str, str]]]:
    """Watch ``roots`` (results folders) while the block runs; yields the violations."""
    added = [os.path.abspath(str(r)) for r in roots]
    _watched.extend(added)
    start = len(violations)
    found: list[tuple[str, str, str]] = []
    try:
        yield found
    finally:
        for root in added:
            _watched.remove(root)
        found.extend(violations[start:])
