"""Compile (or load from numba's disk cache) every compiled driver of :mod:`rwp.sim`."""

from __future__ import annotations

import numpy as np

from rwp.jit import HAVE_NUMBA
from rwp.metrics import Band


def warm() -> bool:
    """Compile every compiled driver (or load it from numba's on-disk cache) for every
    registered law, with the argument types the simulators pass; False without numba."""
    if not HAVE_NUMBA:
        return False
    from rwp import controllers
    from rwp.sim import euler_numba, simulate
    from rwp.sim.reference import zoh_interval

    one = np.ones(1)
    zoh_interval(0.1 * one, 0.0 * one, one, 78.4 * one, 1.08 * one, 1e-3 * one)
    big = max(2, -(-euler_numba.SERIAL_BELOW // 100))  # runs of 100 samples at the threshold
    for law in controllers.names():
        for runs in (1, big):
            x0 = np.tile([0.1, 0.0], (runs, 1))
            simulate(law, x0, 100, u_bound=10.0, backend="numba")
            for x2_band in (Band(), None):
                simulate(law, x0, 100, output="metrics", u_bound=10.0, x2_band=x2_band,
                         backend="numba")  # fmt: skip
    return True
