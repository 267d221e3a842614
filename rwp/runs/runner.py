"""Run experiment specs into ``<out>/<spec stem>/``: plan, cache, execute, write atomically.

:func:`plan` loads every spec first (so a bad spec stops everything before anything is
written), adds the dependencies found beside them, and orders them so every experiment runs
after what it depends on (``depends_on`` and ``reconstructed_from``). :func:`run_experiment`
skips an experiment whose results are current (``rwp.runs.cache``) unless forced; otherwise
it builds the whole folder in a staging area and swaps it in (``rwp.runs.store``):
``metrics.csv`` and ``trajectories.csv`` (simulation) or the analysis's tables and
``summary.json``, the figures (PNG; SVG where the spec asks), ``manifest.json``,
``provenance.json`` and ``run.log`` (the only file with wall-clock times).
"""

from __future__ import annotations

import concurrent.futures
import datetime
import graphlib
import importlib
import importlib.util
import math
import multiprocessing
import os
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rwp.runs import store
from rwp.runs.cache import is_current
from rwp.runs.executors import Executor, SerialExecutor
from rwp.runs.expand import expand
from rwp.runs.provenance import build_provenance, display_path, sha256_file
from rwp.runs.simulation import simulate_runs
from rwp.runs.tables import csv_text, json_text
from rwp.spec.load import SpecError, load_spec
from rwp.spec.schema import AnalysisSpec, SimulationSpec, check_key_values, option_names

Spec = SimulationSpec | AnalysisSpec
Progress = Callable[[str], None]

#: File names an analysis may not use for its tables and figures.
RESERVED = frozenset({"manifest", "provenance", "summary", "run", "metrics", "trajectories"})


class RunError(Exception):
    """An experiment cannot run with the inputs it was given (one-line message)."""


@dataclass(frozen=True)
class Planned:
    """A loaded spec ready to run."""

    name: str
    path: Path
    spec: Spec

    def dependencies(self) -> list[str]:
        deps = list(self.spec.depends_on)
        if isinstance(self.spec, SimulationSpec) and self.spec.reconstructed_from is not None:
            deps.append(self.spec.reconstructed_from.experiment)
        return list(dict.fromkeys(deps))


@dataclass(frozen=True)
class Outcome:
    """What happened to one experiment."""

    name: str
    status: str  # "ran" or "cached"
    folder: Path
    seconds: float
    n_runs: int = 0
    notes: tuple[str, ...] = field(default_factory=tuple)


def plan(paths: Sequence[Path | str]) -> list[Planned]:
    """Load the specs (and their dependencies beside them), ordered by dependency.

    Raises
    ------
    SpecError
        For any invalid spec, a repeated experiment name, or a dependency cycle.
    """
    loaded: dict[str, Planned] = {}
    queue = [Path(p) for p in paths]
    while queue:
        path = queue.pop(0)
        name = path.stem
        if name in loaded:
            if loaded[name].path.resolve() != path.resolve():
                raise SpecError(
                    path,
                    "",
                    f"experiment name {name!r} also given by {display_path(loaded[name].path)}",
                )
            continue
        item = Planned(name, path, load_spec(path))
        loaded[name] = item
        for dep in item.dependencies():
            beside = path.parent / f"{dep}.yaml"
            if dep not in loaded and beside.is_file():
                queue.append(beside)
    order = list(loaded)
    sorter: graphlib.TopologicalSorter[str] = graphlib.TopologicalSorter()
    for name in order:
        sorter.add(name, *[d for d in loaded[name].dependencies() if d in loaded])
    try:
        sorter.prepare()
    except graphlib.CycleError as exc:
        cycle = list(exc.args[1])
        raise SpecError(
            loaded[cycle[0]].path, "depends_on", f"dependency cycle: {' -> '.join(cycle)}"
        ) from None
    result = []
    while sorter.is_active():
        ready = sorted(sorter.get_ready(), key=order.index)
        for name in ready:
            result.append(loaded[name])
            sorter.done(name)
    return result


# ----------------------------------------------------------------------------- inputs


