"""Exploring a spec in memory: re-run it with changes, tabulate its metrics compactly.

The notebooks' helpers, and the compact metrics table ``rwp run`` prints when it finishes.
A re-run goes through the runner's own steps (:func:`rwp.runs.expand.expand`,
:func:`rwp.runs.simulation.simulate_runs`, :func:`rwp.report.figures.experiment_figures`)
and writes nothing.
"""

from __future__ import annotations

import time
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from rwp.runs.tables import RUN_SETUP_COLUMNS

#: Columns of ``metrics.csv`` that say what a run was (shown only where they vary).
RUN_COLUMNS = (
    "q21",
    "q22",
    "k1",
    "k2",
    "scaling",
    "f_variant",
    *RUN_SETUP_COLUMNS,
    "band_value",
)
#: The measured columns of the compact table (settling, overshoot, fell).
MEASURED_COLUMNS = ("settling_time_s", "overshoot_pct", "fell")
#: Columns of ``metrics.csv`` the notebooks show after each re-run.
SHOWN = (
    "controller",
    "q21",
    "scaling",
    "x1_0_deg",
    "u_bound",
    "holding_limit_deg",
    "settling_time_s",
    "overshoot_pct",
    "frac_at_bound",
    "final_abs_x1",
    "fell",
    "diverged",
)


def metrics_table(metrics: pd.DataFrame) -> pd.DataFrame:
    """A compact view of a metrics table: the controller, the run columns that vary across
    rows, then settling time (s), overshoot (%) and whether the bar fell."""
    varying = [
        c
        for c in RUN_COLUMNS
        if c in metrics.columns and metrics[c].astype(str).nunique(dropna=False) > 1
    ]
    head = ["controller"] if "controller" in metrics.columns else []
    columns = head + varying + [c for c in MEASURED_COLUMNS if c in metrics.columns]
    return metrics[columns].reset_index(drop=True)


def format_table(table: pd.DataFrame, max_rows: int = 20) -> str:
    """Plain-text table (numbers with 4 significant digits), at most ``max_rows`` rows."""
    shown = table.head(max_rows)

    def cell(value: Any) -> str:
        if isinstance(value, bool | np.bool_):
            return str(bool(value))
        if isinstance(value, float | np.floating):
            return "" if np.isnan(value) else f"{float(value):.4g}"
        return str(value)

    rows = [list(shown.columns)] + [[cell(v) for v in row] for row in shown.to_numpy()]
    widths = [max(len(r[i]) for r in rows) for i in range(len(rows[0]))] if rows[0] else []
    lines = ["  ".join(text.rjust(w) for text, w in zip(r, widths, strict=True)) for r in rows]
    if len(table) > max_rows:
        lines.append(f"... {len(table) - max_rows} more row(s)")
    return "\n".join(lines)


def describe(changes: Mapping[str, Any]) -> str:
    """The changes of a re-run in one short line."""
    if not changes:
        return "(as in the spec)"
    parts = []
    for key, value in changes.items():
        if np.ndim(value) == 1:
            parts.append(f"{key}=[{len(value)} values, {min(value):g}..{max(value):g}]")
        elif isinstance(value, int | float) and not isinstance(value, bool):
            parts.append(f"{key}={value:g}")
        else:
            parts.append(f"{key}={value}")
    return "{" + ", ".join(parts) + "}"


@dataclass(frozen=True)
class Rerun:
    """An in-memory re-run: its metrics, figures and timings (seconds)."""

    name: str
    changes: dict[str, Any]
    metrics: pd.DataFrame = field(repr=False)
    figures: dict[str, Any] = field(repr=False)
    n_runs: int
    seconds_simulate: float
    seconds_figures: float

    def timing(self) -> str:
        total = self.seconds_simulate + self.seconds_figures
        return (
            f"{self.name} {describe(self.changes)}: {self.n_runs} runs; simulate + metrics "
            f"{self.seconds_simulate:.3f} s, figures {self.seconds_figures:.3f} s, "
            f"total {total:.3f} s"
        )


def changed_spec(spec: Any, changes: Mapping[str, Any]) -> tuple[Any, dict[str, Any]]:
    """``(spec, overrides)``: a change to a key the spec sweeps replaces that sweep's values
    in a validated copy of the spec; any other change is an override for ``expand``."""
    from rwp.spec.schema import SimulationSpec

    swept = {k: np.atleast_1d(x).tolist() for k, x in changes.items() if k in spec.sweep}
    overrides = {k: v for k, v in changes.items() if k not in spec.sweep}
    if swept:
        copy = spec.model_copy(update={"sweep": {**spec.sweep, **swept}})
        spec = SimulationSpec.model_validate(copy.model_dump())
    return spec, overrides


def rerun(name: str, spec: Any, *, with_reference: bool = False, **changes: Any) -> Rerun:
    """Re-run a simulation spec in memory with ``changes`` (see :func:`changed_spec`).

    Parameters
    ----------
    name : str
        The experiment's name (the ``experiment`` column).
    spec : SimulationSpec
        A loaded spec (:func:`rwp.spec.load.load_spec`).
    with_reference : bool
        Also run the continuous-time reference.
    **changes
        Keys of the sweep/override vocabulary (``x1_0``, ``u_bound``, ``q21``, ...).
    """
    from rwp.report.figures import experiment_figures
    from rwp.runs.executors import SerialExecutor
    from rwp.runs.expand import expand
    from rwp.runs.simulation import simulate_runs

    start = time.perf_counter()
    spec, overrides = changed_spec(spec, changes)
    runs = expand(spec, name, overrides)
    output = simulate_runs(spec, runs, SerialExecutor(), with_reference=with_reference)
    simulated = time.perf_counter()
    traj = output.trajectories
    if traj is None:
        traj = pd.DataFrame(columns=["run_id", "k", "t"])
    figures = experiment_figures(spec, output.metrics, traj)
    done = time.perf_counter()
    return Rerun(
        name, dict(changes), output.metrics, figures, len(runs), simulated - start, done - simulated
    )


def read_metrics(folder: Path | str) -> pd.DataFrame | None:
    """The metrics table an experiment folder holds (``metrics.csv``), or None."""
    from rwp.runs.store import result_exists, result_frame  # the results folder's door

    path = Path(folder) / "metrics.csv"
    return result_frame(path) if result_exists(path) else None


def largest_differences(
    metrics: pd.DataFrame,
    folder: Path | str,
    columns: Sequence[str] = ("settling_time_s", "overshoot_pct", "final_abs_x1"),
) -> dict[str, float] | None:
    """Largest relative difference, per column, between an in-memory run and the metrics
    an experiment folder holds (equal infinities count as equal); None where it has none."""
    written = read_metrics(folder)
    if written is None:
        return None
    out = {}
    for column in columns:
        a = written[column].to_numpy(dtype=float)
        b = metrics[column].to_numpy(dtype=float)
        if a.shape != b.shape:
            out[column] = float("inf")
            continue
        with np.errstate(invalid="ignore"):
            diff = np.where(a == b, 0.0, np.abs(a - b) / np.maximum(np.abs(a), 1e-300))
        out[column] = float(np.max(diff)) if diff.size else 0.0
    return out
