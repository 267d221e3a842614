"""Compiled drivers of the Euler model eq. (4) under any registered law.

Each driver takes the law's scalar kernel as a first-class argument (numba compiles one
specialisation per law and inlines it), and calls the scalar equations of :mod:`rwp.model`
(saturation, eq. (4), the wheel, the divergence rule) that the numpy backend runs on arrays,
so the two backends perform the same IEEE operations (``fastmath`` off) in the same order.

- :func:`trajectories` writes full ``(runs, N)`` arrays.
- :func:`metrics` keeps per-run accumulators only (memory independent of ``N`` apart from an
  optional scratch row of ``N`` samples per block of runs for the x2 band, whose relative
  reference ``max |x2|`` is known only at the end), and tracks the last out-of-band sample of any
  number of x1 bands, so one simulation gives the settling time in several bands.

:func:`metrics` advances up to :data:`LANES` runs together, one time step for all at once
(:func:`_lanes_metrics`): one run at a time, each step waits for the previous one's ``sin``
(a latency bound); taken for many runs at once, the independent ``sin`` calls overlap and
the metrics' accumulators are updated on vector registers. The values are those of the
one-run code (:func:`_one_run`) bit for bit, and the rare runs outside the common case
(non-finite start, divergence) are handed back to it.

A law passed as an argument keeps these drivers out of numba's disk cache (its address is in
the code); ``rwp.sim.per_law`` writes this source once per registered law with ``law`` a
module global instead, which numba caches, and ``rwp.sim.simulate`` calls those.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

from rwp.model import bounded, euler_step, saturate, wheel_step
from rwp.sim.batch import K_TA, K_TB, K_TC, K_TS, K_U, K_W0

#: Runs per ``prange`` item of :func:`metrics` (one x2 scratch row per block).
BLOCK = 64
#: Below this many state-steps (runs x N) the single-thread drivers are used.
SERIAL_BELOW = 200_000
#: At most this many runs are advanced together, one time step for all at once
#: (:func:`_lanes_metrics`); fewer than :data:`MIN_LANES` runs are simulated one at a time.
LANES = 64
MIN_LANES = 8

# Rows of the float accumulators returned by :func:`metrics`.
F_PAST, F_PEAK_U, F_ISE, F_IAE, F_FINAL_X1, F_FINAL_W, F_PEAK_W, F_PEAK_X2 = range(8)
N_FLOAT = 8
# Rows of the integer accumulators.
I_LAST2, I_NFIN_U, I_NAT_U, I_FELL, I_DIVERGED_AT, I_NSIGN_U = range(6)
N_INT = 6


@njit(fastmath=False, cache=True)
def row(P, i):
    """Row ``i`` of ``P`` ``(runs, N_P)`` as a tuple of ``N_P`` (= 8) floats."""
    return (P[i, 0], P[i, 1], P[i, 2], P[i, 3], P[i, 4], P[i, 5], P[i, 6], P[i, 7])


@njit(fastmath=False, cache=True)
def _trajectory(law, i, x0, P, K, thr, x1o, x2o, uo, wo, div_at):
    """Run ``i`` into row ``i`` of the output arrays."""
    N = x1o.shape[1]
    xa, xb, wv = x0[i, 0], x0[i, 1], K[i, K_W0]
    x1o[i, 0], x2o[i, 0], wo[i, 0] = xa, xb, wv
    div_at[i] = -1
    first_nan = N  # first sample of the NaN tail (N: none)
    if not (math.isfinite(xa) and math.isfinite(xb)):
        div_at[i] = 0
        uo[i, 0] = np.nan
        first_nan = 1
    else:
        p = row(P, i)
        ts, ta, tb, tc, ub = K[i, K_TS], K[i, K_TA], K[i, K_TB], K[i, K_TC], K[i, K_U]
        for k in range(N):
            u = saturate(law(xa, xb, p), ub)
            uo[i, k] = u
            if k == N - 1:
                break
            n1, n2 = euler_step(xa, xb, u, ts, ta, tb)
            if not bounded(n1, n2, u, thr):
                div_at[i] = k + 1
                first_nan = k + 1
                break
            xa, xb, wv = n1, n2, wheel_step(wv, tc, u)
            x1o[i, k + 1], x2o[i, k + 1], wo[i, k + 1] = xa, xb, wv
    for j in range(first_nan, N):
        x1o[i, j] = x2o[i, j] = wo[i, j] = uo[i, j] = np.nan


@njit(parallel=True, fastmath=False, cache=True)
def trajectories(law, x0, P, K, thr, x1o, x2o, uo, wo, div_at):
    """Fill ``x1o, x2o, uo, wo`` (each ``(runs, N)``) and ``div_at`` (``(runs,)``, -1: no).

    One run at a time per thread: each run's rows are written in order. (Advancing many runs
    together, as :func:`metrics` does, measured 0.4-0.5x of this here: the interleaved
    stores into many rows cost more than the overlapped ``sin`` calls save.)
    """
    for i in prange(x0.shape[0]):
        _trajectory(law, i, x0, P, K, thr, x1o, x2o, uo, wo, div_at)


@njit(fastmath=False, cache=True)
def trajectories_serial(law, x0, P, K, thr, x1o, x2o, uo, wo, div_at):
    """:func:`trajectories` on one thread (no thread start-up: small batches)."""
    for i in range(x0.shape[0]):
        _trajectory(law, i, x0, P, K, thr, x1o, x2o, uo, wo, div_at)


@njit(fastmath=False, cache=True)
def _x2_last_outside(buf, N, x2_mode, x2_value, peak_x2):
    """Last sample of ``buf`` outside the x2 band (-1: none): relative to ``max |x2|``
    (``x2_mode`` 1) or absolute (2)."""
    w2 = x2_value * peak_x2 if x2_mode == 1 else x2_value
    for k in range(N - 1, -1, -1):
        if not (abs(buf[k]) <= w2):
            return k
    return -1


@njit(fastmath=False, cache=True)
def _run_metrics(law, i, x0, P, K, W, thr, N, x2_mode, limit, rtol, buf, lx, fout, iout):
    """Simulate run ``i``, folding each sample into local accumulators (NaN semantics of
    ``rwp.metrics``); writes ``fout[:, i]``, ``iout[:, i]`` and ``lx`` (last sample outside
    each band of ``W``). Returns the first sample of the NaN tail (``N``: none)."""
    xa, xb, wv = x0[i, 0], x0[i, 1], K[i, K_W0]
    p = row(P, i)
    ts, ta, tb, tc, ub = K[i, K_TS], K[i, K_TA], K[i, K_TB], K[i, K_TC], K[i, K_U]
    sgn, ub_lo = np.sign(xa), (ub * (1 - rtol) if math.isfinite(ub) else np.inf)
    wd = W[0, i]  # the first band in a local: the common case is one band
    last1 = -1
    for j in range(1, W.shape[0]):
        lx[j] = -1
    past = peak_u = s_ise = s_iae = peak_x2 = peak_w = 0.0
    nfin_u = nat_u = nsign = prev_sign = fell = 0
    diverged_at, first_nan = -1, N
    alive = math.isfinite(xa) and math.isfinite(xb)
    if not alive:
        diverged_at, first_nan = 0, 1
    for k in range(N):
        # The law before any branch: its block dominates the Euler step, so the compiler
        # computes sin(x1) once for both (under `if alive:` it was computed twice).
        u = saturate(law(xa, xb, p), ub)
        if not alive:
            u = np.nan
        ax1 = abs(xa)
        if not (ax1 <= wd):
            last1 = k
        for j in range(1, W.shape[0]):
            if not (ax1 <= W[j, i]):
                lx[j] = k
        v = -sgn * xa
        if v > past:  # NaN is skipped
            past = v
        if math.isfinite(u):
            au = abs(u)
            peak_u = max(peak_u, au)
            nfin_u += 1
            if au >= ub_lo:
                nat_u += 1
            su = 1 if u > 0 else (-1 if u < 0 else 0)  # sign changes, zeros skipped
            if su != 0:
                if prev_sign != 0 and su != prev_sign:
                    nsign += 1
                prev_sign = su
        s_ise += xa * xa
        s_iae += ax1
        if not (ax1 <= limit):
            fell = 1
        if math.isfinite(xb):
            peak_x2 = max(peak_x2, abs(xb))
        if math.isfinite(wv):
            peak_w = max(peak_w, abs(wv))
        if x2_mode != 0:
            buf[k] = xb
        if k == N - 1 or not alive:
            break
        n1, n2 = euler_step(xa, xb, u, ts, ta, tb)
        if not bounded(n1, n2, u, thr):
            diverged_at, first_nan = k + 1, k + 1
            break
        xa, xb, wv = n1, n2, wheel_step(wv, tc, u)
    fout[F_PAST, i], fout[F_PEAK_U, i], fout[F_ISE, i], fout[F_IAE, i] = past, peak_u, s_ise, s_iae
    fout[F_FINAL_X1, i], fout[F_FINAL_W, i], fout[F_PEAK_W, i] = xa, wv, peak_w
    fout[F_PEAK_X2, i] = peak_x2
    iout[I_NFIN_U, i], iout[I_NAT_U, i], iout[I_NSIGN_U, i] = nfin_u, nat_u, nsign
    iout[I_FELL, i], iout[I_DIVERGED_AT, i] = fell, diverged_at
    lx[0] = last1
    return first_nan


@njit(fastmath=False, cache=True)
def _one_run(law, i, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx, fout, iout,
             lout):  # fmt: skip
    """:func:`_run_metrics`, then the NaN tail of a diverged run accounted for as
    ``rwp.metrics`` accounts for NaN samples (outside every band, fell, NaN sums and final
    values), and the x2 band's last outside sample."""
    first_nan = _run_metrics(law, i, x0, P, K, W, thr, N, x2_mode, limit, rtol, buf, lx,
                             fout, iout)  # fmt: skip
    last2 = -1
    if first_nan < N:
        last2 = N - 1
        for j in range(W.shape[0]):
            lx[j] = N - 1
        iout[I_FELL, i] = 1
        fout[F_ISE, i] = fout[F_IAE, i] = fout[F_FINAL_X1, i] = fout[F_FINAL_W, i] = np.nan
    elif x2_mode != 0:
        last2 = _x2_last_outside(buf, N, x2_mode, x2_value, fout[F_PEAK_X2, i])
    iout[I_LAST2, i] = last2
    for j in range(W.shape[0]):
        lout[j, i] = lx[j]


