"""A registry of named definitions (laws, analyses): add once at import, look up by name.

A ``dict`` subclass, so a registry is read (and, in tests, patched) like the dict it is; it
only adds the refusal of duplicate names and a lookup error that lists the known names.
"""

from __future__ import annotations

import difflib
from collections.abc import Iterable
from typing import Protocol, TypeVar


class Named(Protocol):
    """A definition with a ``name``."""

    @property
    def name(self) -> str: ...


T = TypeVar("T", bound=Named)


def did_you_mean(word: object, candidates: Iterable[object]) -> str:
    """`` (did you mean 'x'?)`` for the closest of ``candidates`` (difflib, case-insensitive),
    else ``""``."""
    if not isinstance(word, str):
        return ""
    by_lower = {str(c).lower(): str(c) for c in candidates if str(c) != word}
    close = difflib.get_close_matches(word.lower(), list(by_lower), n=1, cutoff=0.6)
    return f" (did you mean {by_lower[close[0]]!r}?)" if close else ""


class UnknownNameError(KeyError):
    """A name that is not registered; the message names the closest known name (difflib)
    and lists every known one.

    A ``KeyError`` (a failed lookup, as before) whose ``str`` is the plain message, without
    the quotes ``KeyError`` adds.
    """

    def __init__(self, kind: str, name: object, known: Iterable[str]) -> None:
        known = sorted(known)
        self.kind, self.name, self.known = kind, name, known
        super().__init__(
            f"unknown {kind} {name!r}{did_you_mean(name, known)}; known: {', '.join(known)}"
        )

    def __str__(self) -> str:
        return str(self.args[0])


class Registry(dict[str, T]):
    """Definitions by name; ``kind`` (``"controller"``, ``"analysis"``) names them in errors."""

    def __init__(self, kind: str) -> None:
        super().__init__()
        self.kind = kind

    def add(self, definition: T) -> T:
        """Add ``definition`` under its name (at module import); refuses duplicate names."""
        if definition.name in self:
            raise ValueError(f"{self.kind} {definition.name!r} is already registered")
        self[definition.name] = definition
        return definition

    def look_up(self, name: str) -> T:
        """The definition named ``name``; :class:`UnknownNameError` (a ``KeyError``) naming
        the closest known name and listing them all on failure."""
        try:
            return self[name]
        except (KeyError, TypeError):
            raise UnknownNameError(self.kind, name, self) from None

    def names(self) -> list[str]:
        """Sorted names of all registered definitions."""
        return sorted(self)
