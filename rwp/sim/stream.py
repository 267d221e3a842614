"""Metrics without trajectories: the columns of ``rwp.metrics.summarise`` per run.

Compiled: the streaming accumulators of :func:`rwp.sim.euler_numba.metrics`, finished here
with the formulas of ``rwp.metrics``. numpy: trajectories chunk by chunk of runs, each chunk
summarised by ``rwp.metrics.summarise``, so memory stays bounded by the chunk.
"""

from __future__ import annotations

import inspect
from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from rwp import metrics
from rwp.metrics import Band, summarise
from rwp.sim import chunked, euler_numpy
from rwp.sim.batch import Batch, Trajectories

#: ``rwp.metrics`` defaults that ``summarise`` applies (the bar "fell" beyond this |x1|, and
#: the relative tolerance of "at the bound"), read from the functions so they cannot drift.
FELL_LIMIT = float(inspect.signature(metrics.fell).parameters["limit"].default)
AT_BOUND_RTOL = float(inspect.signature(metrics.fraction_at_bound).parameters["rtol"].default)
#: Samples (runs x N) simulated at once by :func:`metrics_numpy`.
CHUNK_SAMPLES = 1 << 20


def to_trajectories(batch: Batch, out: dict[str, NDArray]) -> Trajectories:
    """A driver's output arrays as ``Trajectories``."""
    return Trajectories(
        x1=out["x1"],
        x2=out["x2"],
        u=out["u"],
        wheel_speed=out["wheel_speed"],
        Ts=batch.Ts,
        u_bound=batch.u_bound,
        diverged=out["diverged_at"] >= 0,
        diverged_at=out["diverged_at"].astype(int),
    )


def metrics_numpy(
    batch: Batch, bands: Sequence[Band], x2_band: Band | None, fall_limit: float = FELL_LIMIT
) -> list[dict]:
    """``summarise`` columns of a batch, chunk by chunk of runs; one dict per x1 band
    (``fall_limit``: the fall rule's |x1|, rad)."""
    step = max(1, CHUNK_SAMPLES // batch.n_samples)
    parts = []
    for lo in range(0, max(batch.n_runs, 1), step):
        sub = batch.take(slice(lo, lo + step))
        traj = to_trajectories(sub, euler_numpy.trajectories(sub))
        per_band = []
        for band in bands:
            cols = summarise(traj, band, x2_band if x2_band is not None else Band(), fall_limit)
            if x2_band is None:
                del cols["x2_settling_time_s"]
            per_band.append(cols)
        parts.append(per_band)
    return [
        {key: np.concatenate([p[j][key] for p in parts]) for key in parts[0][j]}
        for j in range(len(bands))
    ]


def _band_code(band: Band | None) -> tuple[int, float]:
    if band is None:
        return 0, 0.0
    return (1 if band.kind == "relative" else 2), float(band.value)


def _settling(last: NDArray, N: int, Ts: NDArray) -> NDArray:
    idx = last + 1
    return np.where(idx >= N, np.inf, idx * Ts)


def _settling_columns(st: NDArray, Ts: NDArray) -> dict[str, NDArray]:
    """The band-dependent columns of ``summarise`` from a settling time."""
    return {
        "settling_time_s": st,
        "settling_samples": np.where(np.isfinite(st), np.rint(st / Ts), -1).astype(int),
        "settled": np.isfinite(st),
    }


def metrics_numba(
    batch: Batch, bands: Sequence[Band], x2_band: Band | None, fall_limit: float = FELL_LIMIT
) -> list[dict]:
    """On-the-fly accumulators of the compiled driver, finished with the formulas of
    ``rwp.metrics``; one simulation, one dict per x1 band."""
    from rwp.sim import euler_numba as k
    from rwp.sim.per_law import drivers

    N, Ts = batch.n_samples, batch.Ts
    scale = np.abs(batch.x0[:, 0])
    W = np.ascontiguousarray(np.array([b.width(scale) for b in bands], dtype=float))
    mode2, value2 = _band_code(x2_band)
    d = drivers(batch.law)
    kernel = d.metrics_serial if batch.n_runs * N < k.SERIAL_BELOW else d.metrics
    f, i, lasts = chunked.metrics(kernel, batch.x0, batch.P, batch.K, W.reshape(len(bands), -1),
                                  batch.threshold, N, mode2, value2, float(fall_limit),
                                  AT_BOUND_RTOL)  # fmt: skip
    past = np.maximum(f[k.F_PAST], 0.0)
    with np.errstate(invalid="ignore"):
        ise, iae = f[k.F_ISE] * Ts, f[k.F_IAE] * Ts
    final_x1, final_w = np.abs(f[k.F_FINAL_X1]), f[k.F_FINAL_W]
    cols = {
        **_settling_columns(_settling(lasts[0], N, Ts), Ts),
        "overshoot_pct": np.where(scale > 0, 100.0 * past / np.where(scale > 0, scale, 1.0), 0.0),
        "x2_settling_time_s": _settling(i[k.I_LAST2], N, Ts),
        "peak_abs_u": f[k.F_PEAK_U],
        "frac_at_bound": i[k.I_NAT_U] / np.maximum(i[k.I_NFIN_U], 1),
        "u_sign_changes_per_s": np.where(
            i[k.I_NFIN_U] > 0, i[k.I_NSIGN_U] / (np.maximum(i[k.I_NFIN_U], 1) * Ts), 0.0
        ),
        "ise_x1": np.where(np.isnan(ise), np.inf, ise),
        "iae_x1": np.where(np.isnan(iae), np.inf, iae),
        "final_abs_x1": np.where(np.isfinite(final_x1), final_x1, np.inf),
        "final_wheel_speed": np.where(np.isfinite(final_w), final_w, np.inf),
        "peak_abs_wheel_speed": f[k.F_PEAK_W],
        "fell": i[k.I_FELL].astype(bool),
        "diverged": i[k.I_DIVERGED_AT] >= 0,
    }
    if x2_band is None:
        del cols["x2_settling_time_s"]
    out = [cols]
    for last in lasts[1:]:
        st = _settling(last, N, Ts)
        out.append({**{key: val.copy() for key, val in cols.items()}, **_settling_columns(st, Ts)})
    return [metrics.apply_outcome(c) for c in out]