@njit(fastmath=False, cache=True)
def _lanes_metrics(law, i0, L, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx,
                   fout, iout, lout):  # fmt: skip
    """Runs ``i0 .. i0 + L - 1`` (``L <= LANES``) advanced together: the per-run values of
    :func:`_one_run`, bit for bit.

    Why hand-written: one run at a time, each step waits for the previous one (``sin`` and
    the law's multiply-adds form one dependency chain) and every ``sin`` call spills the
    metrics' accumulators; no library interleaves independent scalar recurrences. Here each
    time step is taken for all ``L`` runs at once: first the law and eq. (4) run by run (the
    independent ``sin`` calls overlap in the processor), then each accumulator of
    :func:`_run_metrics` in a loop of its own over the runs, with no call and no branch, which
    the compiler runs on vector registers (merged into fewer loops, the compiler no longer
    vectorises them: measured 0.75x). Each run's values are folded in sample order, so
    sums and extremes are the same as one run at a time.

    Only the common case is handled here: a run that starts non-finite, leaves the
    divergence bound, or has a non-finite input or wheel speed is marked (its state is then
    held at the origin) and simulated again by :func:`_one_run`, so the rare cases keep the
    semantics of one place.
    """
    nb = W.shape[0]
    pl = np.empty((LANES, 8))
    ts, ta, tb, tc = np.empty(LANES), np.empty(LANES), np.empty(LANES), np.empty(LANES)
    ub, ub_lo, sgn, wd = np.empty(LANES), np.empty(LANES), np.empty(LANES), np.empty(LANES)
    wl = np.empty((nb, LANES))
    xa, xb, wv = np.empty(LANES), np.empty(LANES), np.empty(LANES)
    U, N1, N2 = np.empty(LANES), np.empty(LANES), np.empty(LANES)
    past, peak_u, s_ise, s_iae = np.zeros(LANES), np.zeros(LANES), np.zeros(LANES), np.zeros(LANES)
    peak_x2, peak_w = np.zeros(LANES), np.zeros(LANES)
    nat_u, nsign = np.zeros(LANES, dtype=np.int64), np.zeros(LANES, dtype=np.int64)
    prev, fell = np.zeros(LANES, dtype=np.int64), np.zeros(LANES, dtype=np.int64)
    bad = np.zeros(LANES, dtype=np.int64)
    last = np.full((nb, LANES), -1, dtype=np.int64)
    for j in range(L):
        i = i0 + j
        for q in range(8):
            pl[j, q] = P[i, q]
        ts[j], ta[j], tb[j], tc[j] = K[i, K_TS], K[i, K_TA], K[i, K_TB], K[i, K_TC]
        ub[j] = K[i, K_U]
        ub_lo[j] = ub[j] * (1 - rtol) if math.isfinite(ub[j]) else np.inf
        xa[j], xb[j], wv[j] = x0[i, 0], x0[i, 1], K[i, K_W0]
        sgn[j] = np.sign(xa[j])
        wd[j] = W[0, i]
        for b in range(nb):
            wl[b, j] = W[b, i]
        if not (math.isfinite(xa[j]) and math.isfinite(xb[j])):
            bad[j] = 1
            xa[j] = xb[j] = 0.0
    for k in range(N):
        for j in range(L):
            a, b = xa[j], xb[j]
            u = saturate(law(a, b, row(pl, j)), ub[j])
            U[j] = u
            N1[j], N2[j] = euler_step(a, b, u, ts[j], ta[j], tb[j])
        for j in range(L):
            last[0, j] = k if not (abs(xa[j]) <= wd[j]) else last[0, j]
        for b in range(1, nb):
            for j in range(L):
                last[b, j] = k if not (abs(xa[j]) <= wl[b, j]) else last[b, j]
        for j in range(L):
            v = -sgn[j] * xa[j]
            past[j] = v if v > past[j] else past[j]
        for j in range(L):
            au = abs(U[j])
            peak_u[j] = au if au > peak_u[j] else peak_u[j]
            nat_u[j] += 1 if au >= ub_lo[j] else 0
        for j in range(L):
            u = U[j]
            su = 1 if u > 0 else (-1 if u < 0 else 0)
            ps = prev[j]
            nsign[j] += 1 if (su != 0) & (ps != 0) & (su != ps) else 0
            prev[j] = su if su != 0 else ps
        for j in range(L):
            a = xa[j]
            s_ise[j] += a * a
            s_iae[j] += abs(a)
        for j in range(L):
            fell[j] |= 1 if not (abs(xa[j]) <= limit) else 0
        for j in range(L):
            ab = abs(xb[j])
            peak_x2[j] = ab if ab > peak_x2[j] else peak_x2[j]
            aw = abs(wv[j])
            peak_w[j] = aw if aw > peak_w[j] else peak_w[j]
        if x2_mode != 0:
            for j in range(L):
                buf[j, k] = xb[j]
        if k == N - 1:
            for j in range(L):
                bad[j] |= 0 if abs(U[j]) < np.inf else 1
            break
        for j in range(L):
            n1, n2, u = N1[j], N2[j], U[j]
            ok = (abs(n1) <= thr) & (abs(n2) <= thr) & (abs(u) < np.inf)
            bad[j] |= 0 if ok else 1
            xa[j] = n1 if ok else 0.0
            xb[j] = n2 if ok else 0.0
            wv[j] = wheel_step(wv[j], tc[j], u)
    for j in range(L):
        i = i0 + j
        if bad[j] != 0 or not math.isfinite(wv[j]):
            _one_run(law, i, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf[j], lx,
                     fout, iout, lout)  # fmt: skip
            continue
        fout[F_PAST, i], fout[F_PEAK_U, i], fout[F_ISE, i] = past[j], peak_u[j], s_ise[j]
        fout[F_IAE, i], fout[F_FINAL_X1, i], fout[F_FINAL_W, i] = s_iae[j], xa[j], wv[j]
        fout[F_PEAK_W, i], fout[F_PEAK_X2, i] = peak_w[j], peak_x2[j]
        iout[I_NFIN_U, i], iout[I_NAT_U, i], iout[I_NSIGN_U, i] = N, nat_u[j], nsign[j]
        iout[I_FELL, i], iout[I_DIVERGED_AT, i] = fell[j], -1
        last2 = -1
        if x2_mode != 0:
            last2 = _x2_last_outside(buf[j], N, x2_mode, x2_value, peak_x2[j])
        iout[I_LAST2, i] = last2
        for b in range(nb):
            lout[b, i] = last[b, j]


