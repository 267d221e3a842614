"""Executors: map a function over chunks of batched runs or over independent long jobs,
serially, in local processes (:class:`ProcessExecutor`) or on Dask (``rwp.runs.dask_cluster``).

Results come back in input order, so any executor gives results identical to the serial one.
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import ctypes
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Iterable, Sequence
from dataclasses import dataclass
from typing import Any, Protocol

from rwp.runs.dask_cluster import DaskExecutor  # noqa: F401 (its home is dask_cluster)

_PR_SET_PDEATHSIG = 1
#: ``advance(n)``: n more items done (a progress bar's step, ``rwp.runs.progress``).
Advance = Callable[[int], None]


class Executor(Protocol):
    """Anything with ``map(fn, items, advance=None) -> list`` preserving order."""

    def map(
        self, fn: Callable[[Any], Any], items: Iterable[Any], advance: Advance | None = None
    ) -> list[Any]: ...


@dataclass(frozen=True)
class SerialExecutor:
    """Run every chunk in this process, in order."""

    def map(
        self, fn: Callable[[Any], Any], items: Iterable[Any], advance: Advance | None = None
    ) -> list[Any]:
        """``[fn(item) for item in items]``; ``advance(1)`` after each item."""
        out = []
        for item in items:
            out.append(fn(item))
            if advance is not None:
                advance(1)
        return out


def start_method() -> str:
    """How worker processes start: ``fork`` where it is safe, else ``spawn``.

    A forked worker inherits the modules this process has imported (numpy, scipy,
    matplotlib, the controllers), which a spawned one imports again (about 1.5 s each).
    Forking is safe only while this process runs a single thread and has not started
    numba's thread pool (GNU OpenMP, one of its threading layers, does not survive a fork).
    """
    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
        return "spawn"
    numba_parallel = sys.modules.get("numba.np.ufunc.parallel")
    if numba_parallel is not None and getattr(numba_parallel, "_is_initialized", True):
        return "spawn"
    return "fork"


def usable_cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def stop_pool(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Send SIGTERM to the pool's live processes and shut it down without waiting (queued
    work cancelled): how an interrupted run stops its workers."""
    for process in list(getattr(pool, "_processes", {}).values()):
        if process.is_alive():
            with contextlib.suppress(OSError):
                process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _init_job_process() -> None:
    """Set up a process of :class:`ProcessExecutor`: it dies with its parent (a compiled or
    IPOPT call cannot be interrupted) and leaves SIGINT to its parent, which stops it."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    die_with_parent(signal.SIGKILL)


@dataclass(frozen=True)
class ProcessExecutor:
    """Run independent jobs (seconds each, e.g. IPOPT solves) in ``workers`` processes.

    Items are handed out in input order (put the longest first) and results come back in
    input order, each computed by the same code as in this process, so the results do not
    depend on ``workers``. Processes are forked where that is safe (:func:`start_method`),
    else spawned; they die with this process, and an interruption here (SIGINT, SIGTERM
    acting as it) stops them before it goes on. ``workers <= 1``, or one item, runs here.
    ``fn`` and the items must be picklable (module-level functions, plain data).
    """

    workers: int = 2

    def map(
        self, fn: Callable[[Any], Any], items: Iterable[Any], advance: Advance | None = None
    ) -> list[Any]:
        """``[fn(item) for item in items]`` in processes; ``advance(1)`` as each one ends."""
        items = list(items)
        if self.workers <= 1 or len(items) <= 1:
            return SerialExecutor().map(fn, items, advance)
        context = multiprocessing.get_context(start_method())
        pool = concurrent.futures.ProcessPoolExecutor(
            max_workers=min(self.workers, len(items)),
            mp_context=context,
            initializer=_init_job_process,
        )
        try:
            futures = [pool.submit(fn, item) for item in items]
            for _ in concurrent.futures.as_completed(futures):
                if advance is not None:
                    advance(1)
            results = [f.result() for f in futures]
        except BaseException:
            stop_pool(pool)
            raise
        pool.shutdown(wait=True)
        return results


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
