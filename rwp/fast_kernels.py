"""Compiled (numba) kernels of the fast simulator: the Euler model eq. (4) under
``u = sat(G1 x1 + G2 x2 + G3 sin x1)`` (see ``rwp.fast_gains``).

The arithmetic follows ``rwp.simulate.simulate`` operation by operation (same sample
convention, same divergence rule, NaN after divergence), with ``fastmath=False`` so that
every operation is IEEE-rounded as numpy rounds it. Importing this module requires numba;
``rwp.fast`` guards the import and falls back to numpy.

Two kernels:

- :func:`trajectories_kernel` writes full ``(runs, N)`` arrays, one run per ``prange`` item.
- :func:`metrics_kernel` keeps only per-run accumulators in local scalars (memory
  independent of ``N`` apart from an optional scratch row of ``N`` samples per block of
  runs for the x2 band, whose relative reference ``max |x2|`` is known only at the end).
  ``prange`` runs over blocks of ``BLOCK`` runs, then runs, then samples. Besides the
  band of ``P`` it tracks the last out-of-band sample of any number of further x1 bands
  (``W``), so that one simulation gives the settling time in several bands.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit, prange

#: Below this many state-steps (runs x N) the single-thread kernels are used.
SERIAL_BELOW = 200_000

#: Runs per ``prange`` item in :func:`metrics_kernel` (one scratch row per block).
BLOCK = 64

# Rows of the per-run constants array ``P`` (see :func:`constants`).
P_G1, P_G2, P_G3, P_TS, P_TA, P_TB, P_TC, P_U, P_W0, P_WIDTH1 = range(10)
N_CONST = 10

# Row indices of the float accumulators returned by metrics_kernel.
F_PAST, F_PEAK_U, F_ISE, F_IAE, F_FINAL_X1, F_FINAL_W, F_PEAK_W, F_PEAK_X2 = range(8)
N_FLOAT = 8
# Row indices of the integer accumulators.
I_LAST1, I_LAST2, I_NFIN_U, I_NAT_U, I_FELL, I_DIVERGED_AT, I_NSIGN_U = range(7)
N_INT = 7


def constants(g1, g2, g3, a, b, c, Ts, U, w0, width1):
    """Stack the per-run constants into ``P`` ``(N_CONST, runs)``.

    ``Ts a``, ``Ts b``, ``Ts c`` are formed here once; ``rwp.simulate`` forms the same
    products first in each step (``ts * a * sin``), so the rounding is identical.
    """
    return np.ascontiguousarray(np.stack([g1, g2, g3, Ts, Ts * a, Ts * b, Ts * c, U, w0, width1]))


@njit(fastmath=False, cache=True)
def _run_trajectory(i, x0, P, thr, x1o, x2o, uo, wo, div_at):
    """Simulate run ``i`` into row ``i`` of the output arrays."""
    N = x1o.shape[1]
    xa = x0[i, 0]
    xb = x0[i, 1]
    wv = P[P_W0, i]
    x1o[i, 0] = xa
    x2o[i, 0] = xb
    wo[i, 0] = wv
    div_at[i] = -1
    first_nan = N  # first sample index of the NaN tail (N = none)
    if not (math.isfinite(xa) and math.isfinite(xb)):
        div_at[i] = 0
        uo[i, 0] = np.nan
        first_nan = 1
    else:
        ga, gb, gc = P[P_G1, i], P[P_G2, i], P[P_G3, i]
        ts, ka, kb, kc = P[P_TS, i], P[P_TA, i], P[P_TB, i], P[P_TC, i]
        ub = P[P_U, i]
        for k in range(N):
            s = math.sin(xa)
            u = ga * xa + gb * xb + gc * s
            if u > ub:
                u = ub
            elif u < -ub:
                u = -ub
            uo[i, k] = u
            if k == N - 1:
                break
            n1 = ts * xb + xa
            n2 = ka * s + xb - kb * u
            nw = wv + kc * u
            if (
                not (math.isfinite(n1) and math.isfinite(n2) and math.isfinite(u))
                or abs(n1) > thr
                or abs(n2) > thr
            ):
                div_at[i] = k + 1
                first_nan = k + 1
                break
            xa = n1
            xb = n2
            wv = nw
            x1o[i, k + 1] = xa
            x2o[i, k + 1] = xb
            wo[i, k + 1] = wv
    for j in range(first_nan, N):
        x1o[i, j] = np.nan
        x2o[i, j] = np.nan
        wo[i, j] = np.nan
        uo[i, j] = np.nan


@njit(parallel=True, fastmath=False, cache=True)
def trajectories_kernel(x0, P, thr, x1o, x2o, uo, wo, div_at):
    """Fill ``x1o, x2o, uo, wo`` (each ``(runs, N)``) and ``div_at`` (``(runs,)``, -1 = no)."""
    for i in prange(x1o.shape[0]):
        _run_trajectory(i, x0, P, thr, x1o, x2o, uo, wo, div_at)


@njit(fastmath=False, cache=True)
def trajectories_kernel_serial(x0, P, thr, x1o, x2o, uo, wo, div_at):
    """:func:`trajectories_kernel` on one thread (no thread start-up: small batches)."""
    for i in range(x1o.shape[0]):
        _run_trajectory(i, x0, P, thr, x1o, x2o, uo, wo, div_at)


@njit(fastmath=False, cache=True)
def _run_metrics(i, x0, P, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx, fout, iout, lout):
    """Simulate run ``i`` and write its accumulators to ``fout[:, i]``, ``iout[:, i]`` and
    ``lout[:, i]`` (the last sample outside each further band ``W[:, i]``).

    Every accumulator is a local scalar (kept in registers); ``buf`` (length ``N``) holds
    the x2 samples when an x2 band is asked for; ``lx`` is scratch of ``W.shape[0]`` items.
    """
    xa = x0[i, 0]
    xb = x0[i, 1]
    wv = P[P_W0, i]
    ub = P[P_U, i]
    ga, gb, gc = P[P_G1, i], P[P_G2, i], P[P_G3, i]
    ts, ka, kb, kc = P[P_TS, i], P[P_TA, i], P[P_TB, i], P[P_TC, i]
    wd = P[P_WIDTH1, i]
    sgn = np.sign(xa)
    ub_lo = ub * (1 - rtol)
    ub_finite = math.isfinite(ub)
    x2_on = x2_mode != 0
    nbx = W.shape[0]
    for j in range(nbx):
        lx[j] = -1
    last1 = -1
    past = 0.0
    peak_u = 0.0
    nfin_u = 0
    nat_u = 0
    nsign_u = 0  # sign changes of u (zeros skipped), as rwp.metrics.sign_changes_per_s
    prev_sign = 0
    s_ise = 0.0
    s_iae = 0.0
    fell = 0
    peak_x2 = 0.0
    peak_w = 0.0
    diverged_at = -1
    first_nan = N  # first sample of the NaN tail (N = none)
    alive = math.isfinite(xa) and math.isfinite(xb)
    if not alive:
        diverged_at = 0
        first_nan = 1
    for k in range(N):
        # the control of sample k (NaN for a run that is not alive at k = 0)
        if alive:
            sn = math.sin(xa)
            u = ga * xa + gb * xb + gc * sn
            if u > ub:
                u = ub
            elif u < -ub:
                u = -ub
        else:
            sn = 0.0
            u = np.nan
        # fold sample k into the metrics (NaN semantics of rwp.metrics)
        ax1 = abs(xa)
        if not (ax1 <= wd):
            last1 = k
        for j in range(nbx):
            if not (ax1 <= W[j, i]):
                lx[j] = k
        v = -sgn * xa
        if v > past:
            past = v
        if math.isfinite(u):
            au = abs(u)
            if au > peak_u:
                peak_u = au
            nfin_u += 1
            if ub_finite and au >= ub_lo:
                nat_u += 1
            su = 1 if u > 0 else (-1 if u < 0 else 0)
            if su != 0:
                if prev_sign != 0 and su != prev_sign:
                    nsign_u += 1
                prev_sign = su
        s_ise += xa * xa
        s_iae += ax1
        if not (ax1 <= limit):
            fell = 1
        ax2 = abs(xb)
        if ax2 > peak_x2 and math.isfinite(ax2):
            peak_x2 = ax2
        aw = abs(wv)
        if aw > peak_w and math.isfinite(aw):
            peak_w = aw
        if x2_on:
            buf[k] = xb
        if k == N - 1 or not alive:
            break
        # Euler step eq. (4), operation order as rwp.simulate
        n1 = ts * xb + xa
        n2 = ka * sn + xb - kb * u
        nw = wv + kc * u
        if (
            not (math.isfinite(n1) and math.isfinite(n2) and math.isfinite(u))
            or abs(n1) > thr
            or abs(n2) > thr
        ):
            diverged_at = k + 1
            first_nan = k + 1
            break
        xa = n1
        xb = n2
        wv = nw
    last2 = -1
    if first_nan < N:  # the NaN tail: outside every band, fell, NaN sums and final values
        last1 = N - 1
        last2 = N - 1
        for j in range(nbx):
            lx[j] = N - 1
        fell = 1
        s_ise = np.nan
        s_iae = np.nan
        xa = np.nan
        wv = np.nan
    elif x2_on:
        w2 = x2_value * peak_x2 if x2_mode == 1 else x2_value
        for k in range(N - 1, -1, -1):
            if not (abs(buf[k]) <= w2):
                last2 = k
                break
    fout[F_PAST, i] = past
    fout[F_PEAK_U, i] = peak_u
    fout[F_ISE, i] = s_ise
    fout[F_IAE, i] = s_iae
    fout[F_FINAL_X1, i] = xa
    fout[F_FINAL_W, i] = wv
    fout[F_PEAK_W, i] = peak_w
    fout[F_PEAK_X2, i] = peak_x2
    iout[I_LAST1, i] = last1
    iout[I_LAST2, i] = last2
    iout[I_NFIN_U, i] = nfin_u
    iout[I_NAT_U, i] = nat_u
    iout[I_FELL, i] = fell
    iout[I_DIVERGED_AT, i] = diverged_at
    iout[I_NSIGN_U, i] = nsign_u
    for j in range(nbx):
        lout[j, i] = lx[j]


@njit(parallel=True, fastmath=False, cache=True)
def metrics_kernel(x0, P, W, thr, N, x2_mode, x2_value, limit, rtol):
    """Per-run accumulators of an ``N``-sample simulation, without storing trajectories.

    ``W`` ``(bands, runs)``: widths of further x1 bands (besides ``P[P_WIDTH1]``; may have
    no rows). ``x2_mode``: 0 = no x2 band, 1 = relative to ``max |x2|``, 2 = absolute
    ``x2_value``. Returns ``(floats (N_FLOAT, runs), ints (N_INT, runs), lasts (bands,
    runs))``; see the ``F_*``/``I_*`` rows; ``lasts`` is ``I_LAST1`` for each band of ``W``.
    Samples of the NaN tail after a divergence are accounted for as ``rwp.metrics`` accounts
    for NaN samples: outside every band, fell, NaN sums, NaN final values.
    """
    n = x0.shape[0]
    fout = np.zeros((N_FLOAT, n))
    iout = np.zeros((N_INT, n), dtype=np.int64)
    lout = np.zeros((W.shape[0], n), dtype=np.int64)
    nblocks = (n + BLOCK - 1) // BLOCK
    for blk in prange(nblocks):
        buf = np.empty(N if x2_mode != 0 else 1)
        lx = np.empty(max(W.shape[0], 1), dtype=np.int64)
        for i in range(blk * BLOCK, min((blk + 1) * BLOCK, n)):
            _run_metrics(
                i, x0, P, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx, fout, iout, lout
            )
    return fout, iout, lout


@njit(fastmath=False, cache=True)
def metrics_kernel_serial(x0, P, W, thr, N, x2_mode, x2_value, limit, rtol):
    """:func:`metrics_kernel` on one thread (no thread start-up: small batches)."""
    n = x0.shape[0]
    fout = np.zeros((N_FLOAT, n))
    iout = np.zeros((N_INT, n), dtype=np.int64)
    lout = np.zeros((W.shape[0], n), dtype=np.int64)
    buf = np.empty(N if x2_mode != 0 else 1)
    lx = np.empty(max(W.shape[0], 1), dtype=np.int64)
    for i in range(n):
        _run_metrics(i, x0, P, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx, fout, iout, lout)
    return fout, iout, lout


# ----------------------------------------------------------------------------- reference

#: Step-size control constants of ``scipy.integrate``'s explicit Runge-Kutta solvers.
RK_SAFETY, RK_MIN_FACTOR, RK_MAX_FACTOR = 0.9, 0.2, 10.0


@njit(fastmath=False, cache=True)
def _zoh_rhs(y, m, ts, ts_a, ts_bu, out):
    """``dy/dtau`` of eq. (2) in normalised time with the input held (see ``zoh_dop853``)."""
    for j in range(m):
        out[j] = ts[j] * y[m + j]
        out[m + j] = ts_a[j] * math.sin(y[j]) - ts_bu[j]


@njit(fastmath=False, cache=True)
def zoh_dop853(y0, ts, ts_a, ts_bu, rtol, atol, A, B, C, E3, E5, exponent):
    """Flow of eq. (2) over ``tau`` in ``[0, 1]`` with the input held, by DOP853.

    The algorithm of ``scipy.integrate.DOP853`` stepped from ``tau = 0`` with first step 1
    (as ``rwp.reference.zoh_interval`` calls it), compiled: the same Butcher tableau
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
            # rk_step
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
            # error norm of DOP853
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
                err = 0.0
            else:
                err = h_abs * e5 / math.sqrt((e5 + 0.01 * e3) * n)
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
