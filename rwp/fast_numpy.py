"""Pure-numpy path of the fast simulator (used when numba is unavailable, and as a check).

Same model, law form and conventions as ``rwp.fast_kernels``: eq. (4) under
``u = sat(G1 x1 + G2 x2 + G3 sin x1)``, vectorised over runs, looping over samples.
Metrics-only runs are processed in chunks of runs and summarised with
``rwp.metrics.summarise``, so memory stays bounded by the chunk, not the number of runs.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from numpy.typing import NDArray

from rwp.metrics import Band, summarise

#: Samples (runs x N) simulated at once by :func:`metrics_numpy`.
CHUNK_SAMPLES = 1 << 20


def trajectories_numpy(batch) -> dict[str, NDArray]:
    """Full trajectories of a prepared batch (``rwp.fast.Batch``), as ``rwp.simulate`` does.

    Returns a dict with ``x1, x2, u, wheel_speed`` ``(runs, N)`` and ``diverged_at``.
    """
    n, N = batch.x0.shape[0], batch.n_samples
    x1 = np.full((n, N), np.nan)
    x2 = np.full((n, N), np.nan)
    u = np.full((n, N), np.nan)
    w = np.full((n, N), np.nan)
    x1[:, 0], x2[:, 0] = batch.x0[:, 0], batch.x0[:, 1]
    w[:, 0] = batch.w0
    bad0 = ~np.isfinite(batch.x0).all(axis=1)
    diverged_at = np.where(bad0, 0, -1)
    alive = np.flatnonzero(~bad0)
    g1, g2, g3, U = batch.g1, batch.g2, batch.g3, batch.u_bound
    a, b, c, Ts = batch.a, batch.b, batch.c, batch.Ts
    for k in range(N):
        if alive.size == 0:
            break
        s1, s2 = x1[alive, k], x2[alive, k]
        with np.errstate(all="ignore"):
            sn = np.sin(s1)
            uk = np.clip(g1[alive] * s1 + g2[alive] * s2 + g3[alive] * sn, -U[alive], U[alive])
        u[alive, k] = uk
        if k == N - 1:
            break
        ts = Ts[alive]
        with np.errstate(all="ignore"):
            n1 = ts * s2 + s1
            n2 = ts * a[alive] * sn + s2 - ts * b[alive] * uk
            nw = w[alive, k] + ts * c[alive] * uk
        bad = ~(np.isfinite(n1) & np.isfinite(n2) & np.isfinite(uk))
        bad |= (np.abs(n1) > batch.threshold) | (np.abs(n2) > batch.threshold)
        x1[alive, k + 1], x2[alive, k + 1], w[alive, k + 1] = n1, n2, nw
        if bad.any():
            gone = alive[bad]
            diverged_at[gone] = k + 1
            x1[gone, k + 1] = x2[gone, k + 1] = w[gone, k + 1] = np.nan
            alive = alive[~bad]
    return {"x1": x1, "x2": x2, "u": u, "wheel_speed": w, "diverged_at": diverged_at}


def metrics_numpy(batch, bands: Sequence[Band], x2_band: Band | None) -> list[dict[str, NDArray]]:
    """``rwp.metrics.summarise`` columns of a prepared batch, chunk by chunk of runs; one
    simulation, one dict per x1 band of ``bands``."""
    from rwp.simulate import Trajectories

    n, N = batch.x0.shape[0], batch.n_samples
    step = max(1, CHUNK_SAMPLES // N)
    parts = []
    for lo in range(0, max(n, 1), step):
        sub = batch.take(slice(lo, lo + step))
        t = trajectories_numpy(sub)
        traj = Trajectories(
            x1=t["x1"],
            x2=t["x2"],
            u=t["u"],
            wheel_speed=t["wheel_speed"],
            Ts=sub.Ts,
            u_bound=sub.u_bound,
            diverged=t["diverged_at"] >= 0,
            diverged_at=t["diverged_at"],
        )
        per_band = []
        for band in bands:
            cols = summarise(traj, band, x2_band if x2_band is not None else Band())
            if x2_band is None:
                del cols["x2_settling_time_s"]
            per_band.append(cols)
        parts.append(per_band)
    return [
        {key: np.concatenate([p[j][key] for p in parts]) for key in parts[0][j]}
        for j in range(len(bands))
    ]
