"""Run experiment specs into ``<out>/<spec stem>/``: plan, cache, execute, write atomically.

:func:`plan` loads every spec first (so a bad spec stops everything before anything is
written), adds the dependencies found beside them, and orders them so every experiment runs
after what it depends on (``depends_on`` and ``reconstructed_from``). :func:`run_experiment`
skips an experiment whose results are current (``rwp.runs.cache``) unless forced; otherwise
it builds the whole folder in a staging area and swaps it in (``rwp.runs.store``):
``metrics.csv`` and ``trajectories.parquet`` (simulation, written block by block by
``rwp.runs.streaming``) or the analysis's tables and ``summary.json``, the figures (PNG;
SVG where the spec asks), ``manifest.json``, ``provenance.json`` and ``run.log`` (the only
file with wall-clock times).
"""

from __future__ import annotations

import concurrent.futures
import contextlib
import datetime
import graphlib
import importlib
import importlib.util
import math
import multiprocessing
import os
import signal
import sys
import threading
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from rwp import style
from rwp.runs import store
from rwp.runs.cache import cache_status
from rwp.runs.executors import Executor, SerialExecutor, die_with_parent
from rwp.runs.provenance import (
    Environment,
    build_provenance,
    display_path,
    environment,
    sha256_file,
)
from rwp.spec.load import SpecError, load_merged, validate_spec
from rwp.spec.schema import AnalysisSpec, SimulationSpec, check_key_values, option_names

Spec = SimulationSpec | AnalysisSpec
Progress = Callable[[str], None]

#: File names an analysis may not use for its tables and figures.
RESERVED = frozenset({"manifest", "provenance", "summary", "run", "metrics", "trajectories"})
#: Simulations with more runs than this keep their tables but draw no figures (they would
#: need every trajectory in memory, and a figure of more curves is unreadable).
FIGURE_MAX_RUNS = 2000


RunError = store.RunError  # an experiment cannot run with the inputs it was given

#: Bytes of memory per kept trajectory sample (the frame, the simulated arrays and the CSV
#: text held at once), measured: see :func:`memory_estimate`.
BYTES_PER_TRAJECTORY_SAMPLE = 260
#: Bytes per run for its metrics row, its expanded parameters and its CSV text.
BYTES_PER_RUN = 4_000
#: Bytes an experiment needs besides (the interpreter, numpy, scipy, matplotlib, a chunk).
BASE_BYTES = 400 * 2**20


@dataclass(frozen=True)
class Planned:
    """A loaded spec ready to run."""

    name: str
    path: Path
    spec: Spec
    #: The spec files this one ``extends``, nearest first.
    bases: tuple[Path, ...] = ()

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
        if not store.valid_name(name):
            raise SpecError(
                path,
                "",
                f"the experiment name {name!r} (the file name) names its results folder: use "
                "ASCII letters, digits, '_', '.' and '-', starting with a letter or digit",
            )
        if store.reserved_name(name):
            raise SpecError(
                path,
                "",
                f"the experiment name {name!r} is reserved for the report, the claims or "
                "the cache in a results folder; rename the spec",
            )
        data, root, bases = load_merged(path)
        item = Planned(name, path, validate_spec(data, path, root), tuple(bases))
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


def reconstructed_table(source: Any) -> str:
    """The table a ``reconstructed_from`` entry reads, relative to the output folder."""
    return f"{source.experiment}/ranked.csv"


