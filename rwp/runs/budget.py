"""The budgets of a run, checked before anything is written: memory and samples.

An experiment (a simulation, or an analysis by the cost it declares: ``AnalysisDef.cost``)
that would need more memory than :func:`default_memory_budget` (or ``--memory-budget``), or
more simulated samples than :data:`SAMPLE_BUDGET` (or ``--sample-budget``), is refused
with one line naming its spec, before the first file of the run is written
(:func:`preflight`).
"""

from __future__ import annotations

import importlib
import math
import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

from rwp.runs import store
from rwp.runs.horizon import CAP_S
from rwp.runs.plan import Planned, RunError, Spec
from rwp.runs.provenance import display_path
from rwp.spec.schema import AnalysisSpec, SimulationSpec, sweep_values

#: Bytes of memory per kept trajectory sample (the frame, the simulated arrays and the CSV
#: text held at once), measured: see :func:`memory_estimate`.
BYTES_PER_TRAJECTORY_SAMPLE = 260
#: Bytes per run for its metrics row, its expanded parameters and its CSV text.
BYTES_PER_RUN = 4_000
#: Bytes an experiment needs besides (the interpreter, numpy, scipy, matplotlib, a chunk).
BASE_BYTES = 400 * 2**20
#: Bytes per sample of the continuous-time reference held at once (its dense solution, the
#: sampled reference signals and their comparison): one run of 10^6 samples with the
#: reference and trajectories peaked 0.21 GiB above the same run without it (about 225
#: bytes per sample); the estimate errs on the high side.
BYTES_PER_REFERENCE_SAMPLE = 320
#: Samples a batch of the simulation holds at once (``rwp.runs.simulation.SAMPLES_PER_CHUNK``,
#: repeated here so that the check imports no simulator).
SAMPLES_PER_BATCH = 4_000_000
#: Simulated samples an experiment may plan (the decided horizon over Ts, times the runs):
#: about ten minutes of compiled simulation on one core at the slowest measured rate, and
#: above every committed spec.
SAMPLE_BUDGET = 20_000_000_000


