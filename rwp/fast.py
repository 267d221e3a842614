"""The compiled entry points under their historical names (thin calls into :mod:`rwp.sim`).

- :func:`simulate_fast`: ``rwp.sim.simulate(..., output="trajectories")`` with ``backend``
  (``"auto"``: numba where installed).
- :func:`simulate_metrics` and :func:`simulate_metrics_bands`: ``output="metrics"``: the
  columns of ``rwp.metrics.summarise`` streamed without trajectories, for one or several
  settling bands from one simulation.
- :func:`warm`: compile (or load from numba's disk cache) every compiled driver.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from rwp import sim
from rwp.jit import HAVE_NUMBA
from rwp.metrics import Band
from rwp.sim.batch import Batch, Trajectories
from rwp.sim.batch import prepare as prepare_batch

#: The default settling band of ``rwp.metrics.summarise`` (2 % relative).
DEFAULT_BAND = Band()

__all__ = [
    "HAVE_NUMBA",
    "Batch",
    "prepare_batch",
    "simulate_fast",
    "simulate_metrics",
    "simulate_metrics_bands",
    "warm",
]


def simulate_fast(
    controller: str, x0: ArrayLike, n_samples: int, *, backend: str = "auto", **setup: Any
) -> Trajectories:
    """``rwp.sim.simulate`` (Euler model, trajectories) on ``backend`` (default: compiled);
    ``setup``: the keyword arguments of :func:`rwp.sim.batch.prepare`."""
    return sim.simulate(controller, x0, n_samples, backend=backend, **setup)


def simulate_metrics(
    controller: str, x0: ArrayLike, n_samples: int, *, band: Band = DEFAULT_BAND, **kwargs: Any
) -> dict[str, NDArray]:
    """Per-run metrics without trajectories: the columns of ``rwp.metrics.summarise``.

    Keyword arguments as :func:`simulate_metrics_bands` (``band``: the one x1 band).
    """
    return simulate_metrics_bands(controller, x0, n_samples, bands=[band], **kwargs)[0]


def simulate_metrics_bands(
    controller: str,
    x0: ArrayLike,
    n_samples: int,
    *,
    bands: Sequence[Band] = (DEFAULT_BAND,),
    x2_band: Band | None = DEFAULT_BAND,
    backend: str = "auto",
    **setup: Any,
) -> list[dict[str, NDArray]]:
    """``rwp.sim.simulate(..., output="metrics")``: one dict of ``summarise`` columns per
    x1 band of ``bands``, from one simulation (``x2_band=None`` drops
    ``x2_settling_time_s``); ``setup`` as :func:`simulate_fast`."""
    return sim.simulate(controller, x0, n_samples, output="metrics", backend=backend,
                        bands=bands, x2_band=x2_band, **setup)  # fmt: skip


def warm() -> bool:
    """Compile every compiled driver (or load it from numba's on-disk cache) for every
    registered law, with the argument types the simulators pass; False without numba."""
    if not HAVE_NUMBA:
        return False
    from rwp import controllers
    from rwp.reference import zoh_interval
    from rwp.sim import euler_numba

    one = np.ones(1)
    zoh_interval(0.1 * one, 0.0 * one, one, 78.4 * one, 1.08 * one, 1e-3 * one)
    big = max(2, -(-euler_numba.SERIAL_BELOW // 100))  # runs of 100 samples at the threshold
    for law in controllers.names():
        for runs in (1, big):
            x0 = np.tile([0.1, 0.0], (runs, 1))
            simulate_fast(law, x0, 100, u_bound=10.0, backend="numba")
            for x2_band in (DEFAULT_BAND, None):
                simulate_metrics(law, x0, 100, u_bound=10.0, x2_band=x2_band, backend="numba")
    return True
