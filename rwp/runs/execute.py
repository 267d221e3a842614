"""Stage 2 of a run, execute: one planned experiment -> its files, staged and swapped in.

:func:`run_experiment` keeps an experiment whose results are current (``rwp.runs.cache``)
unless forced; otherwise it builds the whole folder in a staging area and swaps it in
(``rwp.runs.store``): ``metrics.csv`` and ``trajectories.parquet`` (a simulation, written
block by block by ``rwp.runs.streaming``) or the analysis's tables and ``summary.json``, the
figures (PNG; SVG where the spec asks), ``manifest.json``, ``provenance.json`` and
``run.log`` (the only file with wall-clock times).
"""

from __future__ import annotations

import dataclasses
import datetime
import importlib
import importlib.util
import time
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from rwp import style
from rwp.folder import Folder
from rwp.runs import store
from rwp.runs.cache import cache_status
from rwp.runs.executors import Executor, ProcessExecutor, SerialExecutor, usable_cores
from rwp.runs.plan import Planned, RunError, Spec, expected_provenance
from rwp.runs.progress import BarFactory, no_progress
from rwp.runs.provenance import Environment, display_path
from rwp.spec.schema import AnalysisSpec, SimulationSpec

Progress = Callable[[str], None]

#: File names an analysis may not use for its tables and figures.
RESERVED = frozenset({"manifest", "provenance", "summary", "run", "metrics", "trajectories"})
#: Simulations with more runs than this keep their tables but draw no figures (they would
#: need every trajectory in memory, and a figure of more curves is unreadable).
FIGURE_MAX_RUNS = 2000


@dataclass(frozen=True)
class Outcome:
    """What happened to one experiment."""

    name: str
    status: str  # "ran" or "cached"
    folder: Path
    seconds: float
    n_runs: int = 0
    notes: tuple[str, ...] = field(default_factory=tuple)


# ----------------------------------------------------------------------------- outputs


def optional_module(name: str) -> Any | None:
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
    """Write each figure as ``<key>.png`` (and ``<key>.svg``, ``<key>.pdf`` where in
    ``formats``) by the report's one figure-writing policy
    (``rwp.report.figures.figure_files``)."""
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
        entry.update({fmt: f"{key}.{fmt}" for fmt in formats if fmt != "png"})
        entries.append({**entry, "caption": captions[key]})
    return entries


#: Rows of an analysis table written per block; a table of more rows is written block by
#: block with a progress bar (a search's samples: minutes of formatting at 1e6 rows).
TABLE_BLOCK_ROWS = 50_000


def write_table(staging: store.Staging, relative: str, frame: Any, bars: BarFactory) -> None:
    """Write ``frame`` as deterministic CSV (``rwp.runs.tables.csv_text``) into the staging
    folder; beyond :data:`TABLE_BLOCK_ROWS` rows block by block, through ``bars``
    (``"writing <file>"``). The bytes do not depend on the blocks: each value is
    formatted on its own."""
    from rwp.runs.tables import csv_text

    n = len(frame)
    if n <= TABLE_BLOCK_ROWS:
        staging.write_text(relative, csv_text(frame))
        return
    with staging.folder.open_write(relative) as handle:  # streamed through the door
        with bars(n, f"writing {relative}") as advance:
            for start in range(0, n, TABLE_BLOCK_ROWS):
                block = frame.iloc[start : start + TABLE_BLOCK_ROWS]
                handle.write(csv_text(block, header=start == 0).encode("utf-8"))
                advance(len(block))


def _figure_formats(spec: Spec) -> tuple[str, ...]:
    """PNG, and SVG and PDF where the spec asks for them (``outputs.formats``, or the
    older ``outputs.svg``; the command line's ``--formats`` is applied to the spec)."""
    return spec.outputs.figure_formats()


def _check_key(key: str, what: str) -> None:
    if not key or key in RESERVED or not key.replace("_", "").replace("-", "").isalnum():
        raise RunError(
            f"{what} name {key!r} is not allowed (a plain file stem, not one of {sorted(RESERVED)})"
        )