def _column_value(key: str, column: str, raw: Any, unit: str) -> Any:
    """A ``ranked.csv`` cell as the value of override ``key`` (unit-converted for x1_0/x2_0)."""
    if key == "u_bound":
        if raw is None or (isinstance(raw, float) and (math.isnan(raw) or math.isinf(raw))):
            return None
        if isinstance(raw, str) and raw.strip().lower() in ("", "inf", "none", "null"):
            return None
    if isinstance(raw, str) and key not in option_names():
        try:
            raw = float(raw)
        except ValueError:
            return raw
    if isinstance(raw, np.generic):
        raw = raw.item()
    if key in ("x1_0", "x2_0") and isinstance(raw, int | float):
        if column.endswith("_deg") and unit == "rad":
            return math.radians(raw)
        if column.endswith("_rad") and unit == "deg":
            return math.degrees(raw)
    return raw


def reconstructed_overrides(item: Planned, out: Path) -> tuple[dict[str, Any], str, str]:
    """Override values from ``<out>/<experiment>/ranked.csv`` row ``rank``.

    Returns the overrides, the table's relative name and its SHA-256.

    Raises
    ------
    RunError
        If the table, its row or a mapped column is missing, or a value is invalid.
    """
    spec = item.spec
    assert isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None
    source = spec.reconstructed_from
    relative = f"{source.experiment}/ranked.csv"
    table_path = out / relative
    where = f"{display_path(item.path)}: reconstructed_from"
    if not table_path.is_file():
        raise RunError(
            f"{where}: {display_path(table_path)} not found (run the "
            f"{source.experiment!r} experiment first)"
        )
    try:
        table = pd.read_csv(table_path)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise RunError(
            f"{where}: {display_path(table_path)} unreadable: "
            f"{str(exc).splitlines()[0] if str(exc) else type(exc).__name__}"
        ) from None
    if "rank" in table.columns:
        rows = table[table["rank"] == source.rank]
    else:
        rows = table.iloc[source.rank - 1 : source.rank]
    if rows.empty:
        raise RunError(
            f"{where}.rank: no row with rank {source.rank} in {display_path(table_path)}"
        )
    row = rows.iloc[0]
    laws = [c.law for c in spec.controllers]
    overrides = {}
    for key, column in source.apply.items():
        if column not in table.columns:
            raise RunError(
                f"{where}.apply.{key}: column {column!r} not in "
                f"{display_path(table_path)} (columns: {', '.join(table.columns)})"
            )
        value = _column_value(key, column, row[column], spec.initial_state.unit)
        message = check_key_values(key, [value], laws)
        if message:
            raise RunError(f"{where}.apply.{key}: column {column!r}: {message}")
        overrides[key] = value
    return overrides, relative, sha256_file(table_path)


def dependency_inputs(item: Planned, out: Path) -> dict[str, str | None]:
    """SHA-256 of each dependency's ``provenance.json`` (None where it has no results), and
    of every file an analysis declares it reads (``AnalysisDef.input_files``, relative to
    the spec's folder), so that changing one of them re-runs the experiment."""
    inputs: dict[str, str | None] = {}
    for dep in item.spec.depends_on:
        path = out / dep / "provenance.json"
        inputs[f"{dep}/provenance.json"] = sha256_file(path) if path.is_file() else None
    if isinstance(item.spec, AnalysisSpec):
        from rwp.analyses import get as get_analysis

        for name in get_analysis(item.spec.analysis).input_files:
            path = Path(item.path).parent / name
            inputs[name] = sha256_file(path) if path.is_file() else None
    return inputs


# ----------------------------------------------------------------------------- outputs


def _optional_module(name: str) -> Any | None:
    """Import ``name`` if it exists; None only when that module (or its package) is absent."""
    try:
        return importlib.import_module(name)
    except ModuleNotFoundError as exc:
        if exc.name is not None and name.startswith(exc.name):
            return None
        raise


def reference_available() -> bool:
    """Whether ``rwp.reference`` (the continuous-time reference) is installed."""
    return importlib.util.find_spec("rwp.reference") is not None


def save_figures(
    staging: store.Staging,
    figures: Mapping[str, Any],
    captions: Mapping[str, str],
    formats: Sequence[str] = ("png",),
) -> list[dict[str, str]]:
    """Write each figure as ``<key>.png`` (and ``<key>.svg`` if in ``formats``) by the
    report's one figure-writing policy (``rwp.report.figures.figure_files``)."""
    import matplotlib.pyplot as plt

    from rwp.report.figures import figure_files

    entries = []
    for key in sorted(figures):
        _check_key(key, "figure")
        fig = figures[key]
        for ext, data in figure_files(fig, formats).items():
            staging.write_bytes(f"{key}.{ext}", data)
        plt.close(fig)
        entry = {"file": f"{key}.png"}
        if "svg" in formats:
            entry["svg"] = f"{key}.svg"
        entries.append({**entry, "caption": captions[key]})
    return entries


