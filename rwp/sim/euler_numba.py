"""Compiled drivers of the Euler model eq. (4) under any registered law.

Each driver takes the law's scalar kernel as a first-class argument (numba compiles one
specialisation per law and inlines it), and calls the scalar equations of :mod:`rwp.model`
(saturation, eq. (4), the wheel, the divergence rule) that the numpy backend runs on arrays,
so the two backends perform the same IEEE operations (``fastmath`` off) in the same order.

Runs are advanced in *lanes*: a thread takes ``LANES`` runs and advances all of them by one
sample before the next, so the ``sin`` calls (and divisions) of independent runs overlap in
the processor instead of waiting on one run's step-to-step dependency. Lanes change the order
in which runs are visited, never the arithmetic of a run: results are bit-identical to one
run at a time.

- :func:`trajectories` writes full ``(runs, N)`` arrays.
- :func:`metrics` keeps per-run accumulators only (memory independent of ``N`` apart from an
  optional scratch row of ``N`` samples per lane for the x2 band, whose relative reference
  ``max |x2|`` is known only at the end), and tracks the last out-of-band sample of any
  number of x1 bands, so one simulation gives the settling time in several bands.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rwp.model import bounded, euler_step, saturate, wheel_step
from rwp.sim.batch import K_TA, K_TB, K_TC, K_TS, K_U, K_W0

#: Runs advanced together by one thread.
LANES = 16
#: Below this many state-steps (runs x N) the single-thread drivers are used.
SERIAL_BELOW = 200_000

# Rows of the float accumulators returned by :func:`metrics`.
F_PAST, F_PEAK_U, F_ISE, F_IAE, F_FINAL_X1, F_FINAL_W, F_PEAK_W, F_PEAK_X2 = range(8)
N_FLOAT = 8
# Rows of the integer accumulators.
I_LAST2, I_NFIN_U, I_NAT_U, I_FELL, I_DIVERGED_AT, I_NSIGN_U, I_PREV_SIGN = range(7)
N_INT = 7
# Rows of the per-lane state.
_X1, _X2, _W = range(3)


@njit(fastmath=False, cache=True)
def _trajectory_lanes(law, i0, m, x0, P, K, thr, x1o, x2o, uo, wo, div_at):
    """Runs ``i0 .. i0+m-1`` (``m <= LANES``) into their rows of the output arrays."""
    N = x1o.shape[1]
    live = np.zeros(LANES, dtype=np.bool_)
    for j in range(m):
        i = i0 + j
        x1o[i, 0], x2o[i, 0], wo[i, 0] = x0[i, 0], x0[i, 1], K[i, K_W0]
        div_at[i] = -1
        live[j] = math.isfinite(x0[i, 0]) and math.isfinite(x0[i, 1])
        if not live[j]:
            div_at[i] = 0
            uo[i, 0] = np.nan
    for k in range(N):
        active = False
        for j in range(m):
            if not live[j]:
                continue
            active = True
            i = i0 + j
            xa, xb = x1o[i, k], x2o[i, k]
            u = saturate(law(xa, xb, P[i]), K[i, K_U])
            uo[i, k] = u
            if k == N - 1:
                continue
            n1, n2 = euler_step(xa, xb, u, K[i, K_TS], K[i, K_TA], K[i, K_TB])
            x1o[i, k + 1], x2o[i, k + 1] = n1, n2
            wo[i, k + 1] = wheel_step(wo[i, k], K[i, K_TC], u)
            if not bounded(n1, n2, u, thr):
                div_at[i] = k + 1
                live[j] = False
        if not active:
            break
    for j in range(m):
        i = i0 + j
        start = N if div_at[i] < 0 else max(div_at[i], 1)
        for kk in range(start, N):
            x1o[i, kk] = x2o[i, kk] = wo[i, kk] = uo[i, kk] = np.nan


@njit(parallel=True, fastmath=False, cache=True)
def trajectories(law, x0, P, K, thr, x1o, x2o, uo, wo, div_at):
    """Fill ``x1o, x2o, uo, wo`` (each ``(runs, N)``) and ``div_at`` (``(runs,)``, -1: no)."""
    n = x0.shape[0]
    for blk in prange((n + LANES - 1) // LANES):
        i0 = blk * LANES
        _trajectory_lanes(law, i0, min(LANES, n - i0), x0, P, K, thr, x1o, x2o, uo, wo, div_at)


@njit(fastmath=False, cache=True)
def trajectories_serial(law, x0, P, K, thr, x1o, x2o, uo, wo, div_at):
    """:func:`trajectories` on one thread (no thread start-up: small batches)."""
    n = x0.shape[0]
    for i0 in range(0, n, LANES):
        _trajectory_lanes(law, i0, min(LANES, n - i0), x0, P, K, thr, x1o, x2o, uo, wo, div_at)


@njit(fastmath=False, cache=True)
def _fold(j, k, xa, xb, u, wv, i, W, ub_lo, limit, S, fa, ia, la, buf):
    """Fold sample ``k`` of lane ``j`` (run ``i``) into its accumulators (NaN semantics of
    ``rwp.metrics``: a NaN sample is outside every band)."""
    ax1 = abs(xa)
    for b in range(W.shape[0]):
        if not (ax1 <= W[b, i]):
            la[b, j] = k
    v = -S[3, j] * xa
    if v > fa[F_PAST, j]:
        fa[F_PAST, j] = v
    if math.isfinite(u):
        au = abs(u)
        if au > fa[F_PEAK_U, j]:
            fa[F_PEAK_U, j] = au
        ia[I_NFIN_U, j] += 1
        if au >= ub_lo:
            ia[I_NAT_U, j] += 1
        su = 1 if u > 0 else (-1 if u < 0 else 0)  # sign changes, zeros skipped
        if su != 0:
            if ia[I_PREV_SIGN, j] != 0 and su != ia[I_PREV_SIGN, j]:
                ia[I_NSIGN_U, j] += 1
            ia[I_PREV_SIGN, j] = su
    fa[F_ISE, j] += xa * xa
    fa[F_IAE, j] += ax1
    if not (ax1 <= limit):
        ia[I_FELL, j] = 1
    ax2 = abs(xb)
    if ax2 > fa[F_PEAK_X2, j] and math.isfinite(ax2):
        fa[F_PEAK_X2, j] = ax2
    aw = abs(wv)
    if aw > fa[F_PEAK_W, j] and math.isfinite(aw):
        fa[F_PEAK_W, j] = aw
    if buf.shape[1] > k:
        buf[j, k] = xb


@njit(fastmath=False, cache=True)
def _finish_lane(j, i, N, x2_mode, x2_value, S, fa, ia, la, buf, fout, iout, lout):
    """Account for the NaN tail of a diverged run, find the x2 band's last outside sample,
    and write lane ``j``'s accumulators to column ``i`` of the outputs."""
    last2 = -1
    d = ia[I_DIVERGED_AT, j]
    if d >= 0 and max(d, 1) < N:  # a NaN tail: outside every band, fell, NaN sums
        last2 = N - 1
        for b in range(la.shape[0]):
            la[b, j] = N - 1
        ia[I_FELL, j] = 1
        fa[F_ISE, j] = fa[F_IAE, j] = S[_X1, j] = S[_W, j] = np.nan
    elif x2_mode != 0:
        w2 = x2_value * fa[F_PEAK_X2, j] if x2_mode == 1 else x2_value
        for k in range(N - 1, -1, -1):
            if not (abs(buf[j, k]) <= w2):
                last2 = k
                break
    fa[F_FINAL_X1, j], fa[F_FINAL_W, j] = S[_X1, j], S[_W, j]
    ia[I_LAST2, j] = last2
    for r in range(N_FLOAT):
        fout[r, i] = fa[r, j]
    for r in range(N_INT):
        iout[r, i] = ia[r, j]
    for b in range(la.shape[0]):
        lout[b, i] = la[b, j]


