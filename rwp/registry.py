"""A registry of named definitions (laws, analyses): add once at import, look up by name.

A ``dict`` subclass, so a registry is read (and, in tests, patched) like the dict it is; it
only adds the refusal of duplicate names and a lookup error that lists the known names.
"""

from __future__ import annotations

from typing import Protocol, TypeVar


class Named(Protocol):
    """A definition with a ``name``."""

    @property
    def name(self) -> str: ...


T = TypeVar("T", bound=Named)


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
        """The definition named ``name``, listing the known names on failure."""
        try:
            return self[name]
        except KeyError:
            raise KeyError(f"unknown {self.kind} {name!r}; known: {sorted(self)}") from None

    def names(self) -> list[str]:
        """Sorted names of all registered definitions."""
        return sorted(self)
