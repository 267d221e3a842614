"""Decision horizon: run again, longer, the runs that did not decide within their N samples.

"Did not settle within N" is not "unstable": a slow run (the q21 = 5e6 IOC of Fig. 2 settles
after about 1.1-1.3 s, beyond N = 1000 samples of 1 ms) would be counted as a failure of
global asymptotic stability if stability claims were judged on the N-sample columns. Every
run whose outcome (``rwp.metrics.OUTCOMES``) is ``not settled within N`` is therefore
simulated again from the same initial state, metrics only, for :data:`CAP_S` seconds (same
law, parameters, plant, bound and settling band), and its outcome on that horizon recorded:

``horizon_extended``
    True for the runs that needed the longer horizon.
``decided_outcome``, ``decided_settled``, ``decided_settling_time_s``
    Outcome, settled flag and settling time on the horizon that decided: the run's own N
    samples where they decided, else the cap (where the cap still does not decide, the
    outcome stays ``not settled within N``, now meaning N = the cap).
``decided_horizon_s``
    The length of that horizon in seconds.

The N-sample columns are left as they are (the figures show N samples).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
from numpy.typing import NDArray

from rwp.metrics import OUTCOMES, Band

#: The longest horizon a run is extended to, in seconds (20 s: about 15 times the slowest
#: settling time of the sweeps, short enough to cost milliseconds per run).
CAP_S = 20.0
UNDECIDED = OUTCOMES[3]
#: The columns :func:`decide` adds to ``metrics.csv``, in order.
HORIZON_COLUMNS = (
    "horizon_extended",
    "decided_outcome",
    "decided_settled",
    "decided_settling_time_s",
    "decided_horizon_s",
)


def decide(
    law: str,
    x0: NDArray,
    n_samples: int,
    params: Mapping[str, NDArray],
    options: Mapping[str, str],
    plant: Mapping[str, NDArray],
    u_bound: NDArray,
    band_kind: str,
    band_value: NDArray,
    metrics: Mapping[str, NDArray],
    cap_s: float = CAP_S,
) -> dict[str, NDArray]:
    """The :data:`HORIZON_COLUMNS` of a chunk of runs, given its N-sample ``metrics``.

    Parameters
    ----------
    law, x0, n_samples, params, options, plant, u_bound
        As the runs were simulated (``rwp.sim.simulate``'s arguments, per run arrays).
    band_kind, band_value
        The settling band (kind, per-run value).
    metrics : mapping
        ``rwp.metrics.summarise`` columns of the N-sample runs.
    cap_s : float
        The longest horizon, in seconds.
    """
    from rwp import sim

    outcome = np.asarray(metrics["outcome"], dtype=object)
    Ts = np.broadcast_to(np.asarray(plant["Ts"], dtype=float), outcome.shape)
    out = {
        "horizon_extended": np.zeros(outcome.shape, dtype=bool),
        "decided_outcome": outcome.copy(),
        "decided_settled": np.asarray(metrics["settled"], dtype=bool).copy(),
        "decided_settling_time_s": np.asarray(metrics["settling_time_s"], dtype=float).copy(),
        "decided_horizon_s": n_samples * Ts,
    }
    n_cap = np.array([max(n_samples, math.ceil(cap_s / t - 1e-9)) for t in Ts], dtype=int)
    todo = (outcome == UNDECIDED) & (n_cap > n_samples)
    values = np.broadcast_to(np.asarray(band_value, dtype=float), outcome.shape)
    for n_long, value in sorted({(int(n_cap[i]), float(values[i])) for i in np.flatnonzero(todo)}):
        idx = np.flatnonzero(todo & (n_cap == n_long) & (values == value))

        def per_run(v: NDArray, idx: NDArray = idx) -> NDArray:
            return np.broadcast_to(np.asarray(v, dtype=float), outcome.shape)[idx]

        # the n_long-sample runs, streamed (compiled where numba is installed)
        long = sim.simulate(
            law,
            np.asarray(x0, dtype=float)[idx],
            n_long,
            params={k: per_run(v) for k, v in params.items()},
            options=options,
            plant={k: per_run(v) for k, v in plant.items()},
            u_bound=per_run(u_bound),
            output="metrics",
            bands=[Band(band_kind, value)],
            x2_band=None,
        )[0]
        out["horizon_extended"][idx] = True
        out["decided_outcome"][idx] = long["outcome"]
        out["decided_settled"][idx] = long["settled"]
        out["decided_settling_time_s"][idx] = long["settling_time_s"]
        out["decided_horizon_s"][idx] = n_long * Ts[idx]
    return out