def _manifest(
    item: Planned, tables: list[dict[str, str]], figures: list[dict[str, str]]
) -> dict[str, Any]:
    spec = item.spec
    sim = spec if isinstance(spec, SimulationSpec) else None
    return {
        "name": item.name,
        "title": spec.title,
        "kind": spec.kind,
        "setup": sim.setup if sim is not None else None,
        "reading": sim.reading if sim is not None else None,
        "description": spec.description,
        "spec_file": display_path(item.path),
        "figure_kind": sim.figure.kind if sim is not None and sim.figure.kind != "none" else None,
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


def _labelled(bars: BarFactory, name: str) -> BarFactory:
    """``bars`` with every label prefixed by the experiment's name."""
    return lambda total, label: bars(total, f"{name}: {label}")


def _run_simulation(
    item: Planned,
    staging: store.Staging,
    executor: Executor,
    overrides: dict[str, Any],
    log: list[str],
    progress: Progress | None,
    manifest: dict[str, Any],
    bars: BarFactory = no_progress,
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
    with bars(spec.n_runs(), f"{item.name}: runs simulated") as advance:
        result = write_simulation(
            spec,
            item.name,
            overrides,
            executor,
            with_reference=with_reference,
            metrics_path=staging.path(tables.METRICS_FILE),
            trajectories_path=staging.path(traj_file) if traj_file else None,
            advance=advance,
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
    module = optional_module("rwp.report.figures")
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
    bars: BarFactory = no_progress,
) -> None:
    from rwp.analyses import AnalysisContext, AnalysisOutput, get
    from rwp.runs.tables import json_text

    spec = item.spec
    assert isinstance(spec, AnalysisSpec)
    config = spec.parsed_config()
    jobs = ProcessExecutor(usable_cores()) if isinstance(executor, SerialExecutor) else executor
    context = AnalysisContext(results_root=out, spec_path=item.path, executor=executor, jobs=jobs)
    if hasattr(context, "progress"):
        context = dataclasses.replace(context, progress=_labelled(bars, item.name))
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
        write_table(staging, f"{key}.csv", output.tables[key], _labelled(bars, item.name))
        tables.append({"file": f"{key}.csv", "caption": output.captions.get(key, key)})
    try:
        summary = json_text(output.summary)
    except (TypeError, ValueError) as exc:
        raise RunError(f"analysis {spec.analysis!r}: summary: {exc}") from None
    staging.write_text("summary.json", summary)
    for key in sorted(output.documents):
        _check_key(key, "document")
        staging.write_text(f"{key}.json", json_text(output.documents[key]))
    captions = {k: output.captions.get(k, k) for k in output.figures}
    figures = save_figures(staging, output.figures, captions, _figure_formats(spec))
    manifest.update(_manifest(item, tables, figures))


def run_experiment(
    item: Planned,
    out: Path | str,
    *,
    force: bool = False,
    executor: Executor | None = None,
    progress: Progress | None = None,
    env: Environment | None = None,
    bars: BarFactory = no_progress,
) -> Outcome:
    """Run one planned experiment into ``<out>/<name>/`` (or keep it if current);
    ``env``: the run's :class:`~rwp.runs.provenance.Environment` (taken here if not given);
    ``bars``: the progress bars of its long steps (:mod:`rwp.runs.progress`)."""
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
        return _write_experiment(item, out, executor, progress, overrides, provenance, stale, bars)
    except OSError as exc:
        raise write_error(folder, exc) from None


def write_error(where: Path, exc: OSError) -> RunError:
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
    bars: BarFactory = no_progress,
) -> Outcome:
    """Build ``<out>/<name>/`` in a staging folder and swap it in (see :func:`run_experiment`)."""
    from rwp.runs.tables import json_text

    start = time.perf_counter()
    spec = item.spec
    folder = out / item.name
    Folder(out).mkdir("")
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
            n_runs = _run_simulation(
                item, staging, executor, overrides, log, progress, manifest, bars
            )
        else:
            _run_analysis(item, out, staging, executor, log, manifest, bars)
        staging.write_text("provenance.json", json_text(provenance))
        manifest["files"] = staging.digests()
        staging.write_text("manifest.json", json_text(manifest))
        seconds = time.perf_counter() - start
        log.append(f"total: {seconds:.3f} s")
        staging.write_text("run.log", "\n".join(log) + "\n")
        staging.commit()
    notes = tuple(line.removeprefix("note: ") for line in log if line.startswith("note: "))
    return Outcome(item.name, "ran", folder, seconds, n_runs, notes)


def announce(progress: Progress | None, i: int, n: int, outcome: Outcome) -> None:
    if progress is None:
        return
    detail = f"{outcome.n_runs} runs, " if outcome.n_runs else ""
    progress(f"[{i}/{n}] {outcome.name}: {outcome.status} ({detail}{outcome.seconds:.2f} s)")
    for note in outcome.notes:
        progress(f"    note: {note}")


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
