"""Benchmark of the batch simulators: state-steps per second, latency, memory, reproduce time.

Workload (issue 7): the IOC law eq. (33) (paper f, appendix Q) with saturation |u| <= 10,
1000 steps, initial angles uniform in [-0.13, 0.13] rad, x2(0) = 0. A "state-step" is one
sample of one run. Prints Markdown sections; run with ``make bench`` or
``.venv/bin/python benchmarks/bench_simulator.py [--skip-reproduce]``.
"""

from __future__ import annotations

import argparse
import json
import math
import os
import platform
import re
import subprocess
import sys
import tempfile
import time
from functools import partial
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(Path(__file__).resolve().parent))
N_STEPS = 1000
U_BOUND = 10.0
TARGET_RATE = 4e8
TARGET_LATENCY_S = 20e-6


def _x0(n: int, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    return np.column_stack([rng.uniform(-0.13, 0.13, n), np.zeros(n)])


def _best(fn, repeats: int) -> float:
    """Best wall time of ``repeats`` calls."""
    return _best_with_cpu(fn, repeats)[0]


def _best_with_cpu(fn, repeats: int) -> tuple[float, float]:
    """Best wall time of ``repeats`` calls, and the process CPU time (all threads) of it."""
    best = (math.inf, math.inf)
    for _ in range(repeats):
        t, c = time.perf_counter(), time.process_time()
        fn()
        wall, cpu = time.perf_counter() - t, time.process_time() - c
        best = min(best, (wall, cpu))
    return best


def python_loop(x0: np.ndarray, n_steps: int) -> float:
    """Plain per-step Python loop on floats (eq. (33), eq. (4), saturation); returns a sum."""
    a, b, c, Ts, q21, q22 = 78.4, 1.08, 198.0, 1e-3, 32e6, 1.2e6
    tb = Ts * b
    total = 0.0
    for x1, x2 in x0.tolist():
        w = 0.0
        for _ in range(n_steps):
            s = math.sin(x1)
            u = tb * (q21 * (Ts * x2 + x1) + q22 * (Ts * a * s + x2)) / (1 + 0.5 * q22 * tb * tb)
            u = min(max(u, -U_BOUND), U_BOUND)
            x1, x2, w = Ts * x2 + x1, Ts * a * s + x2 - tb * u, w + Ts * c * u
        total += x1
    return total


def machine() -> dict:
    import numba

    lscpu = subprocess.run(["lscpu"], capture_output=True, text=True).stdout
    info = dict(line.split(":", 1) for line in lscpu.splitlines() if ":" in line)
    return {
        "cpu": info.get("Model name", "?").strip(),
        "cpus": os.cpu_count(),
        "python": platform.python_version(),
        "numpy": np.__version__,
        "numba": numba.__version__,
        "numba_threads": numba.get_num_threads(),
        "load_avg_1min_at_start": os.getloadavg()[0],
    }


def compile_times() -> dict:
    """First-call times in fresh processes: empty numba cache (compile) and warm cache."""
    code = (
        "import time, numpy as np; t0 = time.perf_counter(); from rwp import sim; "
        "t1 = time.perf_counter(); sim.simulate('ioc', [[0.1, 0.0]], 1000, u_bound=10.0, "
        "backend='numba'); t2 = time.perf_counter(); "
        "sim.simulate('ioc', [[0.1, 0.0]], 1000, output='metrics', u_bound=10.0, backend='numba');"
        " t3 = time.perf_counter(); print(t1 - t0, t2 - t1, t3 - t2)"
    )
    out = {}
    with tempfile.TemporaryDirectory() as cache:
        for label in ("empty_cache", "warm_cache"):
            env = dict(os.environ, NUMBA_CACHE_DIR=cache, RWP_CACHE_DIR=cache)
            res = subprocess.run(
                [sys.executable, "-c", code],
                capture_output=True,
                text=True,
                env=env,
                cwd=ROOT,
                check=True,
            )
            imp, traj, met = map(float, res.stdout.split())
            out[label] = {"import_s": imp, "first_trajectories_s": traj, "first_metrics_s": met}
    return out


def rates() -> list[dict]:
    """Rates at 1, 1e2, 1e4 and 1e5 runs (and 1e6, metrics-only) of the compiled drivers, the
    plain numpy batch loop (``bench_ceiling.plain_numpy_loop``: vectorised over runs, no
    metrics) and the numpy backend (``rwp.sim``, trajectories), all in this process."""
    from bench_ceiling import plain_numpy_loop

    from rwp import sim
    from rwp.sim.batch import K_TA, K_TB, K_TS, prepare

    rows = []

    def add(n: int, mode: str, fn, repeats: int) -> None:
        t, cpu = _best_with_cpu(fn, repeats)
        rows.append({"runs": n, "mode": mode, "seconds": t, "cpu_seconds": cpu,
                     "load": os.getloadavg()[0]})  # fmt: skip

    for n in (1, 100, 10_000, 100_000, 1_000_000):
        x0 = _x0(n)
        repeats = 20 if n <= 100 else 3 if n <= 10_000 else 2 if n <= 100_000 else 1
        setup = {"u_bound": U_BOUND, "backend": "numba"}
        if n <= 100_000:
            add(n, "trajectories (numba)", partial(sim.simulate, "ioc", x0, N_STEPS, **setup),
                repeats)  # fmt: skip
        metrics = partial(sim.simulate, "ioc", x0, N_STEPS, output="metrics")
        add(n, "metrics-only (numba)", partial(metrics, **setup), repeats)
        add(n, "metrics-only, no x2 band (numba)",
            partial(metrics, x2_band=None, **setup), repeats)
        if n > 100_000:
            continue
        b = prepare("ioc", x0, N_STEPS, u_bound=U_BOUND)
        consts = [float(v) for v in b.P[0, :3]] + [float(b.K[0, k]) for k in (K_TS, K_TA, K_TB)]
        add(n, "plain numpy batch loop (no metrics)",
            partial(plain_numpy_loop, x0[:, 0].copy(), *consts, U_BOUND, N_STEPS),
            min(repeats, 3))  # fmt: skip
        add(n, "numpy backend (rwp.sim, trajectories)",
            partial(sim.simulate, "ioc", x0, N_STEPS, u_bound=U_BOUND, backend="numpy"),
            1 if n >= 10_000 else 3)  # fmt: skip
    x0 = _x0(20)
    add(20, "plain Python loop", lambda: python_loop(x0, N_STEPS), 3)
    for r in rows:
        r["state_steps_per_s"] = r["runs"] * N_STEPS / r["seconds"]
        r["state_steps_per_cpu_s"] = r["runs"] * N_STEPS / r["cpu_seconds"]
    return rows


def latency() -> dict:
    from rwp import sim
    from rwp.sim import euler_numba

    x0 = [[0.12, 0.0]]
    run = sim.runner("ioc", N_STEPS, u_bound=U_BOUND)  # validated once
    run(0.12)  # warm-up
    sim.simulate("ioc", x0, N_STEPS, u_bound=U_BOUND, backend="numba")
    one = _best(lambda: run(0.12), 200)
    one_q = _best(lambda: run(0.12, q21=5e6), 200)
    full = _best(
        lambda: sim.simulate("ioc", x0, N_STEPS, u_bound=U_BOUND, backend="numba"), 200
    )
    met = _best(
        lambda: sim.simulate(
            "ioc", x0, N_STEPS, output="metrics", u_bound=U_BOUND, backend="numba"
        ),
        200,
    )
    b = sim.prepare("ioc", x0, N_STEPS, u_bound=U_BOUND)
    out = [np.empty((1, N_STEPS)) for _ in range(4)]
    div = np.empty(1, dtype=np.int64)
    kern = _best(
        lambda: euler_numba.trajectories_serial(
            b.law.kernel, b.x0, b.P, b.K, b.threshold, *out, div
        ),  # fmt: skip
        200,
    )
    from rwp.sim.per_law import drivers

    per_law = drivers(b.law).trajectories_serial
    kern_law = _best(lambda: per_law(b.x0, b.P, b.K, b.threshold, *out, div), 200)
    return {
        "sim.runner(...)(x1_0)_s": one,
        "sim.runner(...)(x1_0, q21=...)_s": one_q,
        "simulate_fast_s": full,
        "simulate_metrics_s": met,
        "kernel_only_s (law as argument)": kern,
        "kernel_only_s (per-law driver)": kern_law,
    }


def _median_best(fn, calls: int) -> tuple[float, float]:
    """Median and best wall time of ``calls`` calls."""
    times = np.empty(calls)
    for i in range(calls):
        t = time.perf_counter()
        fn()
        times[i] = time.perf_counter() - t
    return float(np.median(times)), float(times.min())


def simulate_latency(calls: int = 5000, warmup: int = 100) -> dict:
    """One 1000-step IOC run (|u| <= 10) through the public ``rwp.sim.simulate`` (its memo
    of validated setups serves every call after the first; also with a new ``q21`` per call,
    a memo miss each, and with 3 runs), beside ``rwp.sim.runner`` and the per-law compiled
    driver alone: median and best of ``calls`` after ``warmup`` calls, interleaved so that
    all see the same load; the load average before and after."""
    from rwp import sim
    from rwp.sim.per_law import drivers

    load = os.getloadavg()
    x0 = [[0.12, 0.0]]
    run = sim.runner("ioc", N_STEPS, u_bound=U_BOUND)
    b = sim.prepare("ioc", x0, N_STEPS, u_bound=U_BOUND)
    kernel = drivers(b.law).trajectories_serial
    out = [np.empty((1, N_STEPS)) for _ in range(4)]
    div = np.empty(1, dtype=np.int64)
    x0_3 = _x0(3).tolist()
    q21 = iter(np.linspace(2e7, 4e7, 2 * (calls + 4 * warmup)).tolist())  # a memo miss each
    cases = {
        "sim.simulate(law, x0, N, u_bound=10.0)": lambda: sim.simulate(
            "ioc", x0, N_STEPS, u_bound=U_BOUND
        ),
        "sim.simulate(..., params={'q21': new value})": lambda: sim.simulate(
            "ioc", x0, N_STEPS, params={"q21": next(q21)}, u_bound=U_BOUND
        ),
        "sim.simulate(3 runs)": lambda: sim.simulate("ioc", x0_3, N_STEPS, u_bound=U_BOUND),
        "sim.runner(...)(x1_0)": lambda: run(0.12),
        "per-law driver alone": lambda: kernel(b.x0, b.P, b.K, b.threshold, *out, div),
    }
    for fn in cases.values():
        for _ in range(warmup):
            fn()
    times = {k: ([], []) for k in cases}
    for _ in range(10):  # interleaved rounds
        for key, fn in cases.items():
            med, best = _median_best(fn, calls // 10)
            times[key][0].append(med)
            times[key][1].append(best)
    return {
        "calls": calls,
        "load_avg_before": load,
        "load_avg_after": os.getloadavg(),
        **{f"{k}_median_s": float(np.median(v[0])) for k, v in times.items()},
        **{f"{k}_best_s": min(v[1]) for k, v in times.items()},
    }


def simulate_latency_report(lat: dict) -> list[str]:
    """Markdown lines of :func:`simulate_latency`."""
    lines = [f"## One {N_STEPS}-step run through rwp.sim.simulate (median / best of "
             f"{lat['calls']} calls after warm-up)", ""]  # fmt: skip
    for key in (k[: -len("_median_s")] for k in lat if k.endswith("_median_s")):
        lines.append(f"- {key}: {lat[key + '_median_s'] * 1e6:.1f} us median, "
                     f"{lat[key + '_best_s'] * 1e6:.1f} us best")  # fmt: skip
    med = lat["sim.simulate(law, x0, N, u_bound=10.0)_median_s"]
    verdict = "met" if med <= TARGET_LATENCY_S else "not met"
    before, after = ("/".join(f"{v:.2f}" for v in lat[k]) for k in ("load_avg_before",
                                                                     "load_avg_after"))  # fmt: skip
    lines.append(f"- target <= {TARGET_LATENCY_S * 1e6:.0f} us (sim.simulate, median): {verdict}")
    lines.append(f"- load average (1/5/15 min) before: {before}; after: {after}")
    return lines


def _baseline_constants(old, x0: np.ndarray, width: np.ndarray) -> np.ndarray:
    """The per-run constants of the baseline kernels: eq. (33) in gain form (as the
    baseline computed them), paper values, |u| <= 10."""
    n = x0.shape[0]
    a, b, c, Ts, q21, q22 = 78.4, 1.08, 198.0, 1e-3, 32e6, 1.2e6
    tb = Ts * b
    s = tb / (1.0 + 0.5 * q22 * tb * tb)
    one = np.ones(n)
    g = (s * q21 * one, s * (q21 * Ts + q22) * one, s * q22 * Ts * a * one)
    return old.constants(*g, a * one, b * one, c * one, Ts * one, U_BOUND * one, 0 * one, width)


def side_by_side(path: Path) -> list[dict]:
    """The baseline compiled kernels (``path``: a copy of the previous ``fast_kernels.py``)
    against the current drivers in this process, alternating repeats, same workload: the
    per-law drivers ``simulate`` calls (``current``) and the law-argument drivers of
    ``rwp.sim.euler_numba`` (``argument``)."""
    import importlib.util

    from rwp import sim
    from rwp.sim import euler_numba as new
    from rwp.sim.per_law import drivers

    spec = importlib.util.spec_from_file_location("baseline_kernels", path)
    old = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = old  # numba's disk cache re-imports the module by name
    spec.loader.exec_module(old)
    rows = []
    for n, repeats in ((1, 200), (1_000, 5), (20_000, 2), (100_000, 2)):
        x0 = _x0(n)
        b = sim.prepare("ioc", x0, N_STEPS, u_bound=U_BOUND)
        W = np.ascontiguousarray(0.02 * np.abs(x0[:, 0])[None])
        P = _baseline_constants(old, x0, W[0].copy())
        par = n * N_STEPS >= new.SERIAL_BELOW
        f_old = old.metrics_kernel if par else old.metrics_kernel_serial
        d = drivers(b.law)
        f_new = d.metrics if par else d.metrics_serial
        f_arg = new.metrics if par else new.metrics_serial
        args_new = (b.x0, b.P, b.K, W, b.threshold, N_STEPS, 1, 0.02, np.pi / 2, 1e-9)
        args_arg = (b.law.kernel, *args_new)
        args_old = (x0, P, np.zeros((0, n)), b.threshold, N_STEPS, 1, 0.02, np.pi / 2, 1e-9)
        f_old(*args_old), f_new(*args_new), f_arg(*args_arg)
        t_old, t_new, t_arg = [], [], []
        for _ in range(3):
            t_old.append(_best(lambda f=f_old, a=args_old: f(*a), repeats))
            t_new.append(_best(lambda f=f_new, a=args_new: f(*a), repeats))
            t_arg.append(_best(lambda f=f_arg, a=args_arg: f(*a), repeats))
        rows.append({"runs": n, "kernel": "metrics", "baseline_s": min(t_old),
                     "current_s": min(t_new), "argument_s": min(t_arg),
                     "load": os.getloadavg()[0]})  # fmt: skip
    return rows


MEMORY_PROBE = """
import re, sys, numpy as np
from pathlib import Path
from rwp import sim

def status(key):
    return int(re.search(key + r":\\s+(\\d+) kB", Path("/proc/self/status").read_text())[1])

sim.simulate("ioc", [[0.1, 0.0]] * 64, 1000, output="metrics", u_bound=10.0, backend="numba")
n, steps = int(sys.argv[1]), int(sys.argv[2])
rng = np.random.default_rng(0)
x0 = np.column_stack([rng.uniform(-0.13, 0.13, n), np.zeros(n)])
Path("/proc/self/clear_refs").write_text("5")  # reset the peak-RSS mark (Linux)
base = status("VmRSS")
m = sim.simulate("ioc", x0, steps, output="metrics", u_bound=10.0, backend="numba")
print(base, status("VmHWM"))
"""


def memory() -> list[dict]:
    """Peak RSS growth (Linux VmHWM after a reset) of one metrics-only sweep, beyond the
    initial states, each size in a fresh process."""
    rows = []
    for n, steps in ((1_000, 1000), (100_000, 1000), (1_000_000, 1000), (100_000, 10_000)):
        res = subprocess.run(
            [sys.executable, "-c", MEMORY_PROBE, str(n), str(steps)],
            capture_output=True,
            text=True,
            cwd=ROOT,
        )
        if res.returncode != 0:
            return [{"error": res.stderr.strip().splitlines()[-1]}]
        base, peak = map(int, res.stdout.split())
        grow = (peak - base) * 1024
        rows.append(
            {
                "runs": n,
                "samples": steps,
                "peak_rss_growth_MiB": grow / 2**20,
                "bytes_per_run": grow / n,
                "trajectories_would_need_MiB": n * steps * 4 * 8 / 2**20,
            }
        )
    return rows


def _reproduce(code: Path, out: Path) -> dict:
    """``rwp reproduce --out OUT --force`` of the checkout ``code`` (its package first on the
    path, this venv, its own numba cache): wall time, load, ``run.log`` totals per experiment."""
    cache = out.parent / f"cache-{code.name}"  # filled by `rwp warm` in reproduce_time
    env = dict(os.environ, PYTHONPATH=str(code), MATPLOTLIBRC=str(code / "matplotlibrc"),
               PYTHONHASHSEED="0", RWP_CACHE_DIR=str(cache))  # fmt: skip
    load0 = os.getloadavg()[0]
    t = time.perf_counter()
    res = subprocess.run([sys.executable, "-m", "rwp", "reproduce", "--out", str(out), "--force"],
                         capture_output=True, text=True, cwd=code, env=env)  # fmt: skip
    wall = time.perf_counter() - t
    totals = {}
    for log in sorted(out.glob("*/run.log")):
        found = re.findall(r"^total: ([0-9.]+) s", log.read_text(), flags=re.M)
        if found:
            totals[log.parent.name] = float(found[-1])
    status = "ok" if res.returncode == 0 else f"exit {res.returncode}: {res.stderr.strip()[-300:]}"
    return {"status": status, "wall_s": wall, "load": [load0, os.getloadavg()[0]],
            "experiments_s": totals}  # fmt: skip


def reproduce_time(baseline: Path | None = None, rounds: int = 2, again: bool = False) -> dict:
    """``rwp reproduce --force`` into fresh folders, this checkout and (``baseline``) another
    one alternated ``rounds`` times after one untimed run each (numba caches filled).

    ``again``: each timed run is followed by a second ``--force`` into the same folder
    (``<name>, same folder``): what a user re-running into ``results/`` sees, where the
    folder's IPOPT solve cache (``<out>/.cache/ipopt``) is filled by the first."""
    codes = [("current", ROOT)] + ([("baseline", baseline.resolve())] if baseline else [])
    out: dict = {name: [] for name, _ in codes}
    if again:
        out |= {f"{name}, same folder": [] for name, _ in codes}
    with tempfile.TemporaryDirectory(prefix="rwp-bench-reproduce-") as tmp:
        for _, code in codes:  # each code's numba cache filled first (as `make` does)
            env = dict(os.environ, PYTHONPATH=str(code),
                       RWP_CACHE_DIR=str(Path(tmp) / f"cache-{code.name}"))  # fmt: skip
            subprocess.run([sys.executable, "-m", "rwp", "warm"], cwd=code, env=env,
                           capture_output=True, check=False)  # fmt: skip
        for r in range(rounds + 1):
            for name, code in codes:
                run = _reproduce(code, Path(tmp) / f"{name}-{r}")
                if r > 0:
                    out[name].append(run)
                if r > 0 and again:
                    out[f"{name}, same folder"].append(_reproduce(code, Path(tmp) / f"{name}-{r}"))
    return out


def report(results: dict) -> str:
    m = results["machine"]
    lines = ["## Machine", ""]
    lines += [f"- {k}: {v}" for k, v in m.items()]
    lines += ["", "## JIT compile (first call in a fresh process)", ""]
    lines += [
        "| numba cache | import rwp.sim (s) | first simulate (s) "
        "| first simulate_metrics (s) |",
        "|---|---|---|---|",
    ]
    for label, c in results["compile"].items():
        lines.append(
            f"| {label} | {c['import_s']:.2f} | {c['first_trajectories_s']:.2f} | "
            f"{c['first_metrics_s']:.2f} |"
        )
    lines += ["", f"## State-steps per second (IOC eq. (33), |u| <= 10, {N_STEPS} steps)", ""]
    lines += [
        "| runs | mode | best wall (s) | state-steps/s | vs plain numpy loop (same runs) "
        "| vs Python loop | CPU s (all threads) | state-steps per CPU-s | load |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    rows = results["rates"]
    py = next(r for r in rows if r["mode"] == "plain Python loop")["state_steps_per_s"]
    npy = {r["runs"]: r["state_steps_per_s"] for r in rows if r["mode"].startswith("plain numpy")}
    for r in rows:
        ref = npy.get(r["runs"])
        vs = f"{r['state_steps_per_s'] / ref:.3g}" if ref else "-"
        lines.append(
            f"| {r['runs']:,} | {r['mode']} | {r['seconds']:.4g} | "
            f"{r['state_steps_per_s']:.3g} | {vs} | {r['state_steps_per_s'] / py:.3g} | "
            f"{r['cpu_seconds']:.4g} | {r['state_steps_per_cpu_s']:.3g} | {r['load']:.2f} |"
        )
    lines += [
        "",
        "The plain numpy batch loop runs on one thread (numpy's own); the compiled drivers on "
        "all numba threads above 2e5 state-steps. The plain Python loop is measured on 20 "
        "runs (its rate is per-step constant). At 1e6 runs only the metrics-only modes run.",
    ]
    at = {r["mode"]: r for r in rows if r["runs"] == 100_000}
    met = at["metrics-only (numba)"]["state_steps_per_s"]
    ratio = met / npy[100_000]
    lines += [
        "",
        f"Targets at 1e5 runs with metrics: >= {TARGET_RATE:.0e} state-steps/s: "
        f"{met:.3g} ({'met' if met >= TARGET_RATE else 'not met'}); >= 3x the plain numpy "
        f"loop: {ratio:.2f}x ({'met' if ratio >= 3 else 'not met'}). Wall rates fall when "
        "other processes share the cores: compare CPU s with threads x wall s, and the load.",
    ]
    lat = results["latency"]
    lines += ["", f"## One {N_STEPS}-step run (best of 200 after warm-up)", ""]
    for k, v in lat.items():
        lines.append(f"- {k}: {v * 1e6:.1f} us")
    one = lat["sim.runner(...)(x1_0)_s"]
    verdict = "met" if one <= TARGET_LATENCY_S else "not met"
    lines.append(f"- target <= {TARGET_LATENCY_S * 1e6:.0f} us for one run (sim.runner): {verdict}")
    if results.get("simulate_latency"):
        lines += ["", *simulate_latency_report(results["simulate_latency"])]
    if results.get("side_by_side"):
        lines += ["", "## Baseline kernels against the current drivers (same process)", ""]
        lines += ["| runs | kernel | baseline (s) | per-law (s) | per-law / baseline "
                  "| law as argument (s) | argument / baseline | load |",
                  "|---|---|---|---|---|---|---|---|"]  # fmt: skip
        for r in results["side_by_side"]:
            lines.append(
                f"| {r['runs']:,} | {r['kernel']} | {r['baseline_s']:.4g} | {r['current_s']:.4g} "
                f"| {r['current_s'] / r['baseline_s']:.2f} | {r['argument_s']:.4g} "
                f"| {r['argument_s'] / r['baseline_s']:.2f} | {r['load']:.2f} |"
            )
    lines += ["", "## Peak memory of one metrics-only sweep (fresh process per row)", ""]
    lines += [
        "| runs | samples | peak RSS growth (MiB) | bytes/run "
        "| full trajectories would need (MiB) |",
        "|---|---|---|---|---|",
    ]
    for r in results["memory"]:
        if "error" in r:
            lines.append(f"| measurement failed: {r['error']} |")
            continue
        lines.append(
            f"| {r['runs']:,} | {r['samples']:,} | {r['peak_rss_growth_MiB']:.1f} | "
            f"{r['bytes_per_run']:.0f} | {r['trajectories_would_need_MiB']:,.0f} |"
        )
    lines += report_reproduce(results["reproduce"]).splitlines()
    return "\n".join(lines)


def report_reproduce(rep: dict) -> str:
    """The reproduce section of the report."""
    lines: list[str] = []
    lines += ["", "## rwp reproduce --force (fresh output folder)", ""]
    if "current" not in rep:
        lines.append(f"- {rep.get('status', 'skipped')}")
    else:
        for name, runs in rep.items():
            for run in runs:
                lines.append(f"- {name}: {run['status']}, wall {run['wall_s']:.1f} s, load "
                             f"{run['load'][0]:.2f} -> {run['load'][1]:.2f}")  # fmt: skip
        walls = {name: sum(r["wall_s"] for r in runs) / len(runs) for name, runs in rep.items()}
        if "baseline" in walls:
            lines.append("")
            for name, wall in walls.items():
                lines.append(f"- mean wall, {name}: {wall:.1f} s, "
                             f"{wall / walls['baseline']:.2f} x the baseline's")  # fmt: skip
        if rep.get("baseline"):
            rep = {name: runs for name, runs in rep.items() if name in ("current", "baseline")}
            mean = {name: {} for name in rep}
            for name, runs in rep.items():
                for exp in set.intersection(*(set(r["experiments_s"]) for r in runs)):
                    mean[name][exp] = sum(r["experiments_s"][exp] for r in runs) / len(runs)
            common = sorted(set(mean["current"]) & set(mean["baseline"]))
            only = sorted(set(mean["current"]) - set(mean["baseline"]))
            cur = sum(mean["current"][e] for e in common)
            base = sum(mean["baseline"][e] for e in common)
            lines += ["", "| experiment | baseline (s) | current (s) | current / baseline |",
                      "|---|---|---|---|"]  # fmt: skip
            for e in common:
                b, c = mean["baseline"][e], mean["current"][e]
                lines.append(f"| {e} | {b:.2f} | {c:.2f} | {c / b:.2f} |")
            lines.append(f"| **{len(common)} common experiments** | {base:.2f} | {cur:.2f} | "
                         f"{cur / base:.2f} |")  # fmt: skip
            for e in only:
                lines.append(f"| {e} (not in the baseline) | - | {mean['current'][e]:.2f} | - |")
            lines += ["", "Per-experiment seconds: the `total:` line of each run.log (time "
                      "inside its worker; two experiments at once each count their full time)."]
    return "\n".join(lines)


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--skip-reproduce", action="store_true", help="do not time rwp reproduce")
    parser.add_argument("--reproduce-again", action="store_true",
                        help="also time a second --force into each timed run's folder")  # fmt: skip
    parser.add_argument("--reproduce-only", action="store_true",
                        help="only time rwp reproduce --force (and the baseline)")  # fmt: skip
    parser.add_argument("--reproduce-baseline", type=Path,
                        help="another checkout (e.g. a worktree of 9de4b85) whose reproduce "
                             "--force is timed alternately with this one")  # fmt: skip
    parser.add_argument("--json", type=Path, help="also write the raw figures to this file")
    parser.add_argument(
        "--baseline-kernels", type=Path, help="a previous fast_kernels.py to time side by side"
    )
    parser.add_argument(
        "--latency-only", action="store_true", help="only time one run through rwp.sim.simulate"
    )
    args = parser.parse_args(argv)
    if args.reproduce_only:
        res = {"machine": machine(), "reproduce": reproduce_time(args.reproduce_baseline,
                                                                  again=args.reproduce_again)}
        print(report_reproduce(res["reproduce"]))
        if args.json:
            args.json.write_text(json.dumps(res, indent=2))
        return 0
    if args.latency_only:
        print("\n".join(simulate_latency_report(simulate_latency())))
        return 0
    results = {
        "machine": machine(),
        "compile": compile_times(),
        "rates": rates(),
        "latency": latency(),
        "simulate_latency": simulate_latency(),
        "memory": memory(),
    }
    if args.baseline_kernels:
        results["side_by_side"] = side_by_side(args.baseline_kernels)
    results["reproduce"] = (
        {"status": "skipped"} if args.skip_reproduce else reproduce_time(args.reproduce_baseline)
    )
    results["machine"]["load_avg_1min_at_end"] = os.getloadavg()[0]
    print(report(results))
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