def reconstructed_overrides(item: Planned, out: Path) -> tuple[dict[str, Any], str, str]:
    """Override values from ``<out>/<experiment>/ranked.csv`` row ``rank``.

    Returns the overrides, the table's relative name and its SHA-256.

    Raises
    ------
    RunError
        If the table, its row or a mapped column is missing, or a value is invalid.
    """
    import pandas as pd

    spec = item.spec
    assert isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None
    source = spec.reconstructed_from
    relative = reconstructed_table(source)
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
    """Whether ``rwp.sim.reference`` (the continuous-time reference) is installed."""
    return importlib.util.find_spec("rwp.sim.reference") is not None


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
    manifest: dict[str, Any],
) -> int:
    from rwp.runs import tables
    from rwp.runs.streaming import write_simulation

    spec = item.spec
    assert isinstance(spec, SimulationSpec)
    with_reference = spec.reference.enabled and reference_available()
    if spec.reference.enabled and not with_reference:
        log.append("note: reference enabled but rwp.sim.reference is not available; skipped")
    start = time.perf_counter()
    traj_file = tables.TRAJECTORIES_FILE if spec.outputs.trajectories else None
    result = write_simulation(
        spec,
        item.name,
        overrides,
        executor,
        with_reference=with_reference,
        metrics_path=staging.path(tables.METRICS_FILE),
        trajectories_path=staging.path(traj_file) if traj_file else None,
    )
    n_runs = result.n_runs
    log.extend(f"note: {note}" for note in result.notes)
    if progress is not None and time.perf_counter() - start > 1.0:
        progress(f"    {n_runs} runs in {result.n_chunks} chunk(s)")
    log.append(f"runs: {n_runs} in {result.n_chunks} chunk(s)")
    log.append(f"simulate+metrics: {result.seconds_simulate:.3f} s")
    if with_reference:
        log.append(f"reference: {result.seconds_reference:.3f} s")
    tables_made = [
        {
            "file": tables.METRICS_FILE,
            "caption": "One row per run: controller, gains, setup and measured metrics",
        }
    ]
    if traj_file:
        tables_made.append(
            {
                "file": traj_file,
                "caption": "Sampled signals per run (long format, Parquet)"
                + (", with the continuous-time reference" if with_reference else ""),
            }
        )
    log.append(f"simulate and write tables: {time.perf_counter() - start:.3f} s")
    figures: list[dict[str, str]] = []
    module = _optional_module("rwp.report.figures")
    if module is None or not hasattr(module, "experiment_figures"):
        log.append("note: rwp.report.figures.experiment_figures not available; no figures")
    elif traj_file and n_runs > FIGURE_MAX_RUNS:
        log.append(f"note: {n_runs} runs > {FIGURE_MAX_RUNS}: no figures drawn")
    elif traj_file:
        start = time.perf_counter()
        metrics = tables.read_metrics(staging.dir)
        made = module.experiment_figures(spec, metrics, tables.read_trajectories(staging.dir))
        captions = {k: _figure_caption(spec, k) for k in made}
        figures = save_figures(staging, made, captions, _figure_formats(spec))
        log.append(f"figures: {len(figures)} in {time.perf_counter() - start:.3f} s")
    manifest.update(_manifest(item, tables_made, figures))
    return n_runs


def _run_analysis(
    item: Planned,
    out: Path,
    staging: store.Staging,
    executor: Executor,
    log: list[str],
    manifest: dict[str, Any],
) -> None:
    from rwp.analyses import AnalysisContext, AnalysisOutput, get
    from rwp.runs.tables import csv_text, json_text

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
    for key in sorted(getattr(output, "documents", {})):
        _check_key(key, "document")
        staging.write_text(f"{key}.json", json_text(output.documents[key]))
    captions = {k: output.captions.get(k, k) for k in output.figures}
    figures = save_figures(staging, output.figures, captions, _figure_formats(spec))
    manifest.update(_manifest(item, tables, figures))