def _figure_formats(spec: Spec) -> tuple[str, ...]:
    """PNG, and SVG where the spec asks for it (``outputs.svg``)."""
    return ("png", "svg") if spec.outputs.svg else ("png",)


def _check_key(key: str, what: str) -> None:
    if not key or key in RESERVED or not key.replace("_", "").replace("-", "").isalnum():
        raise RunError(
            f"{what} name {key!r} is not allowed (a plain file stem, not one of {sorted(RESERVED)})"
        )


def _manifest(item: Planned, tables: list[dict[str, str]], figures: list[dict[str, str]]):
    spec = item.spec
    simulation = isinstance(spec, SimulationSpec)
    return {
        "name": item.name,
        "title": spec.title,
        "kind": spec.kind,
        "setup": spec.setup if simulation else None,
        "reading": spec.reading if simulation else None,
        "description": spec.description,
        "spec_file": display_path(item.path),
        "figure_kind": spec.figure.kind if simulation and spec.figure.kind != "none" else None,
        "tables": tables,
        "figures": figures,
    }


def _figure_caption(spec: SimulationSpec, key: str) -> str:
    """Caption of figure ``key``: the figure's title, its setup and its reading."""
    if key == spec.figure.kind:
        head = spec.figure.title or spec.title
    else:
        head = f"{spec.title}: {key.replace('_', ' ')}"
    caption = f"{head} (setup: {spec.setup}"
    return caption + (f"; reading: {spec.reading})" if spec.reading else ")")


# ----------------------------------------------------------------------------- running


def _run_simulation(
    item: Planned,
    staging: store.Staging,
    executor: Executor,
    overrides: dict[str, Any],
    log: list[str],
    progress: Progress | None,
) -> int:
    spec = item.spec
    assert isinstance(spec, SimulationSpec)
    runs = expand(spec, item.name, overrides)
    with_reference = spec.reference.enabled and reference_available()
    if spec.reference.enabled and not with_reference:
        log.append("note: reference enabled but rwp.reference is not available; skipped")
    result = simulate_runs(spec, runs, executor, with_reference=with_reference, progress=progress)
    log.append(f"runs: {len(runs)} in {result.n_chunks} chunk(s)")
    log.append(f"simulate+metrics: {result.seconds_simulate:.3f} s")
    if with_reference:
        log.append(f"reference: {result.seconds_reference:.3f} s")
    start = time.perf_counter()
    staging.write_text("metrics.csv", csv_text(result.metrics))
    tables = [
        {
            "file": "metrics.csv",
            "caption": "One row per run: controller, gains, setup and measured metrics",
        }
    ]
    traj = result.trajectories
    if traj is not None:
        staging.write_text("trajectories.csv", csv_text(traj))
        tables.append(
            {
                "file": "trajectories.csv",
                "caption": "Sampled signals per run (long format)"
                + (", with the continuous-time reference" if with_reference else ""),
            }
        )
    log.append(f"write tables: {time.perf_counter() - start:.3f} s")
    figures: list[dict[str, str]] = []
    module = _optional_module("rwp.report.figures")
    if module is None or not hasattr(module, "experiment_figures"):
        log.append("note: rwp.report.figures.experiment_figures not available; no figures")
    else:
        start = time.perf_counter()
        traj_frame = traj if traj is not None else pd.DataFrame(columns=["run_id", "k", "t"])
        made = module.experiment_figures(spec, result.metrics, traj_frame)
        captions = {k: _figure_caption(spec, k) for k in made}
        figures = save_figures(staging, made, captions, _figure_formats(spec))
        log.append(f"figures: {len(figures)} in {time.perf_counter() - start:.3f} s")
    staging.write_text("manifest.json", json_text(_manifest(item, tables, figures)))
    return len(runs)