@njit(fastmath=False, cache=True)
def _metrics_range(law, lo, hi, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx,
                   fout, iout, lout):  # fmt: skip
    """Runs ``lo .. hi - 1``: groups of up to :data:`LANES` runs (:func:`_lanes_metrics`), a
    group of fewer than :data:`MIN_LANES` one run at a time. ``buf``: ``(LANES, N or 0)``."""
    i = lo
    while i < hi:
        L = min(LANES, hi - i)
        if L >= MIN_LANES:
            _lanes_metrics(law, i, L, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf,
                           lx, fout, iout, lout)  # fmt: skip
        else:
            for r in range(i, i + L):
                _one_run(law, r, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf[0],
                         lx, fout, iout, lout)  # fmt: skip
        i += L


@njit(parallel=True, fastmath=False, cache=True)
def metrics(law, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol):
    """Per-run accumulators of an ``N``-sample simulation, without storing trajectories.

    ``W`` ``(bands, runs)``: half-widths of the x1 bands. ``x2_mode``: 0 = no x2 band, 1 =
    relative to ``max |x2|``, 2 = absolute ``x2_value``. Returns ``(floats (N_FLOAT, runs),
    ints (N_INT, runs), lasts (bands, runs))`` (rows ``F_*``, ``I_*``; ``lasts``: the last
    sample outside each band, -1 if none). ``prange`` runs over blocks of ``BLOCK`` runs,
    each advanced :data:`LANES` runs at a time (:func:`_lanes_metrics`).
    """
    n = x0.shape[0]
    fout = np.zeros((N_FLOAT, n))
    iout = np.zeros((N_INT, n), dtype=np.int64)
    lout = np.zeros((W.shape[0], n), dtype=np.int64)
    for blk in prange((n + BLOCK - 1) // BLOCK):
        buf = np.empty((LANES, N if x2_mode != 0 else 0))
        lx = np.empty(W.shape[0], dtype=np.int64)
        _metrics_range(law, blk * BLOCK, min((blk + 1) * BLOCK, n), x0, P, K, W, thr, N,
                       x2_mode, x2_value, limit, rtol, buf, lx, fout, iout, lout)  # fmt: skip
    return fout, iout, lout


@njit(fastmath=False, cache=True)
def metrics_serial(law, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol):
    """:func:`metrics` on one thread (no thread start-up: small batches)."""
    n = x0.shape[0]
    fout = np.zeros((N_FLOAT, n))
    iout = np.zeros((N_INT, n), dtype=np.int64)
    lout = np.zeros((W.shape[0], n), dtype=np.int64)
    buf = np.empty((LANES, N if x2_mode != 0 else 0))
    lx = np.empty(W.shape[0], dtype=np.int64)
    _metrics_range(law, 0, n, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx,
                   fout, iout, lout)  # fmt: skip
    return fout, iout, lout