@njit(fastmath=False, cache=True)
def _metrics_lanes(law, i0, m, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf,
                   fout, iout, lout):  # fmt: skip
    """Runs ``i0 .. i0+m-1`` (``m <= LANES``), advanced together sample by sample."""
    S = np.zeros((4, LANES))  # x1, x2, wheel, sign(x1(0))
    fa = np.zeros((N_FLOAT, LANES))
    ia = np.zeros((N_INT, LANES), dtype=np.int64)
    la = np.full((W.shape[0], LANES), -1, dtype=np.int64)
    live = np.zeros(LANES, dtype=np.bool_)
    for j in range(m):
        i = i0 + j
        S[_X1, j], S[_X2, j], S[_W, j] = x0[i, 0], x0[i, 1], K[i, K_W0]
        S[3, j] = np.sign(x0[i, 0])
        ia[I_DIVERGED_AT, j] = -1
        live[j] = True
    for k in range(N):
        active = False
        for j in range(m):
            if not live[j]:
                continue
            active = True
            i = i0 + j
            xa, xb, wv = S[_X1, j], S[_X2, j], S[_W, j]
            alive = k > 0 or (math.isfinite(xa) and math.isfinite(xb))
            u = saturate(law(xa, xb, P[i]), K[i, K_U]) if alive else np.nan
            ub = K[i, K_U]
            ub_lo = ub * (1 - rtol) if math.isfinite(ub) else np.inf
            _fold(j, k, xa, xb, u, wv, i, W, ub_lo, limit, S, fa, ia, la, buf)
            if not alive:
                ia[I_DIVERGED_AT, j] = 0
                live[j] = False
                continue
            if k == N - 1:
                continue
            n1, n2 = euler_step(xa, xb, u, K[i, K_TS], K[i, K_TA], K[i, K_TB])
            if not bounded(n1, n2, u, thr):
                ia[I_DIVERGED_AT, j] = k + 1
                live[j] = False
                continue
            S[_W, j] = wheel_step(wv, K[i, K_TC], u)
            S[_X1, j], S[_X2, j] = n1, n2
        if not active:
            break
    for j in range(m):
        _finish_lane(j, i0 + j, N, x2_mode, x2_value, S, fa, ia, la, buf, fout, iout, lout)