def expected_provenance(
    item: Planned,
    out: Path,
    *,
    code: str | None = None,
    env: Environment | None = None,
    read_overrides: bool = True,
) -> tuple[dict[str, Any], dict[str, Any]]:
    """The provenance a run of ``item`` into ``out`` records now, and the overrides it
    reads from another experiment (``reconstructed_from``). The cache (and the claims gate,
    ``rwp check``) compare it with the stored one.

    ``env``: the run's code hash, git state and package versions (taken here where not
    given). With ``read_overrides`` false the ``reconstructed_from`` table is only hashed,
    not read (no overrides returned, no error for a missing table: its hash is then None,
    which no stored provenance holds); enough to decide whether the cache is current, since
    the same table gives the same overrides.

    Raises
    ------
    RunError
        A ``reconstructed_from`` table, row or column is missing (``read_overrides`` only).
    """
    overrides: dict[str, Any] = {}
    inputs = dependency_inputs(item, out)
    spec = item.spec
    if isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None:
        if read_overrides:
            overrides, relative, digest = reconstructed_overrides(item, out)
        else:
            relative = reconstructed_table(spec.reconstructed_from)
            digest = sha256_file(out / relative) if (out / relative).is_file() else None
        inputs[relative] = digest
    provenance = build_provenance(
        item.name,
        item.path,
        inputs,
        code=code,
        spec=item.spec.model_dump(mode="json"),
        extends=item.bases,
        env=env,
    )
    return provenance, overrides


def run_experiment(
    item: Planned,
    out: Path | str,
    *,
    force: bool = False,
    executor: Executor | None = None,
    progress: Progress | None = None,
    env: Environment | None = None,
) -> Outcome:
    """Run one planned experiment into ``<out>/<name>/`` (or keep it if current);
    ``env``: the run's :class:`~rwp.runs.provenance.Environment` (taken here if not given)."""
    out = Path(out)
    executor = executor or SerialExecutor()
    start = time.perf_counter()
    provenance, overrides = expected_provenance(item, out, env=env)
    folder = out / item.name
    current, stale = cache_status(folder, provenance)
    if not force and current:
        return Outcome(item.name, "cached", folder, time.perf_counter() - start)
    problem = store.replace_problem(out, item.name)
    if problem:
        raise RunError(problem)
    try:
        return _write_experiment(item, out, executor, progress, overrides, provenance, stale)
    except OSError as exc:
        raise _write_error(folder, exc) from None


def _write_error(where: Path, exc: OSError) -> RunError:
    """The one-line error of a failed write under ``where`` (the file, when known)."""
    return RunError(
        f"{where}: cannot write the results: {exc.strerror or exc}"
        + (f" ({exc.filename})" if exc.filename else "")
    )


def _write_experiment(
    item: Planned,
    out: Path,
    executor: Executor,
    progress: Progress | None,
    overrides: dict[str, Any],
    provenance: dict[str, Any],
    stale: str | None,
) -> Outcome:
    """Build ``<out>/<name>/`` in a staging folder and swap it in (see :func:`run_experiment`)."""
    from rwp.runs.tables import json_text

    start = time.perf_counter()
    spec = item.spec
    folder = out / item.name
    out.mkdir(parents=True, exist_ok=True)
    store.recover(out)
    log = [
        f"started: {datetime.datetime.now(datetime.UTC).isoformat(timespec='seconds')}",
        f"experiment: {item.name}",
        f"spec: {display_path(item.path)}",
        f"executor: {type(executor).__name__}",
    ]
    if stale:
        log.append(f"note: cached results not used: {stale}; run again")
    if overrides:
        log.append("overrides: " + ", ".join(f"{k}={v}" for k, v in overrides.items()))
    n_runs = 0
    manifest: dict[str, Any] = {}
    with store.Staging(out, item.name) as staging, style.context():
        if isinstance(spec, SimulationSpec):
            n_runs = _run_simulation(item, staging, executor, overrides, log, progress, manifest)
        else:
            _run_analysis(item, out, staging, executor, log, manifest)
        staging.write_text("provenance.json", json_text(provenance))
        manifest["files"] = staging.digests()
        staging.write_text("manifest.json", json_text(manifest))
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


