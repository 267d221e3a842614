"""Which backend runs an Euler-model batch, and which compiled driver: ``"numba"`` (the
law's compiled drivers, ``rwp.sim.per_law``) or ``"numpy"`` (its source on arrays).

Apart from :mod:`rwp.sim` (the door), which re-exports these names, so that the door and the
single-run memo (:mod:`rwp.sim.single`) both import them without importing each other.
"""

from __future__ import annotations

from collections.abc import Callable

from rwp.jit import HAVE_NUMBA
from rwp.sim.batch import Batch

BACKENDS = ("auto", "numba", "numpy")


def resolve_backend(backend: str) -> str:
    """``"numba"`` or ``"numpy"`` for a requested backend, or a clear error."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if backend == "auto":
        return "numba" if HAVE_NUMBA else "numpy"
    if backend == "numba" and not HAVE_NUMBA:
        raise ValueError("backend 'numba' not available (numba is not installed)")
    return backend


#: For a law outside the registry (whose drivers take it as an argument, which numba compiles
#: once per process, about 1 s, and cannot cache on disk), ``backend="auto"`` compiles only
#: from this many state-steps (runs x N) on, numpy's cost for about that time. The choice
#: depends on the batch alone, never on what this process compiled before, so a result never
#: depends on the history of the process that made it (the streamed metrics sum
#: ``ise``/``iae`` in another order than :func:`rwp.metrics.summarise`).
AUTO_COMPILE_ABOVE = 2_000_000


def auto_backend(batch: Batch, output: str) -> str:
    """The backend ``"auto"`` chooses for an Euler-model batch: numba where installed, at any
    size for a registered law (its drivers are loaded from numba's disk cache, see
    ``rwp.sim.per_law``; ``rwp warm`` fills it); for another law, from
    :data:`AUTO_COMPILE_ABOVE` state-steps on; else numpy. ``output`` is accepted for the
    callers' sake; the choice does not depend on it."""
    from types import ModuleType

    from rwp.sim.per_law import drivers

    del output
    if not HAVE_NUMBA:
        return "numpy"
    if isinstance(drivers(batch.law), ModuleType):
        return "numba"
    if batch.n_runs * batch.n_samples >= AUTO_COMPILE_ABOVE:
        return "numba"
    return "numpy"


def trajectory_driver(batch: Batch) -> Callable[..., None]:
    """The compiled trajectory driver of a batch: the law's (``rwp.sim.per_law``), serial
    below ``euler_numba.SERIAL_BELOW`` state-steps, parallel from there on."""
    from rwp.sim import euler_numba as k
    from rwp.sim.per_law import drivers

    d = drivers(batch.law)
    serial = batch.n_runs * batch.n_samples < k.SERIAL_BELOW
    return d.trajectories_serial if serial else d.trajectories
