"""Analysis registry: analyses beyond a plain simulation sweep, each driven by a spec.

An analysis spec (``kind: analysis``) names a registered analysis and gives its ``config``,
which the analysis validates with its own pydantic model (unknown keys refused). The
analysis returns plain data (:class:`AnalysisOutput`); the runner writes it atomically.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import pandas as pd
from pydantic import BaseModel

from rwp.registry import Registry
from rwp.runs.executors import Executor, SerialExecutor
from rwp.runs.progress import BarFactory, no_progress


@dataclass(frozen=True)
class AnalysisOutput:
    """What an analysis produces: tables (CSV), figures (PNG+SVG), a JSON summary, captions."""

    tables: dict[str, pd.DataFrame] = field(default_factory=dict)
    figures: dict[str, Any] = field(default_factory=dict)
    summary: dict[str, Any] = field(default_factory=dict)
    captions: dict[str, str] = field(default_factory=dict)
    #: Further JSON files beside summary.json, ``{stem: data}`` (written as ``stem.json``).
    documents: dict[str, dict[str, Any]] = field(default_factory=dict)


@dataclass(frozen=True)
class AnalysisContext:
    """Where an analysis runs: the results root (to read other experiments), its spec file,
    the executor for chunked batch work, and ``jobs``, the executor for independent long
    jobs (seconds each, such as IPOPT solves: the runner gives a pool of local processes,
    ``rwp.runs.executors.ProcessExecutor``); ``progress(total, label)`` gives
    ``advance(n)`` for a long step's progress bar (``rwp.runs.progress``; a no-op by
    default). Both executors return results in input order, as a serial run would."""

    results_root: Path
    spec_path: Path
    executor: Executor = field(default_factory=SerialExecutor)
    progress: BarFactory = no_progress
    jobs: Executor = field(default_factory=SerialExecutor)


@dataclass(frozen=True)
class Cost:
    """What one run of an analysis plans to use, declared before it runs and held to the
    run's budgets like a simulation's (``rwp.runs.budget``): ``samples``, the simulated
    samples (runs x samples of every simulation it makes, the one-step evaluations of a
    grid counted as one sample each), and ``bytes``, the memory it holds at its peak beyond
    the interpreter's base; ``what``, a short text of what was counted (for the refusal)."""

    samples: int = 0
    bytes: int = 0
    what: str = ""


#: An analysis's cost from its validated config and its spec file (``Cost``).
CostFn = Callable[[Any, Path], Cost]

#: Bytes per simulated sample an analysis holds where it keeps trajectories of a chunk of
#: runs (x1, x2, u, wheel speed and the classification's temporaries, float64).
BYTES_PER_HELD_SAMPLE = 64
#: Bytes per run of an analysis's result rows (metrics, labels and codes, as a frame).
BYTES_PER_RESULT_ROW = 400


@dataclass(frozen=True)
class AnalysisDef:
    """A registered analysis: its name, config model and run function."""

    name: str
    config_model: type[BaseModel]
    run: Callable[[Any, AnalysisContext], AnalysisOutput]
    description: str = ""
    #: Files the analysis reads besides its spec, relative to the spec's folder (for
    #: example ``claims.yaml``); their hashes enter the result cache key.
    input_files: tuple[str, ...] = ()
    #: Typical seconds of a run on a quiet 2-core machine; orders the runner's queue (the
    #: longest chain first) where this results folder has no earlier run. Scheduling only.
    typical_s: float | None = None
    #: Its planned samples and memory from its config (:class:`Cost`), checked against the
    #: budgets before anything runs; every registered analysis declares one.
    cost: CostFn | None = None


_REGISTRY: Registry[AnalysisDef] = Registry("analysis")
#: Add an analysis (at module import); refuses duplicate names.
register = _REGISTRY.add
#: Look an analysis up by name, listing the known names on failure.
get = _REGISTRY.look_up
#: Sorted names of all registered analyses.
names = _REGISTRY.names
