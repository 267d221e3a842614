"""Run the expanded runs of a simulation spec: batched ``simulate`` calls, metrics, reference.

Runs of one law and option set go to :func:`rwp.sim.simulate` together, in chunks
(:func:`chunk_size` runs each); every chunk is a self-contained, picklable
:class:`ChunkJob`. Consecutive chunks are grouped into batches of at most
:data:`SAMPLES_PER_CHUNK` samples (:func:`batch_jobs`), the unit an executor
(``rwp.runs.executors``) maps, so the serial and the Dask executor give the same numbers.
Each chunk is measured by :func:`rwp.metrics.summarise` and, where the reference is on,
compared with the continuous-time reference by ``rwp.sim.reference.compare``: the reference of
all the runs of a batch, whatever their laws, is one integration
(``rwp.sim.reference.sampled_reference`` with ``combine_controls``), since its cost is almost
all per sample interval, not per run. Trajectories are kept only where the spec asks for
them, so a metrics-only sweep holds one batch of samples at a time.
"""

from __future__ import annotations

import time
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rwp import controllers, sim
from rwp.metrics import Band, summarise
from rwp.runs.executors import Executor, chunks
from rwp.runs.expand import groups
from rwp.runs.horizon import HORIZON_COLUMNS, decide
from rwp.runs.tables import (
    METRIC_COLUMNS,
    REFERENCE_COLUMNS,
    REFERENCE_TRAJECTORY_COLUMNS,
    TRAJECTORY_COLUMNS,
    metrics_columns,
)
from rwp.sim.batch import Trajectories
from rwp.spec.schema import SimulationSpec

#: Samples (runs x N) per chunk: bounds memory to a few tens of MB per chunk.
SAMPLES_PER_CHUNK = 4_000_000
SIGNALS = ("x1", "x2", "u", "wheel_speed")


