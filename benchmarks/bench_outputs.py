"""Benchmark of the result writing: peak memory and bytes per run of big sweeps, and where the
Dask executor on two local workers starts to beat the serial one.

Workload: the IOC law eq. (33) (``law: ioc``) with |u| <= 10, x1(0) swept evenly over
[-0.13, 0.13] rad, ``n_samples`` samples per run, no reference, no figure, run with
``rwp.runs.runner.run_specs`` as ``rwp run`` does. Each case runs in a fresh process so its
peak resident memory (``getrusage`` high-water mark) is its own; the memory of a sweep is
that peak minus the peak after importing and running a 10-run warm-up sweep (numba
compilation, the libraries). *Bytes per run* is the growth of that memory between two
sweep sizes divided by the runs added, i.e. the state a sweep keeps per run beyond its
chunk buffers (both sizes fill at least one chunk of ``SAMPLES_PER_CHUNK`` samples).

``--code DIR`` runs the same cases on another checkout (e.g. the main branch) for the
before/after comparison, in the same invocation, so both see the same machine load::

    .venv/bin/python benchmarks/bench_outputs.py --code /path/to/main --json out.json

The Dask part (``--dask``) times metrics-only sweeps of growing size with the serial
executor and with ``DaskExecutor`` on a local cluster of two single-threaded workers, the
cluster started once and reused (its start-up is reported on its own).
"""

from __future__ import annotations

import argparse
import json
import os
import platform
import subprocess
import sys
import tempfile
import textwrap
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]

SPEC = """\
title: "Output benchmark"
setup: reading
reading: "IOC eq. (33), |u| <= 10, x1(0) swept"
n_samples: {n_samples}
initial_state: {{x1: 0.1, x2: 0.0, unit: rad}}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
sweep:
  x1_0: {{start: -0.13, stop: 0.13, num: {runs}}}
reference: {{enabled: false}}
figure: {{kind: none}}
outputs: {{trajectories: {trajectories}}}
"""

CHILD = textwrap.dedent(
    """
    import json, os, resource, sys, time, tracemalloc
    from pathlib import Path
    from rwp.runs.runner import run_specs

    def peak():
        return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss * 1024

    warm, spec, out = Path(sys.argv[1]), Path(sys.argv[2]), Path(sys.argv[3])
    run_specs([warm], out / "warm", force=True)
    base = peak()
    if os.environ.get("BENCH_TRACEMALLOC") == "1":
        tracemalloc.start()
    start = time.perf_counter()
    run_specs([spec], out / "big", force=True)
    wall = time.perf_counter() - start
    traced = tracemalloc.get_traced_memory()[1] if tracemalloc.is_tracing() else None
    folder = out / "big" / spec.stem
    sizes = {p.name: p.stat().st_size for p in folder.iterdir() if p.is_file()}
    print(json.dumps({"base": base, "peak": peak(), "wall": wall, "sizes": sizes,
                      "traced": traced}))
    """
)


def _spec(path: Path, runs: int, n_samples: int, trajectories: bool) -> Path:
    text = SPEC.format(runs=runs, n_samples=n_samples, trajectories=str(trajectories).lower())
    path.write_text(text, encoding="utf-8")
    return path


def _load() -> float:
    return os.getloadavg()[0]


def memory_case(
    code: Path, runs: int, n_samples: int, trajectories: bool, traced: bool = False
) -> dict:
    """One sweep in a fresh process running the package at ``code`` (``traced``: also the
    peak of ``tracemalloc`` during the sweep, which slows it down)."""
    with tempfile.TemporaryDirectory(prefix="rwp-bench-outputs-") as tmp:
        tmp_path = Path(tmp)
        warm = _spec(tmp_path / "warm.yaml", 10, n_samples, trajectories)
        spec = _spec(tmp_path / "sweep.yaml", runs, n_samples, trajectories)
        env = {**os.environ, "PYTHONPATH": str(code), "PYTHONHASHSEED": "0",
               "BENCH_TRACEMALLOC": "1" if traced else "0"}  # fmt: skip
        load = _load()
        done = subprocess.run(
            [sys.executable, "-c", CHILD, str(warm), str(spec), str(tmp_path / "out")],
            cwd=code,
            env=env,
            capture_output=True,
            text=True,
            check=False,
        )
        if done.returncode != 0:
            raise RuntimeError(done.stderr.strip().splitlines()[-1])
        out = json.loads(done.stdout.strip().splitlines()[-1])
    out.update(runs=runs, n_samples=n_samples, trajectories=trajectories, load=load)
    out["extra"] = out["peak"] - out["base"]
    if traced:  # the peak of Python and numpy allocations during the sweep
        out["extra"] = out["traced"]
    return out