@njit(parallel=True, fastmath=False, cache=True)
def metrics(law, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol):
    """Per-run accumulators of an ``N``-sample simulation, without storing trajectories.

    ``W`` ``(bands, runs)``: half-widths of the x1 bands. ``x2_mode``: 0 = no x2 band, 1 =
    relative to ``max |x2|``, 2 = absolute ``x2_value``. Returns ``(floats (N_FLOAT, runs),
    ints (N_INT, runs), lasts (bands, runs))`` (rows ``F_*``, ``I_*``; ``lasts``: the last
    sample outside each band, -1 if none). Samples of the NaN tail after a divergence are
    accounted for as ``rwp.metrics`` accounts for NaN samples.
    """
    n = x0.shape[0]
    fout = np.zeros((N_FLOAT, n))
    iout = np.zeros((N_INT, n), dtype=np.int64)
    lout = np.zeros((W.shape[0], n), dtype=np.int64)
    for blk in prange((n + LANES - 1) // LANES):
        i0 = blk * LANES
        buf = np.empty((LANES, N if x2_mode != 0 else 0))
        _metrics_lanes(law, i0, min(LANES, n - i0), x0, P, K, W, thr, N, x2_mode, x2_value,
                       limit, rtol, buf, fout, iout, lout)  # fmt: skip
    return fout, iout, lout


@njit(fastmath=False, cache=True)
def metrics_serial(law, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol):
    """:func:`metrics` on one thread (no thread start-up: small batches)."""
    n = x0.shape[0]
    fout = np.zeros((N_FLOAT, n))
    iout = np.zeros((N_INT, n), dtype=np.int64)
    lout = np.zeros((W.shape[0], n), dtype=np.int64)
    buf = np.empty((LANES, N if x2_mode != 0 else 0))
    for i0 in range(0, n, LANES):
        _metrics_lanes(law, i0, min(LANES, n - i0), x0, P, K, W, thr, N, x2_mode, x2_value,
                       limit, rtol, buf, fout, iout, lout)  # fmt: skip
    return fout, iout, lout
