"""The metrics drivers of ``rwp.sim.euler_numba``, which advance many runs together per time
step, give bit for bit the values of the one-run-at-a-time code, including the runs they
hand back to it (non-finite start, divergence, non-finite input)."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from rwp.controllers import get
from rwp.jit import HAVE_NUMBA
from rwp.sim.batch import prepare

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")

if HAVE_NUMBA:
    from rwp.sim import euler_numba as en


def _one_at_a_time_metrics(kernel, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol):
    """``metrics`` computed by ``_one_run`` for each run in turn (the reference)."""
    n = x0.shape[0]
    fout = np.zeros((en.N_FLOAT, n))
    iout = np.zeros((en.N_INT, n), dtype=np.int64)
    lout = np.zeros((W.shape[0], n), dtype=np.int64)
    buf = np.empty(N if x2_mode != 0 else 0)
    lx = np.empty(W.shape[0], dtype=np.int64)
    for i in range(n):
        en._one_run(kernel, i, x0, P, K, W, thr, N, x2_mode, x2_value, limit, rtol, buf, lx,
                    fout, iout, lout)  # fmt: skip
    return fout, iout, lout


def _case(law: str, seed: int, n: int, N: int, u_bound: float, nan_run: bool):
    rng = np.random.default_rng(seed)
    # Angles up to 1.5 rad: many runs fall (|x1| beyond the limit), some chatter.
    x0 = np.column_stack([rng.uniform(-1.5, 1.5, n), rng.normal(0.0, 1.0, n)])
    batch = prepare(law, x0, N, u_bound=u_bound)
    if nan_run:  # simulate() refuses a non-finite x0; the drivers still mark it diverged
        x0 = batch.x0.copy()
        x0[n // 2] = (np.nan, 0.0)
        batch = dataclasses.replace(batch, x0=x0)
    W = rng.uniform(0.001, 0.3, (1 + seed % 3, n))
    # Unbounded input: a low divergence bound, so that some runs diverge.
    thr = 5.0 if u_bound == np.inf else batch.threshold
    return batch, W, thr


CASES = [
    (law, seed, u_bound, nan_run)
    for law in ("ioc", "idapbc", "swing_ioc")
    for seed, u_bound, nan_run in ((0, 10.0, False), (1, np.inf, True), (2, 85.0, False))
]


@pytest.mark.parametrize(("law", "seed", "u_bound", "nan_run"), CASES)
@pytest.mark.parametrize("x2_mode", [0, 1, 2])
def test_lane_metrics_equal_one_run_at_a_time(law, seed, u_bound, nan_run, x2_mode):
    # 150 runs: two full groups of LANES and a remainder; 203 samples: not a round number.
    batch, W, thr = _case(law, seed, 150, 203, u_bound, nan_run)
    kernel = get(law).kernel
    args = (batch.x0, batch.P, batch.K, W, thr, 203, x2_mode, 0.05, np.pi / 2, 1e-9)
    ref = _one_at_a_time_metrics(kernel, *args)
    # The parallel driver runs the same per-block code: checked for one law only.
    for driver in (en.metrics_serial, en.metrics) if law == "ioc" else (en.metrics_serial,):
        got = driver(kernel, *args)
        for a, b in zip(ref, got, strict=True):
            np.testing.assert_array_equal(a, b)


def test_the_cases_exercise_every_branch():
    """Falls, divergence (no bound) and a non-finite start are all in the cases above, so the
    hand-back to the one-run code is exercised, and some runs stay in the lanes."""
    batch, W, thr = _case("ioc", 1, 150, 203, np.inf, True)
    f, i, _ = en.metrics_serial(get("ioc").kernel, batch.x0, batch.P, batch.K, W, thr, 203, 0,
                                0.05, np.pi / 2, 1e-9)  # fmt: skip
    diverged = i[en.I_DIVERGED_AT] >= 0
    assert diverged.sum() > 1 and (~diverged).sum() > 1
    batch, W, thr = _case("ioc", 0, 150, 203, 10.0, False)
    f, i, _ = en.metrics_serial(get("ioc").kernel, batch.x0, batch.P, batch.K, W, thr, 203, 0,
                                0.05, np.pi / 2, 1e-9)  # fmt: skip
    assert 0 < i[en.I_FELL].sum() < 150