def memory_table(
    label: str, code: Path, plans: list[tuple[bool, int, tuple[int, ...]]], traced: bool
):
    """Rows of the memory table for one checkout; ``plans`` = (trajectories, N, sizes).

    The bytes per run are the growth of the memory between the last two sizes divided by the
    runs added (the first size shows the allocator's warm-up: a heap that grows over the
    first few blocks and then stays)."""
    rows = []
    for trajectories, n_samples, sizes in plans:
        cases = [memory_case(code, n, n_samples, trajectories, traced) for n in sizes]
        per_run = (cases[-1]["extra"] - cases[-2]["extra"]) / (sizes[-1] - sizes[-2])
        for case in cases:
            disk = sum(v for k, v in case["sizes"].items() if k.startswith("trajectories"))
            rows.append(
                {
                    "code": label,
                    "mode": "trajectories" if trajectories else "metrics-only",
                    "n_samples": n_samples,
                    "runs": case["runs"],
                    "wall_s": round(case["wall"], 2),
                    "measure": "tracemalloc peak" if traced else "peak RSS - base",
                    "extra_MB": round(case["extra"] / 1e6, 1),
                    "bytes_per_run_marginal": round(per_run),
                    "metrics_csv_bytes_per_run": round(case["sizes"]["metrics.csv"] / case["runs"]),
                    "trajectory_file_bytes_per_run": round(disk / case["runs"]) if disk else 0,
                    "load_1min": round(case["load"], 2),
                }
            )
            print(json.dumps(rows[-1]), flush=True)
    return rows


def dask_crossover(sizes: list[int], n_samples: int, repeats: int) -> dict:
    """Best wall time of metrics-only sweeps, serial and on a reused 2-worker local cluster."""
    sys.path.insert(0, str(ROOT))
    from rwp.runs import dask_cluster
    from rwp.runs.executors import SerialExecutor
    from rwp.runs.runner import run_specs
    from rwp.runs.simulation import chunk_size

    out: dict = {"n_samples": n_samples, "runs_per_block": chunk_size(n_samples), "rows": []}
    executor = dask_cluster.DaskExecutor(n_workers=2)
    start = time.perf_counter()
    executor.client().wait_for_workers(2)
    out["cluster_start_s"] = round(time.perf_counter() - start, 2)
    with tempfile.TemporaryDirectory(prefix="rwp-bench-dask-") as tmp:
        tmp_path = Path(tmp)
        warm = _spec(tmp_path / "warm.yaml", 2 * chunk_size(n_samples), n_samples, False)
        for ex in (SerialExecutor(), executor):  # compile and import on both sides
            run_specs([warm], tmp_path / "warm", force=True, executor=ex)
        for runs in sizes:
            spec = _spec(tmp_path / f"sweep{runs}.yaml", runs, n_samples, False)
            row: dict = {"runs": runs, "load_1min_before": round(_load(), 2)}
            for name, ex in (("serial", SerialExecutor()), ("dask", executor)):
                best = float("inf")
                for _ in range(repeats):
                    t = time.perf_counter()
                    run_specs([spec], tmp_path / name, force=True, executor=ex)
                    best = min(best, time.perf_counter() - t)
                row[f"{name}_s"] = round(best, 3)
            row["dask_over_serial"] = round(row["dask_s"] / row["serial_s"], 2)
            tasks = -(-runs // chunk_size(n_samples))
            row["tasks"] = tasks
            row["dask_ran_serially"] = tasks < dask_cluster.MIN_TASKS
            row["load_1min_after"] = round(_load(), 2)
            out["rows"].append(row)
            print(json.dumps(row), flush=True)
    dask_cluster.close_all()
    # the smallest distributed sweep from which Dask is faster at every larger size measured
    rows = [r for r in out["rows"] if not r["dask_ran_serially"]]
    wins = [
        r["runs"] for i, r in enumerate(rows) if all(x["dask_s"] < x["serial_s"] for x in rows[i:])
    ]
    out["smallest_sweep_where_dask_wins"] = min(wins) if wins else None
    return out


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--code", type=Path, help="another checkout to measure (before)")
    parser.add_argument("--runs", type=int, default=100_000, help="the big sweep's runs")
    parser.add_argument("--n-samples", type=int, default=200)
    parser.add_argument("--before-traj-runs", type=int, default=20_000,
                        help="the before code's big trajectory sweep")  # fmt: skip
    parser.add_argument("--tracemalloc", action="store_true",
                        help="memory as the tracemalloc peak instead of peak RSS")  # fmt: skip
    parser.add_argument("--skip-memory", action="store_true")
    parser.add_argument("--only-code", action="store_true", help="measure only --code")
    parser.add_argument("--dask", action="store_true", help="also time the Dask crossover")
    parser.add_argument("--dask-sizes", default="4000,8000,16000,32000,64000")
    parser.add_argument("--dask-n-samples", type=int, default=1000)
    parser.add_argument("--json", type=Path, help="write every figure to this file")
    args = parser.parse_args(argv)
    n, big = args.n_samples, args.runs
    block = 4_000_000 // n
    result: dict = {
        "machine": {
            "cpus": os.cpu_count(),
            "python": platform.python_version(),
            "load_1min_at_start": round(_load(), 2),
        }
    }
    if not args.skip_memory:
        sizes = tuple(sorted({max(block, big // 5), max(2 * block, 3 * big // 5), big}))
        after = [(False, n, sizes), (True, n, sizes)]
        result["memory"] = (
            [] if args.only_code else memory_table("this checkout", ROOT, after, args.tracemalloc)
        )
        if args.code is not None:
            few = args.before_traj_runs
            before = [(False, n, sizes), (True, n, (few // 4, few // 2, few))]
            result["memory"] += memory_table(f"{args.code}", args.code, before, args.tracemalloc)
    if args.dask:
        sizes = [int(s) for s in args.dask_sizes.split(",")]
        result["dask"] = dask_crossover(sizes, args.dask_n_samples, repeats=2)
    result["machine"]["load_1min_at_end"] = round(_load(), 2)
    print(json.dumps(result["machine"]))
    if args.json is not None:
        args.json.write_text(json.dumps(result, indent=2) + "\n", encoding="utf-8")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
