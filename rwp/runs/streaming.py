"""Write a simulation experiment's tables block by block, so memory stays flat in its runs.

The runs are expanded in blocks of :func:`rwp.runs.simulation.chunk_size` consecutive runs
(:func:`rwp.runs.expand.expand_blocks`); each block is cut into chunks per law and options
(:func:`rwp.runs.simulation.chunk_jobs`), simulated and measured as one batch
(:func:`rwp.runs.simulation.run_batch`, on the executor), and its rows are appended to
``metrics.csv`` and ``trajectories.parquet`` (``rwp.runs.tables``) before the next block is
kept. An experiment of at most one block is chunked and batched exactly as
:func:`rwp.runs.simulation.simulate_runs` does it in memory, so both give the same numbers;
a larger one is cut at block boundaries, the same for every executor.

Only the blocks in flight are held: one with the serial executor, a few per worker with Dask
(:meth:`rwp.runs.dask_cluster.DaskExecutor.imap`).
"""

from __future__ import annotations

import collections
import contextlib
from collections.abc import Callable, Iterable, Iterator
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rwp.runs.executors import Executor, SerialExecutor
from rwp.runs.expand import expand_blocks
from rwp.runs.simulation import (
    SIGNALS,
    ChunkResult,
    chunk_jobs,
    chunk_size,
    run_batch,
)
from rwp.runs.tables import MetricsWriter, TrajectoryWriter, metrics_columns
from rwp.spec.schema import SimulationSpec


def iter_map(executor: Executor, fn: Callable[[Any], Any], items: Iterable[Any]) -> Iterator[Any]:
    """``fn`` over ``items`` on ``executor``, results yielded in input order as they are ready.

    Uses the executor's ``imap`` where it has one (bounded look-ahead), runs in this process
    for the serial executor, and otherwise falls back to ``map`` (all results at once).
    """
    imap = getattr(executor, "imap", None)
    if imap is not None:
        yield from imap(fn, items)
    elif isinstance(executor, SerialExecutor):
        for item in items:
            yield fn(item)
    else:
        yield from executor.map(fn, list(items))


@dataclass(frozen=True)
class Streamed:
    """What :func:`write_simulation` wrote, and the time its parts took."""

    n_runs: int
    n_chunks: int
    seconds_simulate: float
    seconds_reference: float
    notes: tuple[str, ...] = ()


def block_frame(
    block: pd.DataFrame, results: list[ChunkResult], with_reference: bool
) -> pd.DataFrame:
    """The ``metrics.csv`` rows of one block of runs from its chunks' results (every column
    of :func:`rwp.runs.tables.metrics_columns` that the run table lacks is a measured one)."""
    metric_cols = [c for c in metrics_columns(with_reference) if c not in block.columns]
    start = int(block["run_id"].iloc[0])
    measured: dict[str, NDArray] = {}
    for result in results:
        rows = np.asarray(result.run_ids) - start
        for col in metric_cols:
            column = np.asarray(result.metrics[col])
            if col not in measured:
                measured[col] = np.empty(len(block), dtype=column.dtype)
            measured[col][rows] = column
    frame = block.copy()
    for col in metric_cols:
        frame[col] = measured[col]
    return frame[metrics_columns(with_reference)]


def _write_signals(writer: TrajectoryWriter, block: pd.DataFrame, results: list[ChunkResult]):
    """Append the samples of one block, in run order, to ``writer``."""
    first = results[0].signals
    assert first is not None
    n_samples = first[SIGNALS[0]].shape[1]
    start = int(block["run_id"].iloc[0])
    full = {name: np.empty((len(block), n_samples)) for name in writer.signals}
    for result in results:
        assert result.signals is not None
        rows = np.asarray(result.run_ids) - start
        for name in writer.signals:
            full[name][rows] = result.signals[name]
    writer.write(block["run_id"].to_numpy(), block["Ts"].to_numpy(dtype=float), full)


def write_simulation(
    spec: SimulationSpec,
    name: str,
    overrides: dict[str, Any],
    executor: Executor,
    *,
    with_reference: bool,
    metrics_path: Path,
    trajectories_path: Path | None,
    advance: Callable[[int], None] | None = None,
) -> Streamed:
    """Simulate every run of ``spec`` and write its tables block by block (module docs).

    ``trajectories_path`` None: no trajectories file (the spec keeps none); ``advance``:
    called with the number of runs of each block written (a progress bar).
    """
    size = chunk_size(spec.n_samples)
    n_blocks = -(-spec.n_runs() // size)
    notes: list[str] = []
    min_tasks = int(getattr(executor, "min_tasks", 0))
    if n_blocks < min_tasks:
        notes.append(
            f"{n_blocks} block(s) of at most {size} runs: fewer than the {min_tasks} tasks "
            f"worth distributing, so they ran serially in this process"
        )
        executor = SerialExecutor()
    pending: collections.deque[pd.DataFrame] = collections.deque()
    n_chunks = 0

    def batches() -> Iterator[list[Any]]:
        nonlocal n_chunks
        for block in expand_blocks(spec, name, overrides, size):
            jobs = chunk_jobs(spec, block, with_reference)
            n_chunks += len(jobs)
            pending.append(block)
            yield jobs

    n_runs, seconds_sim, seconds_ref = 0, 0.0, 0.0
    with contextlib.ExitStack() as stack:
        metrics = stack.enter_context(MetricsWriter(metrics_path, metrics_columns(with_reference)))
        signals = (
            stack.enter_context(TrajectoryWriter(trajectories_path, with_reference))
            if trajectories_path is not None
            else None
        )
        for results in iter_map(executor, run_batch, batches()):
            block = pending.popleft()
            metrics.write(block_frame(block, results, with_reference))
            if signals is not None:
                _write_signals(signals, block, results)
            n_runs += len(block)
            if advance is not None:
                advance(len(block))
            seconds_sim += sum(r.seconds_simulate for r in results)
            seconds_ref += sum(r.seconds_reference for r in results)
    return Streamed(n_runs, n_chunks, seconds_sim, seconds_ref, tuple(notes))
