"""Compiled DOP853 over one sample interval of the continuous plant eq. (2), input held.

Used by ``rwp.sim.reference.zoh_interval`` where numba is installed (the ``"zoh"`` method of
``rwp.sim.simulate``). Importing this module requires numba.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from rwp.model import rhs

#: Step-size control constants of ``scipy.integrate``'s explicit Runge-Kutta solvers.
RK_SAFETY, RK_MIN_FACTOR, RK_MAX_FACTOR = 0.9, 0.2, 10.0


@njit(fastmath=False, cache=True)
def _zoh_rhs(y, m, ts, ts_a, ts_bu, out):
    """``dy/dtau`` of eq. (2) in normalised time ``tau = t / Ts`` with the input held:
    ``Ts (x2, a sin x1 - b u)`` as ``rhs(x1, x2, Ts b u, Ts a, 1) `` scaled by ``Ts`` in x1."""
    for j in range(m):
        d1, d2 = rhs(y[j], y[m + j], ts_bu[j], ts_a[j], 1.0)
        out[j] = ts[j] * d1
        out[m + j] = d2


@njit(fastmath=False, cache=True)
def _rk_step(y, f, h, h_abs, m, ts, ts_a, ts_bu, rtol, atol, A, B, E3, E5, K, ys, y_new):
    """One DOP853 step of size ``h`` from ``y`` (slope ``f``) into ``y_new`` (stages in
    ``K``); returns scipy's error norm of the step."""
    n = y.shape[0]
    n_stages = B.shape[0]
    for i in range(n):
        K[0, i] = f[i]
    for s in range(1, n_stages):
        for i in range(n):
            acc = 0.0
            for r in range(s):
                acc += K[r, i] * A[s, r]
            ys[i] = y[i] + acc * h
        _zoh_rhs(ys, m, ts, ts_a, ts_bu, K[s])
    for i in range(n):
        acc = 0.0
        for r in range(n_stages):
            acc += K[r, i] * B[r]
        y_new[i] = y[i] + h * acc
    _zoh_rhs(y_new, m, ts, ts_a, ts_bu, K[n_stages])
    e5 = 0.0
    e3 = 0.0
    for i in range(n):
        sc = atol + max(abs(y[i]), abs(y_new[i])) * rtol
        a5 = 0.0
        a3 = 0.0
        for r in range(n_stages + 1):
            a5 += K[r, i] * E5[r]
            a3 += K[r, i] * E3[r]
        a5 /= sc
        a3 /= sc
        e5 += a5 * a5
        e3 += a3 * a3
    e5 = math.sqrt(e5) ** 2  # as scipy: squared norms from np.linalg.norm
    e3 = math.sqrt(e3) ** 2
    if e5 == 0.0 and e3 == 0.0:
        return 0.0
    denom = math.sqrt((e5 + 0.01 * e3) * n)
    if denom == 0.0:
        # e5 = 0 with e3 subnormal (a state decayed to subnormals): 0 / 0, which numpy (and so
        # scipy) evaluates to NaN, rejecting the step; numba would raise ZeroDivisionError.
        return np.nan
    return h_abs * e5 / denom


@njit(fastmath=False, cache=True)
def zoh_dop853(y0, ts, ts_a, ts_bu, rtol, atol, A, B, C, E3, E5, exponent):
    """Flow of eq. (2) over ``tau`` in ``[0, 1]`` with the input held, by DOP853.

    The algorithm of ``scipy.integrate.DOP853`` stepped from ``tau = 0`` with first step 1
    (as ``rwp.sim.reference.zoh_interval`` calls it), compiled: the same Butcher tableau
    (``A, B, C``), the same embedded 5th/3rd-order error estimate (``E5, E3``) and RMS
    error norm over the whole system, the same step acceptance and step-size factors
    (``RK_*``, ``exponent = -1/8``). Results equal scipy's to rounding (sums in another
    order). ``y0 = (x1, x2)`` of ``m`` runs; ``ts, ts_a, ts_bu`` are ``Ts``, ``Ts a`` and
    ``Ts b u`` per run. Returns ``(y, ok)``; ``ok`` False when the step size fell below
    scipy's minimum (the solver's "failed" status).
    """
    n = y0.shape[0]
    m = n // 2
    n_stages = B.shape[0]
    K = np.empty((n_stages + 1, n))
    y = y0.copy()
    y_new = np.empty(n)
    ys = np.empty(n)
    f = np.empty(n)
    _zoh_rhs(y, m, ts, ts_a, ts_bu, f)
    t = 0.0
    h_abs = 1.0
    while t != 1.0:
        min_step = 10.0 * abs(np.nextafter(t, np.inf) - t)
        if h_abs < min_step:
            h_abs = min_step
        accepted = False
        rejected = False
        while not accepted:
            if h_abs < min_step:
                return y, False
            t_new = t + h_abs
            if t_new > 1.0:
                t_new = 1.0
            h = t_new - t
            h_abs = abs(h)
            err = _rk_step(y, f, h, h_abs, m, ts, ts_a, ts_bu, rtol, atol, A, B, E3, E5, K, ys,
                           y_new)  # fmt: skip
            if err < 1.0:
                if err == 0.0:
                    factor = RK_MAX_FACTOR
                else:
                    factor = RK_SAFETY * err**exponent
                    if not (factor < RK_MAX_FACTOR):
                        factor = RK_MAX_FACTOR
                if rejected and not (factor < 1.0):
                    factor = 1.0
                h_abs *= factor
                accepted = True
            else:
                factor = RK_SAFETY * err**exponent
                h_abs *= factor if factor > RK_MIN_FACTOR else RK_MIN_FACTOR
                rejected = True
        t = t_new
        for i in range(n):
            y[i] = y_new[i]
            f[i] = K[n_stages, i]
    return y, True