def chunk_size(n_samples: int) -> int:
    """Runs per chunk for runs of ``n_samples`` samples."""
    return max(1, SAMPLES_PER_CHUNK // int(n_samples))


@dataclass(frozen=True)
class ChunkJob:
    """Everything one batched simulation needs; arrays are per run, shape ``(runs,)``."""

    run_ids: NDArray
    law: str
    options: dict[str, str]
    x0: NDArray
    params: dict[str, NDArray]
    plant: dict[str, NDArray]
    u_bound: NDArray
    n_samples: int
    band_kind: str
    band_value: NDArray
    x2_band: tuple[str, float]
    keep_trajectories: bool
    reference: tuple[float, float] | None


@dataclass(frozen=True)
class ChunkResult:
    """Metrics (and, if kept, signals) of the runs of one :class:`ChunkJob`."""

    run_ids: NDArray
    metrics: dict[str, NDArray]
    signals: dict[str, NDArray] | None
    seconds_simulate: float
    seconds_reference: float


def _take(traj: Trajectories, idx: NDArray) -> Trajectories:
    return Trajectories(
        x1=traj.x1[idx],
        x2=traj.x2[idx],
        u=traj.u[idx],
        wheel_speed=traj.wheel_speed[idx],
        Ts=traj.Ts[idx],
        u_bound=traj.u_bound[idx],
        diverged=traj.diverged[idx],
        diverged_at=traj.diverged_at[idx],
    )


def _per_band(
    job: ChunkJob, fn: Callable[[NDArray, Band], dict[str, NDArray]]
) -> dict[str, NDArray]:
    """Call ``fn(indices, band)`` once per distinct band value; scatter into full columns."""
    out: dict[str, NDArray] = {}
    n = len(job.run_ids)
    for value in np.unique(job.band_value):
        idx = np.flatnonzero(job.band_value == value)
        for key, column in fn(idx, Band(job.band_kind, float(value))).items():
            column = np.asarray(column)
            if key not in out:
                out[key] = np.empty(n, dtype=column.dtype)
            out[key][idx] = column
    return out


def _simulate_chunk(job: ChunkJob) -> tuple[Trajectories | None, dict[str, NDArray], float]:
    """The discrete runs of one chunk, their metrics and the seconds they took.

    Compiled where numba is installed (``rwp.sim.simulate``, backend ``auto``); a chunk that
    keeps no trajectories and has no reference gets its metrics streamed, for every band
    value of the chunk from one simulation, and no trajectories (``None``).
    """
    start = time.perf_counter()
    kw: dict[str, Any] = dict(
        params=job.params, options=job.options, plant=job.plant, u_bound=job.u_bound
    )
    x2_band = Band(*job.x2_band)
    traj = None
    if not job.keep_trajectories and job.reference is None:
        values = np.unique(job.band_value)
        bands = [Band(job.band_kind, float(v)) for v in values]
        per_band = sim.simulate(job.law, job.x0, job.n_samples, output="metrics",
                                bands=bands, x2_band=x2_band, **kw)  # fmt: skip
        metrics = {}
        for key in per_band[0]:
            metrics[key] = np.empty(len(job.run_ids), dtype=per_band[0][key].dtype)
            for value, cols in zip(values, per_band, strict=True):
                idx = job.band_value == value
                metrics[key][idx] = cols[key][idx]
    else:
        traj = sim.simulate(job.law, job.x0, job.n_samples, **kw)
        metrics = _per_band(job, lambda idx, band: summarise(_take(traj, idx), band, x2_band))
    # runs not decided within N: run again to the cap (rwp.runs.horizon), metrics only
    metrics.update(
        decide(job.law, job.x0, job.n_samples, job.params, job.options, job.plant, job.u_bound,
               job.band_kind, job.band_value, metrics)
    )  # fmt: skip
    return traj, metrics, time.perf_counter() - start


def batch_reference(jobs: list[ChunkJob]) -> list[Trajectories]:
    """The continuous-time reference of every run of ``jobs``, as one integration.

    Each chunk's law (parameters and options resolved as in ``rwp.sim.simulate``)
    drives its own runs through ``rwp.sim.reference.combine_controls``; the tolerances are the
    first chunk's (one spec: the same for all). Returns one ``Trajectories`` per chunk.
    """
    from rwp.sim import reference
    from rwp.sim.batch import plant_batch

    sizes = [len(job.run_ids) for job in jobs]
    controls = []
    for job, m in zip(jobs, sizes, strict=True):
        pl = plant_batch(job.plant, m)
        model = {k: pl[k] for k in ("a", "b", "Ts")}
        controls.append(
            reference.make_control(job.law, m, params=job.params, options=job.options, model=model)
        )
    n = sum(sizes)
    plant = plant_batch({k: np.concatenate([j.plant[k] for j in jobs]) for k in jobs[0].plant}, n)
    bound = np.concatenate(
        [
            np.broadcast_to(np.asarray(j.u_bound, float), (m,))
            for j, m in zip(jobs, sizes, strict=True)
        ]
    )
    assert jobs[0].reference is not None
    rtol, atol = jobs[0].reference
    ref = reference.sampled_reference(
        reference.combine_controls(controls, np.repeat(np.arange(len(jobs)), sizes)),
        np.concatenate([job.x0 for job in jobs]),
        jobs[0].n_samples,
        plant,
        bound,
        np.zeros(n),
        rtol=rtol,
        atol=atol,
    )
    edges = np.cumsum([0, *sizes])
    return [_take(ref, np.arange(edges[i], edges[i + 1])) for i in range(len(jobs))]


def _compare(job: ChunkJob, traj: Trajectories, ref: Trajectories) -> dict[str, NDArray]:
    """The ``ref_*`` columns of one chunk (``rwp.sim.reference.compare`` per band value)."""
    from rwp.sim import reference

    x2_band = Band(*job.x2_band)
    compared = _per_band(
        job,
        lambda idx, band: reference.compare(_take(traj, idx), _take(ref, idx), band, x2_band),
    )
    return {k: compared[k] for k in REFERENCE_COLUMNS}


def run_batch(jobs: list[ChunkJob]) -> list[ChunkResult]:
    """Simulate and measure each chunk of ``jobs``; compare all with one reference run.

    The reference time of the batch is shared among its chunks in proportion to their runs.
    """
    simulated = [_simulate_chunk(job) for job in jobs]
    refs: list[Trajectories | None] = [None] * len(jobs)
    wanted = [i for i, job in enumerate(jobs) if job.reference is not None]
    seconds_per_run = 0.0
    if wanted:
        start = time.perf_counter()
        for i, made in zip(wanted, batch_reference([jobs[i] for i in wanted]), strict=True):
            refs[i] = made
        seconds_per_run = (time.perf_counter() - start) / sum(len(jobs[i].run_ids) for i in wanted)
    results = []
    for job, (traj, metrics, seconds_sim), ref in zip(jobs, simulated, refs, strict=True):
        assert traj is not None or not (job.keep_trajectories or ref is not None)
        signals = {s: getattr(traj, s) for s in SIGNALS} if job.keep_trajectories else None
        seconds_ref = 0.0
        if ref is not None:
            assert traj is not None
            metrics.update(_compare(job, traj, ref))
            if signals is not None:
                signals.update({f"{s}_ref": getattr(ref, s) for s in SIGNALS})
            seconds_ref = seconds_per_run * len(job.run_ids)
        results.append(ChunkResult(job.run_ids, metrics, signals, seconds_sim, seconds_ref))
    return results


def run_chunk(job: ChunkJob) -> ChunkResult:
    """Simulate, measure and (optionally) compare with the reference one chunk of runs."""
    return run_batch([job])[0]


def batch_jobs(jobs: list[ChunkJob]) -> list[list[ChunkJob]]:
    """Consecutive chunks grouped into batches of at most :data:`SAMPLES_PER_CHUNK` samples
    (a chunk larger than that is a batch of its own)."""
    batches: list[list[ChunkJob]] = []
    total = 0
    for job in jobs:
        size = len(job.run_ids) * job.n_samples
        if batches and total + size <= SAMPLES_PER_CHUNK:
            batches[-1].append(job)
            total += size
        else:
            batches.append([job])
            total = size
    return batches


def chunk_jobs(spec: SimulationSpec, runs: pd.DataFrame, with_reference: bool) -> list[ChunkJob]:
    """The jobs of a run table: per (law, options) group, chunks of :func:`chunk_size`."""
    jobs = []
    size = chunk_size(spec.n_samples)
    for law, options, idx in groups(runs):
        names = list(controllers.get(law).defaults)
        for part in chunks(len(idx), size):
            sel = runs.iloc[idx[part]]
            jobs.append(
                ChunkJob(
                    run_ids=sel["run_id"].to_numpy(),
                    law=law,
                    options=options,
                    x0=sel[["x1_0_rad", "x2_0"]].to_numpy(dtype=float),
                    params={p: sel[p].to_numpy(dtype=float) for p in names},
                    plant={k: sel[k].to_numpy(dtype=float) for k in ("a", "b", "c", "Ts")},
                    u_bound=sel["u_bound"].to_numpy(dtype=float),
                    n_samples=spec.n_samples,
                    band_kind=spec.metrics.band.kind,
                    band_value=sel["band_value"].to_numpy(dtype=float),
                    x2_band=(spec.metrics.x2_band.kind, spec.metrics.x2_band.value),
                    keep_trajectories=spec.outputs.trajectories,
                    reference=(spec.reference.rtol, spec.reference.atol)
                    if with_reference
                    else None,
                )
            )
    return jobs


@dataclass(frozen=True)
class SimulationOutput:
    """The tables of a simulation experiment and the time its parts took."""

    metrics: pd.DataFrame
    trajectories: pd.DataFrame | None
    seconds_simulate: float
    seconds_reference: float
    n_chunks: int


def _trajectory_frame(
    runs: pd.DataFrame, results: list[ChunkResult], n_samples: int, with_reference: bool
) -> pd.DataFrame:
    n = len(runs)
    names = list(SIGNALS) + ([f"{s}_ref" for s in SIGNALS] if with_reference else [])
    full = {name: np.empty((n, n_samples)) for name in names}
    for result in results:
        assert result.signals is not None
        for name in names:
            full[name][result.run_ids] = result.signals[name]
    k = np.arange(n_samples)
    Ts = runs["Ts"].to_numpy(dtype=float)
    columns: dict[str, NDArray] = {
        "run_id": np.repeat(runs["run_id"].to_numpy(), n_samples),
        "k": np.tile(k, n),
        "t": (k[None, :] * Ts[:, None]).ravel(),
    }
    for name in names:
        columns[name] = full[name].ravel()
    order = [*TRAJECTORY_COLUMNS, *(REFERENCE_TRAJECTORY_COLUMNS if with_reference else ())]
    return pd.DataFrame(columns)[order]


def simulate_runs(
    spec: SimulationSpec,
    runs: pd.DataFrame,
    executor: Executor,
    *,
    with_reference: bool,
    progress: Callable[[str], None] | None = None,
) -> SimulationOutput:
    """Simulate every run of ``runs`` (from :func:`rwp.runs.expand.expand`).

    Returns the ``metrics.csv`` frame (columns of :func:`rwp.runs.tables.metrics_columns`)
    and, if the spec keeps them, the long-format trajectories frame.
    """
    jobs = chunk_jobs(spec, runs, with_reference)
    start = time.perf_counter()
    results = [r for batch in executor.map(run_batch, batch_jobs(jobs)) for r in batch]
    seconds = time.perf_counter() - start
    if progress is not None and seconds > 1.0:
        progress(f"    {len(runs)} runs in {len(jobs)} chunk(s): {seconds:.1f} s")
    metric_cols = [*METRIC_COLUMNS, *HORIZON_COLUMNS]
    metric_cols += list(REFERENCE_COLUMNS) if with_reference else []
    measured: dict[str, NDArray] = {}
    for result in results:
        for col in metric_cols:
            column = np.asarray(result.metrics[col])
            if col not in measured:
                measured[col] = np.empty(len(runs), dtype=column.dtype)
            measured[col][result.run_ids] = column
    metrics = runs.copy()
    for col in metric_cols:
        metrics[col] = measured[col]
    metrics = metrics[metrics_columns(with_reference)]
    trajectories = (
        _trajectory_frame(runs, results, spec.n_samples, with_reference)
        if spec.outputs.trajectories
        else None
    )
    return SimulationOutput(
        metrics=metrics,
        trajectories=trajectories,
        seconds_simulate=sum(r.seconds_simulate for r in results),
        seconds_reference=sum(r.seconds_reference for r in results),
        n_chunks=len(jobs),
    )
