"""Compiled Euler drivers called in chunks, so that signals are acted on during long runs.

Python runs its signal handlers (SIGINT's ``KeyboardInterrupt``, a SIGTERM handler) only
between bytecodes, never inside a compiled call. A batch is therefore handed to the
compiled drivers of :mod:`rwp.sim.euler_numba` in chunks of at most :data:`CHUNK_STEPS`
state-steps (runs x samples), about 0.05-0.3 s each, and a handler runs between two chunks.

The chunks are exact, not approximations:

- by runs (:func:`run_slices`): every run is independent of the others, so a slice of
  rows through the same driver gives the same values bit for bit (row slices of C-ordered
  arrays are C-ordered: the driver's compiled specialisation is the same);
- by samples (trajectories of runs longer than a chunk, :func:`sample_spans`): the laws are
  static feedback ``u = law(x1, x2)`` and eq. (4) is a one-step recursion, so a span that
  starts from the last state (and wheel speed) of the previous span continues it exactly;
  the shared sample is computed again from the same state, to the same value.

The streamed metrics' accumulators are not resumable: their chunks are by runs only, so one
run longer than a chunk is one call (the runs' sample budget bounds it).

Written here because numba offers no interruptible calls.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import numpy as np
from numpy.typing import NDArray

from rwp.sim.batch import K_W0

#: Largest number of state-steps (runs x samples) per compiled call.
CHUNK_STEPS = 4_000_000


def run_slices(n_runs: int, n_samples: int, steps: int | None = None) -> list[slice]:
    """Consecutive slices of runs of at most ``steps`` state-steps each (at least one run)."""
    steps = CHUNK_STEPS if steps is None else steps
    per = max(1, steps // max(n_samples, 1))
    return [slice(lo, min(lo + per, n_runs)) for lo in range(0, max(n_runs, 1), per)]


def sample_spans(n_samples: int, steps: int | None = None) -> list[tuple[int, int]]:
    """Spans ``(s, e)`` of sample columns (``e`` exclusive) covering ``0 .. n_samples - 1``,
    each at most ``steps`` long and at least 2, each starting at the previous span's last
    sample (the shared state)."""
    steps = max(2, CHUNK_STEPS if steps is None else steps)
    spans, s = [], 0
    while True:
        e = min(s + steps, n_samples)
        spans.append((s, e))
        if e >= n_samples:
            return spans
        s = e - 1


def trajectories(
    driver: Callable[..., None],
    x0: NDArray,
    P: NDArray,
    K: NDArray,
    thr: float,
    x1o: NDArray,
    x2o: NDArray,
    uo: NDArray,
    wo: NDArray,
    div_at: NDArray,
    steps: int | None = None,
) -> None:
    """``driver(x0, P, K, thr, x1o, x2o, uo, wo, div_at)`` of :mod:`rwp.sim.euler_numba`,
    in chunks of at most ``steps`` state-steps (see the module docstring)."""
    steps = CHUNK_STEPS if steps is None else steps
    n, N = x1o.shape
    if N <= steps:
        for sl in run_slices(n, N, steps):
            driver(x0[sl], P[sl], K[sl], thr, x1o[sl], x2o[sl], uo[sl], wo[sl], div_at[sl])
        return
    for i in range(n):
        _long_run(driver, i, x0, P, K, thr, (x1o, x2o, uo, wo), div_at, steps)


def _long_run(driver: Any, i: int, x0: NDArray, P: NDArray, K: NDArray, thr: float,
              out: tuple[NDArray, ...], div_at: NDArray, steps: int) -> None:  # fmt: skip
    """Run ``i`` in spans of samples, each continued from the previous span's last state."""
    x1o, x2o, uo, wo = out
    start = np.ascontiguousarray(x0[i : i + 1]).copy()
    k_row = np.ascontiguousarray(K[i : i + 1]).copy()
    p_row = np.ascontiguousarray(P[i : i + 1])
    div_at[i] = -1
    d = np.empty(1, dtype=np.int64)
    for s, e in sample_spans(x1o.shape[1], steps):
        # (1, L) views of the output rows: C-contiguous (one row), so written in place
        bufs = [dst[i : i + 1, s:e] for dst in out]
        driver(start, p_row, k_row, thr, *bufs, d)
        if d[0] >= 0:
            div_at[i] = s + int(d[0])
            for dst in out:
                dst[i, e:] = np.nan
            return
        start[0, 0], start[0, 1] = bufs[0][0, -1], bufs[1][0, -1]
        k_row[0, K_W0] = bufs[3][0, -1]


def metrics(kernel: Callable[..., tuple[NDArray, NDArray, NDArray]], x0: NDArray, P: NDArray,
            K: NDArray, W: NDArray, *args: Any,
            steps: int | None = None) -> tuple[NDArray, NDArray, NDArray]:  # fmt: skip
    """``kernel(x0, P, K, W, thr, N, ...)`` of :mod:`rwp.sim.euler_numba` (``metrics`` or
    ``metrics_serial``) in chunks of runs; the per-run accumulators joined in run order."""
    N = int(args[1])
    parts = [
        kernel(x0[sl], P[sl], K[sl], np.ascontiguousarray(W[:, sl]), *args)
        for sl in run_slices(x0.shape[0], N, steps)
    ]
    if len(parts) == 1:
        return parts[0]
    return tuple(np.concatenate([p[j] for p in parts], axis=1) for j in range(3))  # type: ignore[return-value]