def _run_analysis(
    item: Planned, out: Path, staging: store.Staging, executor: Executor, log: list[str]
) -> None:
    from rwp.analyses import AnalysisContext, AnalysisOutput, get

    spec = item.spec
    assert isinstance(spec, AnalysisSpec)
    config = spec.parsed_config()
    context = AnalysisContext(results_root=out, spec_path=item.path, executor=executor)
    start = time.perf_counter()
    output = get(spec.analysis).run(config, context)
    log.append(f"analysis {spec.analysis}: {time.perf_counter() - start:.3f} s")
    if not isinstance(output, AnalysisOutput):
        raise RunError(
            f"analysis {spec.analysis!r} returned {type(output).__name__}, not an AnalysisOutput"
        )
    tables = []
    for key in sorted(output.tables):
        _check_key(key, "table")
        staging.write_text(f"{key}.csv", csv_text(output.tables[key]))
        tables.append({"file": f"{key}.csv", "caption": output.captions.get(key, key)})
    try:
        summary = json_text(output.summary)
    except (TypeError, ValueError) as exc:
        raise RunError(f"analysis {spec.analysis!r}: summary: {exc}") from None
    staging.write_text("summary.json", summary)
    captions = {k: output.captions.get(k, k) for k in output.figures}
    figures = save_figures(staging, output.figures, captions, _figure_formats(spec))
    staging.write_text("manifest.json", json_text(_manifest(item, tables, figures)))


def run_experiment(
    item: Planned,
    out: Path | str,
    *,
    force: bool = False,
    executor: Executor | None = None,
    progress: Progress | None = None,
) -> Outcome:
    """Run one planned experiment into ``<out>/<name>/`` (or keep it if current)."""
    out = Path(out)
    executor = executor or SerialExecutor()
    start = time.perf_counter()
    overrides: dict[str, Any] = {}
    inputs = dependency_inputs(item, out)
    spec = item.spec
    if isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None:
        overrides, relative, digest = reconstructed_overrides(item, out)
        inputs[relative] = digest
    provenance = build_provenance(item.name, item.path, inputs)
    folder = out / item.name
    if not force and is_current(folder, provenance):
        return Outcome(item.name, "cached", folder, time.perf_counter() - start)
    out.mkdir(parents=True, exist_ok=True)
    store.recover(out)
    log = [
        f"started: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}",
        f"experiment: {item.name}",
        f"spec: {display_path(item.path)}",
        f"executor: {type(executor).__name__}",
    ]
    if overrides:
        log.append("overrides: " + ", ".join(f"{k}={v}" for k, v in overrides.items()))
    n_runs = 0
    with store.Staging(out, item.name) as staging:
        if isinstance(spec, SimulationSpec):
            n_runs = _run_simulation(item, staging, executor, overrides, log, progress)
        else:
            _run_analysis(item, out, staging, executor, log)
        staging.write_text("provenance.json", json_text(provenance))
        seconds = time.perf_counter() - start
        log.append(f"total: {seconds:.3f} s")
        staging.write_text("run.log", "\n".join(log) + "\n")
        staging.commit()
    notes = tuple(line.removeprefix("note: ") for line in log if line.startswith("note: "))
    return Outcome(item.name, "ran", folder, seconds, n_runs, notes)


def _announce(progress: Progress | None, i: int, n: int, outcome: Outcome) -> None:
    if progress is None:
        return
    detail = f"{outcome.n_runs} runs, " if outcome.n_runs else ""
    progress(f"[{i}/{n}] {outcome.name}: {outcome.status} ({detail}{outcome.seconds:.2f} s)")
    for note in outcome.notes:
        progress(f"    note: {note}")


def _run_in_worker(item: Planned, out: Path, force: bool, executor: Executor | None) -> Outcome:
    """Worker-process entry point of :func:`_run_parallel` (module level, so picklable)."""
    return run_experiment(item, out, force=force, executor=executor)


def start_method() -> str:
    """How worker processes start: ``fork`` where it is safe, else ``spawn``.

    A forked worker inherits the modules this process has imported (numpy, scipy,
    matplotlib, the controllers), which a spawned one imports again (about 1.5 s each).
    Forking is safe only while this process runs a single thread and has not started
    numba's thread pool (GNU OpenMP, one of its threading layers, does not survive a fork).
    """
    if "fork" not in multiprocessing.get_all_start_methods() or threading.active_count() > 1:
        return "spawn"
    numba_parallel = sys.modules.get("numba.np.ufunc.parallel")
    if numba_parallel is not None and getattr(numba_parallel, "_is_initialized", True):
        return "spawn"
    return "fork"