def default_memory_budget() -> int:
    """Bytes an experiment may plan to hold: half the machine's memory, at most 8 GiB."""
    try:
        total = os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES")
    except (ValueError, OSError, AttributeError):  # pragma: no cover - not POSIX
        total = 8 * 2**30
    return int(min(8 * 2**30, total // 2))


def analysis_cost(spec: Spec, path: Path | None = None) -> Any | None:
    """The declared cost (``rwp.analyses.Cost``) of an analysis spec from its validated
    config, or None for a simulation. ``path``: the spec file (some analyses count the
    experiments beside it). An analysis that declares none is refused (a bad registration).
    """
    if not isinstance(spec, AnalysisSpec):
        return None
    definition = importlib.import_module("rwp.analyses").get(spec.analysis)
    if definition.cost is None:
        raise RunError(f"analysis {spec.analysis!r} declares no cost; it cannot be budgeted")
    return definition.cost(spec.parsed_config(), Path(path) if path else Path("."))


def memory_estimate(spec: Spec, path: Path | None = None) -> int:
    """Bytes a simulation experiment needs at its peak, estimated before running it.

    :data:`BASE_BYTES`, plus :data:`BYTES_PER_RUN` per run, plus, where trajectories are kept,
    :data:`BYTES_PER_TRAJECTORY_SAMPLE` per sample of every run (the long-format frame, the
    simulated arrays and the CSV text are held at once; measured on this code: 10 runs of
    10^5 samples with trajectories peaked 222 MB above the same spec with 100 samples, about
    222 bytes per sample, so the estimate errs on the high side). Metrics-only runs hold one chunk
    of samples at a time (``rwp.runs.simulation.SAMPLES_PER_CHUNK``), within the base.
    An analysis counts the base plus the bytes it declares (:func:`analysis_cost`).
    """
    if not isinstance(spec, SimulationSpec):
        cost = analysis_cost(spec, path)
        return BASE_BYTES + (int(cost.bytes) if cost is not None else 0)
    runs = spec.n_runs()
    total = BASE_BYTES + BYTES_PER_RUN * runs
    samples = runs * spec.n_samples
    if spec.outputs.trajectories:
        total += BYTES_PER_TRAJECTORY_SAMPLE * samples
    if spec.reference.enabled:  # all of them where kept, else one batch at a time
        held = (
            samples
            if spec.outputs.trajectories
            else min(samples, max(SAMPLES_PER_BATCH, spec.n_samples))
        )
        total += BYTES_PER_REFERENCE_SAMPLE * held
    return total


def sample_estimate(spec: Spec, path: Path | None = None) -> int:
    """Samples a simulation experiment may simulate, at most: its runs times the decided
    horizon (``rwp.runs.horizon``: a run not decided within ``n_samples`` runs again to
    :data:`~rwp.runs.horizon.CAP_S` seconds) at its smallest sampling period. An analysis:
    the samples it declares (:func:`analysis_cost`)."""
    if not isinstance(spec, SimulationSpec):
        cost = analysis_cost(spec, path)
        return int(cost.samples) if cost is not None else 0
    periods = [spec.plant.Ts]
    if "Ts" in spec.sweep:
        periods += [float(v) for v in sweep_values(spec.sweep["Ts"]) if v is not None]
    per_run = max(spec.n_samples, math.ceil(CAP_S / min(periods) - 1e-9))
    return spec.n_runs() * per_run


def _gib(n: int) -> str:
    return f"{n / 2**30:.1f} GiB"


def preflight(
    planned: Sequence[Planned],
    out: Path,
    memory_budget: int | None = None,
    sample_budget: int | None = None,
) -> None:
    """Check, before anything is written, that every experiment can be written.

    ``out`` must be a folder (or not exist yet) on a writable file system, its cache folder
    rwp's own (:func:`rwp.runs.store.cache_problem`); no experiment may replace a folder rwp
    did not write (:func:`rwp.runs.store.replace_problem`), none may plan to need more than
    ``memory_budget`` bytes (:func:`memory_estimate`; default :func:`default_memory_budget`)
    nor to simulate more than ``sample_budget`` samples (:func:`sample_estimate`; default
    :data:`SAMPLE_BUDGET`).

    Raises
    ------
    RunError
        One line naming the folder or the spec.
    """
    if os.path.islink(out):
        raise RunError(f"{out}: the results folder (--out) is a symbolic link; name the folder")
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
    problem = store.cache_problem(out)
    if problem:
        raise RunError(problem)
    budget = default_memory_budget() if memory_budget is None else memory_budget
    samples = SAMPLE_BUDGET if sample_budget is None else sample_budget
    for item in planned:
        problem = store.replace_problem(out, item.name)
        if problem:
            raise RunError(problem)
        spec = item.spec
        cost = analysis_cost(spec, item.path)
        need = memory_estimate(spec, item.path)
        if need > budget and cost is not None:
            raise RunError(
                f"{display_path(item.path)}: config: analysis {spec.analysis!r} of "
                f"{cost.what} needs about {_gib(need)}, above the memory budget of "
                f"{_gib(budget)}; make its config smaller or raise the budget with "
                "--memory-budget GIB"
            )
        if need > budget:
            assert isinstance(spec, SimulationSpec)
            kept = " with trajectories" if spec.outputs.trajectories else ""
            kept += " and the reference" if spec.reference.enabled else ""
            raise RunError(
                f"{display_path(item.path)}: {spec.n_runs()} runs x {spec.n_samples} samples"
                f"{kept} need about {_gib(need)}, above the memory budget of "
                f"{_gib(budget)}; set outputs.trajectories: false, use fewer runs or samples, "
                "or raise the budget with --memory-budget GIB"
            )
        planned_samples = sample_estimate(spec, item.path)
        if planned_samples > samples and cost is not None:
            raise RunError(
                f"{display_path(item.path)}: config: analysis {spec.analysis!r} of "
                f"{cost.what} may simulate {planned_samples:.3g} samples, above the sample "
                f"budget of {samples:.3g}; make its config smaller or raise the budget with "
                "--sample-budget N"
            )
        if planned_samples > samples:
            assert isinstance(spec, SimulationSpec)
            raise RunError(
                f"{display_path(item.path)}: plant.Ts: {spec.n_runs()} runs decided on up to "
                f"{CAP_S:g} s may simulate {planned_samples:.3g} samples, above the sample "
                f"budget of {samples:.3g}; use a larger Ts or fewer runs, or raise the budget "
                "with --sample-budget N"
            )
