"""Executors: map a function over chunks of batched runs, serially or on Dask
(``rwp.runs.dask_cluster``).

Results come back in input order, so any executor gives results identical to the serial one.
"""

from __future__ import annotations

from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from rwp.runs.dask_cluster import DaskExecutor  # noqa: F401 (its home is dask_cluster)


class Executor(Protocol):
    """Anything with ``map(fn, items) -> list`` preserving order."""

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]: ...


@dataclass(frozen=True)
class SerialExecutor:
    """Run every chunk in this process, in order."""

    def map(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> list[Any]:
        return [fn(item) for item in items]


def chunks(n: int, size: int) -> Sequence[slice]:
    """Slices covering ``range(n)`` in chunks of at most ``size``."""
    if size < 1:
        raise ValueError("chunk size must be at least 1")
    return [slice(i, min(i + size, n)) for i in range(0, n, size)]


def make_executor(name: str = "serial", address: str | None = None) -> Executor:
    """Executor by name: ``serial`` or ``dask``."""
    factories: dict[str, Callable[[], Executor]] = {
        "serial": SerialExecutor,
        "dask": lambda: DaskExecutor(address=address),
    }
    try:
        return factories[name]()
    except KeyError:
        raise ValueError(f"unknown executor {name!r}; known: {sorted(factories)}") from None
