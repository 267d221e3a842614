"""Where the compiled Euler kernel stands against this machine's limits, measured in one run.

The per-sample work of eq. (4) under the IOC law eq. (33) is one ``sin`` and a few
multiply-adds; libm's ``sin`` (kept so that the compiled and numpy backends agree bit for bit)
is a function call. This script times, single-threaded and in one process, on the workload
of ``bench_simulator.py`` (IOC gains of ``rwp.sim.batch.prepare``, |u| <= 10, 1000 steps,
x1(0) uniform in [-0.13, 0.13] rad):

1. ``sin`` alone: independent calls over an array (the throughput bound of libm's ``sin``);
2. the recurrence one run at a time, no metrics (the latency bound: each step waits for the
   previous one's ``sin``);
3. the same recurrence with ``LANES`` runs advanced together per time step (independent
   ``sin`` calls overlap), no metrics;
4. the shipped metrics driver (``metrics_serial`` of the law's cached drivers), which folds
   the ``rwp.metrics`` accumulators into every step;
5. the plain numpy batch loop (:func:`plain_numpy_loop`: vectorised over runs, a Python loop
   over time, no metrics), and the numpy backend (``rwp.sim.euler_numpy``, trajectories,
   with the divergence rule).

Rates are state-steps (one sample of one run) per second on one core. Run::

    .venv/bin/python benchmarks/bench_ceiling.py [--json out.json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from pathlib import Path

import numpy as np
from numba import njit

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

N_STEPS = 1000
LANES = 16


@njit(fastmath=False)
def _sin_throughput(x, out):  # pragma: no cover - compiled
    for i in range(x.shape[0]):
        out[i] = np.sin(x[i])


@njit(fastmath=False)
def _one_at_a_time(x0, g1, g2, g3, ts, ta, tb, ub, n):  # pragma: no cover - compiled
    s = np.empty_like(x0)
    for i in range(x0.shape[0]):
        a, b = x0[i], 0.0
        for _ in range(n):
            sn = np.sin(a)
            u = min(max(g1 * a + g2 * b + g3 * sn, -ub), ub)
            a, b = ts * b + a, ta * sn + b - tb * u
        s[i] = a
    return s


@njit(fastmath=False)
def _lanes(x0, g1, g2, g3, ts, ta, tb, ub, n):  # pragma: no cover - compiled
    s = np.zeros_like(x0)
    xa = np.empty(LANES)
    xb = np.empty(LANES)
    for i0 in range(0, x0.shape[0] - LANES + 1, LANES):
        for j in range(LANES):
            xa[j], xb[j] = x0[i0 + j], 0.0
        for _ in range(n):
            for j in range(LANES):
                a, b = xa[j], xb[j]
                sn = np.sin(a)
                u = min(max(g1 * a + g2 * b + g3 * sn, -ub), ub)
                xa[j], xb[j] = ts * b + a, ta * sn + b - tb * u
        for j in range(LANES):
            s[i0 + j] = xa[j]
    return s


def plain_numpy_loop(x1, g1, g2, g3, ts, ta, tb, ub, n):
    """The plain numpy batch loop (vectorised over runs, a Python loop over time, no
    metrics, no divergence rule): the baseline the compiled kernel is compared with."""
    a, b = x1.copy(), np.zeros_like(x1)
    for _ in range(n):
        sn = np.sin(a)
        u = np.clip(g1 * a + g2 * b + g3 * sn, -ub, ub)
        a, b = ts * b + a, ta * sn + b - tb * u
    return a


def _best(fn, repeats: int) -> float:
    best = math.inf
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def measure(runs: int = 16384) -> dict:
    """The five rates (state-steps per second, one thread), the load before and after."""
    os.environ.setdefault("NUMBA_NUM_THREADS", "1")
    from rwp.controllers import get
    from rwp.sim import euler_numpy
    from rwp.sim.batch import K_TA, K_TB, K_TS, prepare
    from rwp.sim.per_law import drivers

    load0 = os.getloadavg()[0]
    rng = np.random.default_rng(0)
    x1 = rng.uniform(-0.13, 0.13, runs)
    x0 = np.column_stack([x1, np.zeros(runs)])
    batch = prepare("ioc", x0, N_STEPS, u_bound=10.0)
    g1, g2, g3 = (float(v) for v in batch.P[0, :3])
    ts, ta, tb = (float(batch.K[0, k]) for k in (K_TS, K_TA, K_TB))
    args = (x1, g1, g2, g3, ts, ta, tb, 10.0, N_STEPS)
    arr = rng.uniform(-0.13, 0.13, runs * N_STEPS // 8)
    out = np.empty_like(arr)
    metrics = drivers(get("ioc")).metrics_serial
    W = np.full((1, runs), 0.02 * 0.13)
    m_args = (batch.x0, batch.P, batch.K, W, batch.threshold, N_STEPS, 1, 0.02, np.pi / 2, 1e-9)
    small = prepare("ioc", x0[:1024], N_STEPS, u_bound=10.0)
    _sin_throughput(arr[:10], out[:10])
    _one_at_a_time(*args[:1], *args[1:])
    _lanes(*args)
    metrics(*m_args)
    # The lane loop must compute the same states as the one-run loop (same operations).
    # The three loops perform the same operations: the same final states, bit for bit.
    ref = _one_at_a_time(*args)
    assert np.array_equal(_lanes(*args), ref), "lane loop differs from the one-run loop"
    assert np.array_equal(plain_numpy_loop(*args), ref), "numpy loop differs"
    cases = {
        "sin alone (independent calls)": (arr.size, lambda: _sin_throughput(arr, out)),
        "recurrence, one run at a time, no metrics": (
            runs * N_STEPS,
            lambda: _one_at_a_time(*args),
        ),
        f"recurrence, {LANES} runs per step, no metrics": (runs * N_STEPS, lambda: _lanes(*args)),
        "shipped metrics driver (metrics_serial)": (runs * N_STEPS, lambda: metrics(*m_args)),
        "plain numpy batch loop, no metrics": (runs * N_STEPS, lambda: plain_numpy_loop(*args)),
        "numpy loop over time (euler_numpy), trajectories": (
            1024 * N_STEPS,
            lambda: euler_numpy.trajectories(small),
        ),
    }
    rows = []
    for name, (steps, fn) in cases.items():
        best = _best(fn, 5)
        rows.append({"case": name, "seconds": best, "per_s": steps / best})
    return {"runs": runs, "load_before": load0, "load_after": os.getloadavg()[0], "rows": rows}


def report(res: dict) -> str:
    base = res["rows"][3]["per_s"]
    lines = [
        f"One thread, {res['runs']} runs x {N_STEPS} steps (numpy backend: 1024 runs); load "
        f"{res['load_before']:.2f} -> {res['load_after']:.2f}.",
        "",
        "| case | state-steps (or sin calls) per s, one core | / shipped metrics driver |",
        "|---|---|---|",
    ]
    for r in res["rows"]:
        lines.append(f"| {r['case']} | {r['per_s']:.3g} | {r['per_s'] / base:.2f} |")
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--json", type=Path, help="also write the raw figures to this file")
    args = parser.parse_args(argv)
    res = measure()
    print(report(res))
    if args.json:
        args.json.write_text(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
