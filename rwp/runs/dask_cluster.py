"""The Dask executor: one cluster per process, reused; an existing cluster by its address.

:class:`DaskExecutor` maps chunks of batched runs over a Dask cluster. Where no scheduler
address is given (``address`` or the standard ``DASK_SCHEDULER_ADDRESS`` variable), it starts
a local cluster of ``n_workers`` single-threaded worker processes the first time it is used
and keeps it for the life of the process (:func:`client`), so a second experiment or a second
``map`` does not pay the start-up again (about 2 s). With an address it connects to that
scheduler (``dask scheduler`` and ``dask worker`` processes started by the user), once per
process too.

Below :data:`MIN_TASKS` tasks there is nothing to run side by side, so the work runs in this
process instead and the runner says so in ``run.log``; a simulation is one task per block of
``rwp.runs.simulation.SAMPLES_PER_CHUNK`` samples (``rwp.runs.streaming``). Results come back
in input order, so the output is identical to the serial executor's.

Needs the optional extra ``dask[distributed]``.
"""

from __future__ import annotations

import atexit
import collections
import itertools
import os
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from typing import Any

#: The standard variable naming the scheduler of an existing cluster.
ADDRESS_VARIABLE = "DASK_SCHEDULER_ADDRESS"
#: Fewer tasks than this run serially in this process (see module docs).
MIN_TASKS = 2
#: Tasks submitted ahead of the one being collected, per worker thread (bounds memory).
LOOKAHEAD_PER_THREAD = 2


def _distributed() -> Any:
    try:
        import dask.distributed
    except ImportError as exc:  # pragma: no cover - depends on the optional extra
        raise RuntimeError(
            "the dask executor needs the optional extra: pip install 'rwp[dask]'"
        ) from exc
    return dask.distributed


#: The clients this process made, by (process id, address, workers): the one piece of
#: process state here, as a reused cluster needs (a forked child does not reuse its parent's).
_CLIENTS: dict[tuple[int, str | None, int], Any] = {}


def client(address: str | None = None, n_workers: int = 2) -> Any:
    """The process's Dask client for ``address`` (None: its own local cluster), made once.

    The local cluster has ``n_workers`` worker processes of one thread each (its dashboard,
    if any, on a free port). A client that is no longer running is replaced. Clients and
    local clusters are closed when the process exits (:func:`close_all`).
    """
    key = (os.getpid(), address, n_workers)
    made = _CLIENTS.get(key)
    if made is not None and made.status == "running":
        return made
    distributed = _distributed()
    if address:
        made = distributed.Client(address, set_as_default=False)
    else:
        cluster = distributed.LocalCluster(
            n_workers=n_workers,
            threads_per_worker=1,
            processes=True,
            dashboard_address=":0",  # any free port: never clashes with another cluster
        )
        made = distributed.Client(cluster, set_as_default=False)
    _CLIENTS[key] = made
    return made


@atexit.register
def close_all() -> None:
    """Close the clients (and local clusters) this process made; the next call starts anew."""
    for key in [k for k in _CLIENTS if k[0] == os.getpid()]:
        made = _CLIENTS.pop(key)
        cluster = made.cluster if key[1] is None else None
        made.close()
        if cluster is not None:
            cluster.close()


def scheduler_address(address: str | None) -> str | None:
    """``address`` if given, else ``$DASK_SCHEDULER_ADDRESS``, else None (a local cluster)."""
    return address or os.environ.get(ADDRESS_VARIABLE) or None


@dataclass(frozen=True)
class DaskExecutor:
    """Run chunks on a Dask cluster: the process's local one, or the scheduler at ``address``.

    ``address`` None falls back to ``$DASK_SCHEDULER_ADDRESS``, then to a local cluster of
    ``n_workers`` workers. Fewer than ``min_tasks`` items run serially (module docs).
    """

    address: str | None = None
    n_workers: int = 2
    min_tasks: int = MIN_TASKS

    def client(self) -> Any:
        """The reused client of this executor's cluster."""
        return client(scheduler_address(self.address), self.n_workers)

    def describe(self) -> str:
        """Where the work goes, for ``run.log``."""
        address = scheduler_address(self.address)
        return f"scheduler {address}" if address else f"local cluster, {self.n_workers} workers"

    def imap(self, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
        """``fn`` over ``items``, yielded in input order, a bounded number submitted ahead."""
        it = iter(items)
        head = list(itertools.islice(it, self.min_tasks))
        if len(head) < self.min_tasks:
            yield from (fn(item) for item in head)
            return
        dask_client = self.client()
        threads = max(1, sum(dask_client.nthreads().values()))
        window: collections.deque[Any] = collections.deque()
        try:
            for item in itertools.chain(head, it):
                window.append(dask_client.submit(fn, item, pure=False))
                if len(window) > LOOKAHEAD_PER_THREAD * threads:
                    yield window.popleft().result()
            while window:
                yield window.popleft().result()
        finally:
            for future in window:
                future.cancel()

    def map(
        self,
        fn: Callable[[Any], Any],
        items: Iterable[Any],
        advance: Callable[[int], None] | None = None,
    ) -> list[Any]:
        items = list(items)
        if len(items) < self.min_tasks:
            out = [fn(item) for item in items]
        else:
            dask_client = self.client()
            out = dask_client.gather(dask_client.map(fn, items, pure=False))
        if advance is not None:
            advance(len(items))
        return out
