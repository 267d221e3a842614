"""Executors: map a function over chunks of batched runs, serially or on Dask
(``rwp.runs.dask_cluster``).

Results come back in input order, so any executor gives results identical to the serial one.
"""

from __future__ import annotations

import ctypes
import os
import signal
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from rwp.runs.dask_cluster import DaskExecutor  # noqa: F401 (its home is dask_cluster)

_PR_SET_PDEATHSIG = 1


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


def die_with_parent(sig: int = signal.SIGTERM, poll_seconds: float = 1.0) -> str:
    """Make this (worker) process receive ``sig`` when its parent process ends.

    On Linux the kernel does it (``prctl(PR_SET_PDEATHSIG)``); elsewhere a daemon thread
    checks the parent every ``poll_seconds``. A parent already gone sends ``sig`` at once.
    Returns how: ``"prctl"`` or ``"thread"``.
    """
    parent = os.getppid()
    how = "thread"
    try:
        libc = ctypes.CDLL(None, use_errno=True)
        if libc.prctl(_PR_SET_PDEATHSIG, int(sig), 0, 0, 0) == 0:
            how = "prctl"
    except (OSError, AttributeError):  # pragma: no cover - not Linux
        pass
    if how == "thread":  # pragma: no cover - not Linux

        def watch() -> None:
            while os.getppid() == parent:
                time.sleep(poll_seconds)
            os.kill(os.getpid(), sig)

        threading.Thread(target=watch, name="rwp-parent-watch", daemon=True).start()
    if os.getppid() != parent:
        os.kill(os.getpid(), sig)
    return how