def _run_in_worker(
    item: Planned,
    out: Path,
    force: bool,
    executor: Executor | None,
    env: Environment | None = None,
) -> Outcome:
    """Worker-process entry point of :func:`_run_parallel` (module level, so picklable).

    An interruption (SIGINT, or SIGTERM from the parent or from the parent's death) unwinds
    the staging folder and then ends the process, rather than taking the next experiment.
    The signal may also arrive between two experiments, where the pool's own code catches
    it; so a worker whose parent is gone, or that was told to stop, ends here instead of
    starting the experiment it was handed.
    """
    if _WORKER_STATE.get("stop") or os.getppid() != _WORKER_STATE.get("parent", os.getppid()):
        os._exit(130)
    try:
        return run_experiment(item, out, force=force, executor=executor, env=env)
    except KeyboardInterrupt:
        os._exit(130)


#: Per worker process (set by :func:`_init_worker`): its parent's pid and whether a SIGTERM
#: or SIGINT came; read by :func:`_run_in_worker`. Empty in the main process.
_WORKER_STATE: dict[str, int | bool] = {}


def _worker_interrupt(signum: int, frame: Any) -> None:
    """A worker's SIGTERM/SIGINT handler: remember it, then unwind as SIGINT does."""
    _WORKER_STATE["stop"] = True
    raise KeyboardInterrupt(f"signal {signum}")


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
    _WORKER_STATE["parent"] = os.getppid()
    signal.signal(signal.SIGTERM, _worker_interrupt)
    signal.signal(signal.SIGINT, _worker_interrupt)
    die_with_parent(signal.SIGTERM)
    os.environ["OMP_WAIT_POLICY"] = "PASSIVE"
    numba = sys.modules.get("numba")
    if numba is not None:  # imported before the fork: its thread count was read already
        # The pool is not launched yet (see start_method); size it as the environment now
        # says, or numba's next configuration reload (at a compilation) refuses the change.
        numba.config.NUMBA_NUM_THREADS = min(threads, numba.config.NUMBA_NUM_THREADS)
        os.environ["NUMBA_NUM_THREADS"] = str(numba.config.NUMBA_NUM_THREADS)
        numba.set_num_threads(numba.config.NUMBA_NUM_THREADS)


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
    env: Environment | None = None,
    done: Mapping[str, Outcome] | None = None,
) -> list[Outcome]:
    """Run independent experiments in ``jobs`` processes, each after its dependencies.

    Every experiment is computed exactly as in a serial run (same code, same chunks), in a
    worker process (:func:`start_method`), so the results do not depend on ``jobs``.
    Ready experiments are submitted in :func:`_priority` order. ``done``: outcomes already
    known (experiments found current), not run again.
    """
    done = dict(done or {})
    todo = [item for item in planned if item.name not in done]
    names = {item.name for item in todo}
    order = _priority(todo)
    waiting = {item.name: {d for d in item.dependencies() if d in names} for item in todo}
    by_name = {item.name: item for item in todo}
    number: dict[str, int] = {}
    n = len(planned)
    method = start_method()
    if method == "fork":
        _preload()
    context = multiprocessing.get_context(method)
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
                number[name] = len(done) + len(running) + 1  # the same at start and finish
                if progress is not None:
                    progress(f"[{number[name]}/{n}] {name} ...")
                future = pool.submit(_run_in_worker, by_name[name], out, force, executor, env)
                running[future] = name

        submit_ready()
        try:
            while running:
                finished, _ = concurrent.futures.wait(
                    running, return_when=concurrent.futures.FIRST_COMPLETED
                )
                for future in finished:
                    name = running.pop(future)
                    done[name] = future.result()
                    _announce(progress, number[name], n, done[name])
                submit_ready()
        except BaseException:
            for future in running:
                future.cancel()
            _stop_workers(pool)
            raise
    return [done[item.name] for item in planned]