def _init_worker(threads: int) -> None:
    """Set up a worker process of :func:`_run_parallel` to use ``threads`` threads.

    The workers already run side by side on the cores, so each one's compiled kernels get
    ``threads`` threads (the cores divided among the workers), and idle OpenMP threads sleep
    instead of spinning (a spinning thread takes the core the other worker needs).
    """
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    os.environ["NUMBA_NUM_THREADS"] = str(threads)
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before the fork: its thread count was read already
        numba.set_num_threads(min(threads, numba.config.NUMBA_NUM_THREADS))


def _usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # pragma: no cover - not Linux
        return os.cpu_count() or 1


def _priority(planned: Sequence[Planned]) -> list[Planned]:
    """The submission order of :func:`_run_parallel`: likely-longest experiments first.

    Experiments that others depend on come first (their dependents wait for them), then
    analyses (each one many simulations), then simulation specs, each group in plan order;
    starting the long ones first keeps both workers busy to the end.
    """
    needed = {d for item in planned for d in item.dependencies()}

    def key(indexed: tuple[int, Planned]) -> tuple[bool, bool, int]:
        i, item = indexed
        return (item.name not in needed, isinstance(item.spec, SimulationSpec), i)

    return [item for _, item in sorted(enumerate(planned), key=key)]


def _run_parallel(
    planned: list[Planned],
    out: Path,
    *,
    force: bool,
    executor: Executor | None,
    progress: Progress | None,
    jobs: int,
) -> list[Outcome]:
    """Run independent experiments in ``jobs`` processes, each after its dependencies.

    Every experiment is computed exactly as in a serial run (same code, same chunks), in a
    worker process (:func:`start_method`), so the results do not depend on ``jobs``.
    Ready experiments are submitted in :func:`_priority` order.
    """
    names = {item.name for item in planned}
    order = _priority(planned)
    waiting = {item.name: {d for d in item.dependencies() if d in names} for item in planned}
    by_name = {item.name: item for item in planned}
    done: dict[str, Outcome] = {}
    n = len(planned)
    context = multiprocessing.get_context(start_method())
    threads = max(1, _usable_cores() // jobs)
    with concurrent.futures.ProcessPoolExecutor(
        max_workers=jobs, mp_context=context, initializer=_init_worker, initargs=(threads,)
    ) as pool:
        running: dict[concurrent.futures.Future[Outcome], str] = {}

        def submit_ready() -> None:
            for item in order:
                name = item.name
                if name in done or name in running.values() or waiting[name] - set(done):
                    continue
                if progress is not None:
                    progress(f"[{len(done) + len(running) + 1}/{n}] {name} ...")
                running[pool.submit(_run_in_worker, by_name[name], out, force, executor)] = name

        submit_ready()
        try:
            while running:
                finished, _ = concurrent.futures.wait(
                    running, return_when=concurrent.futures.FIRST_COMPLETED
                )
                for future in finished:
                    name = running.pop(future)
                    done[name] = future.result()
                    _announce(progress, len(done), n, done[name])
                submit_ready()
        except BaseException:
            for future in running:
                future.cancel()
            raise
    return [done[item.name] for item in planned]


def run_specs(
    paths: Sequence[Path | str],
    out: Path | str = "results",
    *,
    force: bool = False,
    executor: Executor | None = None,
    progress: Progress | None = None,
    jobs: int = 1,
) -> list[Outcome]:
    """Plan and run specs in dependency order; see :func:`plan` and :func:`run_experiment`.

    ``jobs > 1`` runs independent experiments in that many worker processes (with the
    default serial executor only; a Dask executor parallelises within an experiment).
    """
    planned = plan(paths)
    out = Path(out)
    if jobs > 1 and len(planned) > 1 and isinstance(executor or SerialExecutor(), SerialExecutor):
        return _run_parallel(
            planned, out, force=force, executor=executor, progress=progress, jobs=jobs
        )
    outcomes = []
    for i, item in enumerate(planned, 1):
        if progress is not None:
            progress(f"[{i}/{len(planned)}] {item.name} ...")
        outcome = run_experiment(item, out, force=force, executor=executor, progress=progress)
        _announce(progress, i, len(planned), outcome)
        outcomes.append(outcome)
    return outcomes
