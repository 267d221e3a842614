"""The Euler model eq. (4) under a law, on numpy arrays: vectorised over runs, looping over
samples, with the Python source of the same scalar equations the compiled drivers run.

Sample convention (Appendix 1, lines 11-25): sample ``k`` is time ``k Ts``; ``x[0] = x0``;
``u[k] = sat(law(x[k]))`` and ``x[k+1] = f(x[k]) + g u[k]`` (eq. (5)); the last control
``u[N-1]`` is the law at ``x[N-1]``. A run that leaves the bounds of
:func:`rwp.model.bounded` is flagged ``diverged_at`` that sample and is NaN afterwards.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import NDArray

from rwp import model
from rwp.jit import python
from rwp.sim.batch import K_TA, K_TB, K_TC, K_TS, K_U, K_W0, Batch


def trajectories(batch: Batch) -> dict[str, NDArray]:
    """``x1, x2, u, wheel_speed`` ``(runs, N)`` and ``diverged_at`` ``(runs,)`` (-1: no)."""
    law = python(batch.law.kernel)
    sat, step = python(model.saturate), python(model.euler_step)
    wheel, bounded = python(model.wheel_step), python(model.bounded)
    n, N = batch.n_runs, batch.n_samples
    x1, x2, u, w = (np.full((n, N), np.nan) for _ in range(4))
    x1[:, 0], x2[:, 0], w[:, 0] = batch.x0[:, 0], batch.x0[:, 1], batch.K[:, K_W0]
    ok0 = np.isfinite(batch.x0).all(axis=1)
    diverged_at = np.where(ok0, -1, 0)
    alive = np.flatnonzero(ok0)
    P, K = batch.P[alive].T, batch.K[alive].T
    for k in range(N):
        if alive.size == 0:
            break
        s1, s2 = x1[alive, k], x2[alive, k]
        with np.errstate(all="ignore"):
            uk = np.broadcast_to(sat(law(s1, s2, P), K[K_U]), s1.shape)
        u[alive, k] = uk
        if k == N - 1:
            break
        with np.errstate(all="ignore"):
            n1, n2 = step(s1, s2, uk, K[K_TS], K[K_TA], K[K_TB])
            nw = wheel(w[alive, k], K[K_TC], uk)
        good = bounded(n1, n2, uk, batch.threshold)
        x1[alive, k + 1], x2[alive, k + 1], w[alive, k + 1] = n1, n2, nw
        if not good.all():
            gone = alive[~good]
            diverged_at[gone] = k + 1
            x1[gone, k + 1] = x2[gone, k + 1] = w[gone, k + 1] = np.nan
            alive, P, K = alive[good], P[:, good], K[:, good]
    return {"x1": x1, "x2": x2, "u": u, "wheel_speed": w, "diverged_at": diverged_at}