#: Modules an experiment's run imports (simulation, tables, figures, the analyses' own
#: dependencies): imported once before the workers are forked, so that each forked worker
#: inherits them instead of importing them again. Only speed depends on this list.
WORKER_MODULES = (
    "pandas",
    "matplotlib.pyplot",
    "control",  # the LQR gains of the baselines
    "rwp.runs.streaming",
    "rwp.runs.tables",
    "rwp.report.figures",
    "rwp.analyses",
)


def _preload(modules: Sequence[str] = WORKER_MODULES) -> None:
    """Import ``modules`` (those that are installed) in this process before it forks."""
    for name in modules:
        _optional_module(name)


def _stop_workers(pool: concurrent.futures.ProcessPoolExecutor) -> None:
    """Send SIGTERM to the pool's workers (each cleans its staging folder and exits)."""
    for process in list(getattr(pool, "_processes", {}).values()):
        if process.is_alive():
            process.terminate()
    pool.shutdown(wait=False, cancel_futures=True)


def _interrupt(signum: int, frame: Any) -> None:
    """SIGTERM handler: act as SIGINT does (unwind, clean the staging folder, exit 130)."""
    raise KeyboardInterrupt(f"signal {signum}")


@contextlib.contextmanager
def _sigterm_as_interrupt():
    """Within: SIGTERM raises KeyboardInterrupt (main thread only; elsewhere unchanged)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, previous)


def default_memory_budget() -> int:
    """Bytes an experiment may plan to hold: half the machine's memory, at most 8 GiB."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        total = 8 * 2**30
    return int(min(8 * 2**30, total // 2))


def memory_estimate(spec: Spec) -> int:
    """Bytes a simulation experiment needs at its peak, estimated before running it.

    :data:`BASE_BYTES`, plus :data:`BYTES_PER_RUN` per run, plus, where trajectories are kept,
    :data:`BYTES_PER_TRAJECTORY_SAMPLE` per sample of every run (the long-format frame, the
    simulated arrays and the CSV text are held at once; measured on this code: 10 runs of
    10^5 samples with trajectories peaked 222 MB above the same spec with 100 samples, about
    222 bytes per sample, so the estimate errs on the high side). Metrics-only runs hold one chunk
    of samples at a time (``rwp.runs.simulation.SAMPLES_PER_CHUNK``), within the base.
    Analyses are bounded by their own configs and count as the base.
    """
    if not isinstance(spec, SimulationSpec):
        return BASE_BYTES
    runs = spec.n_runs()
    total = BASE_BYTES + BYTES_PER_RUN * runs
    if spec.outputs.trajectories:
        total += BYTES_PER_TRAJECTORY_SAMPLE * runs * spec.n_samples
    return total


def _gib(n: int) -> str:
    return f"{n / 2**30:.1f} GiB"


def preflight(planned: Sequence[Planned], out: Path, memory_budget: int | None = None) -> None:
    """Check, before anything is written, that every experiment can be written.

    ``out`` must be a folder (or not exist yet) on a writable file system; no experiment may
    replace a folder rwp did not write (:func:`rwp.runs.store.replace_problem`) and none may
    plan to need more than ``memory_budget`` bytes (:func:`memory_estimate`; default
    :func:`default_memory_budget`).

    Raises
    ------
    RunError
        One line naming the folder or the spec.
    """
    if os.path.lexists(out) and not out.is_dir():
        raise RunError(f"{out}: the results folder (--out) is a file, not a folder")
    existing = out
    while not os.path.lexists(existing) and existing != existing.parent:
        existing = existing.parent
    if existing.is_dir() and not os.access(existing, os.W_OK | os.X_OK):
        raise RunError(
            f"{existing}: cannot write the results there (read-only file system or no "
            "permission); choose another --out"
        )
    budget = default_memory_budget() if memory_budget is None else memory_budget
    for item in planned:
        problem = store.replace_problem(out, item.name)
        if problem:
            raise RunError(problem)
        need = memory_estimate(item.spec)
        if need > budget:
            spec = item.spec
            assert isinstance(spec, SimulationSpec)
            raise RunError(
                f"{display_path(item.path)}: {spec.n_runs()} runs x {spec.n_samples} samples "
                f"with trajectories need about {_gib(need)}, above the memory budget of "
                f"{_gib(budget)}; set outputs.trajectories: false, use fewer runs or samples, "
                "or raise the budget with --memory-budget GIB"
            )


def run_specs(
    paths: Sequence[Path | str],
    out: Path | str = "results",
    *,
    force: bool = False,
    executor: Executor | None = None,
    progress: Progress | None = None,
    jobs: int = 1,
    memory_budget: int | None = None,
    env: Environment | None = None,
) -> list[Outcome]:
    """Plan and run specs in dependency order; see :func:`plan` and :func:`run_experiment`.

    Every spec is loaded and every output checked (:func:`preflight`) before anything is
    written; the results folder is then locked (:class:`rwp.runs.store.OutputLock`) while
    experiments are written, and SIGTERM acts as SIGINT. Unless forced, the experiments
    whose results are current are found first, here (:func:`current_outcomes`); only the
    others are run. ``jobs > 1`` runs independent experiments in that many worker processes
    (with the default serial executor only; a Dask executor parallelises within an
    experiment); they end when this process does. ``env``: the run's code hash, git state
    and package versions (:func:`rwp.runs.provenance.environment`, taken here if not given).
    """
    planned = plan(paths)
    out = Path(out)
    preflight(planned, out, memory_budget)
    env = env if env is not None else environment()
    try:
        with _sigterm_as_interrupt(), store.OutputLock(out):
            return _run_planned(planned, out, force, executor, progress, jobs, env)
    except OSError as exc:
        raise _write_error(out, exc) from None


def current_outcomes(
    planned: Sequence[Planned], out: Path, env: Environment | None = None
) -> dict[str, Outcome]:
    """The experiments of ``planned`` (in plan order) whose results in ``out`` are current
    now, as "cached" outcomes: each one whose dependencies among ``planned`` are current
    too and whose folder passes :func:`rwp.runs.cache.cache_status` (every file verified).

    An experiment after a dependency that must run is left to :func:`run_experiment`, which
    checks its cache once that dependency is written.
    """
    names = {item.name for item in planned}
    found: dict[str, Outcome] = {}
    for item in planned:
        if any(d in names and d not in found for d in item.dependencies()):
            continue
        start = time.perf_counter()
        provenance, _ = expected_provenance(item, out, env=env, read_overrides=False)
        folder = out / item.name
        if cache_status(folder, provenance)[0]:
            found[item.name] = Outcome(item.name, "cached", folder, time.perf_counter() - start)
    return found


def _run_planned(
    planned: list[Planned],
    out: Path,
    force: bool,
    executor: Executor | None,
    progress: Progress | None,
    jobs: int,
    env: Environment | None = None,
) -> list[Outcome]:
    done = {} if force else current_outcomes(planned, out, env)
    n = len(planned)
    for i, item in enumerate((item for item in planned if item.name in done), 1):
        _announce(progress, i, n, done[item.name])
    todo = [item for item in planned if item.name not in done]
    serial = isinstance(executor or SerialExecutor(), SerialExecutor)
    if todo and jobs > 1 and len(planned) > 1 and serial:
        return _run_parallel(
            planned,
            out,
            force=force,
            executor=executor,
            progress=progress,
            jobs=jobs,
            env=env,
            done=done,
        )
    for i, item in enumerate(todo, len(done) + 1):
        if progress is not None:
            progress(f"[{i}/{n}] {item.name} ...")
        done[item.name] = run_experiment(
            item, out, force=force, executor=executor, progress=progress, env=env
        )
        _announce(progress, i, n, done[item.name])
    return [done[item.name] for item in planned]
