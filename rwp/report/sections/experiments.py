"""One experiment's page: header, figures, metrics, the continuous reference, its claims."""

from __future__ import annotations

from pathlib import Path

import pandas as pd

from rwp.report.document import Block, Fields, Heading, Paragraph, Table, slug
from rwp.report.formatting import format_value, frame_table
from rwp.report.results import Experiment, ReportInputError
from rwp.report.sections.claims import claims_for
from rwp.report.sections.common import (
    MAX_ROWS,
    METRICS_COLUMNS,
    SWEEP_COLUMNS,
    Inputs,
    capped,
    figure_image,
    flatten,
    missing_note,
)


def _metrics_columns(metrics: pd.DataFrame) -> list[str]:
    varying = [
        c
        for c in SWEEP_COLUMNS
        if c in metrics.columns and metrics[c].astype(str).nunique(dropna=False) > 1
    ]
    base = list(METRICS_COLUMNS)
    at = base.index("controller") + 1
    refs = [c for c in metrics.columns if c.startswith("ref_")]
    return base[:at] + varying + base[at:] + refs


def _header(exp: Experiment) -> list[Block]:
    items = [("experiment", exp.name), ("kind", exp.kind)]
    if exp.setup:
        items.append(("setup", exp.setup))
    if exp.reading:
        items.append(("reading", exp.reading))
    spec_file = exp.manifest.get("spec_file")
    if spec_file:
        items.append(("spec", str(spec_file)))
    blocks: list[Block] = [Heading(3, exp.title, "exp-" + slug(exp.name)), Fields(tuple(items))]
    for part in exp.description.split("\n\n"):
        if part.strip():
            blocks.append(Paragraph(" ".join(part.split())))
    return blocks


def _figures(exp: Experiment, root: Path, note: str = "") -> list[Block]:
    return [figure_image(exp, e, root, i, note) for i, e in enumerate(exp.figures())]


def _diverged_note(metrics: pd.DataFrame | None) -> str:
    """Caption note on the y-range of a simulation's figures (see
    :func:`rwp.report.figures.y_range`): diverged runs, counted from ``metrics.csv``."""
    if metrics is None or "diverged" not in metrics.columns or not len(metrics):
        return ""
    diverged = int(metrics["diverged"].astype(str).str.lower().isin(("true", "1")).sum())
    if not diverged or diverged == len(metrics):
        return ""
    return (
        f"{diverged} of {len(metrics)} runs diverged; the y-range is set by the runs that did "
        "not diverge, so the diverged ones leave the axes where they grow beyond it."
    )


def simulation_section(
    inputs: Inputs, exp: Experiment, metrics: pd.DataFrame | None = None
) -> list[Block]:
    """One simulation experiment: header, figures, metrics table, claims it decides
    (``metrics``: its metrics.csv, read here when not given)."""
    metrics = exp.metrics() if metrics is None else metrics
    blocks = _header(exp) + _figures(exp, inputs.results_root, _diverged_note(metrics))
    if metrics is None:
        blocks.append(missing_note(f"{exp.name}/metrics.csv"))
    else:
        runs = f"{len(metrics)} run" + ("" if len(metrics) == 1 else "s")
        caption = f"Metrics of {exp.name} ({runs}; settling band as in the spec)." + capped(
            metrics, f"{exp.name}/metrics.csv"
        )
        blocks.append(
            frame_table(metrics, _metrics_columns(metrics), caption=caption, max_rows=MAX_ROWS)
        )
    return blocks + claims_for(inputs, exp.name)


def analysis_section(inputs: Inputs, exp: Experiment) -> list[Block]:
    """One analysis: header, its tables and figures (with captions), summary, claims."""
    blocks = _header(exp)
    for i, entry in enumerate(exp.tables()):
        frame = exp.read_csv(entry["file"])
        if frame is None:
            raise ReportInputError(
                f"{exp.path / 'manifest.json'}: tables[{i}].file {entry['file']!r} not found"
            )
        where = f"{exp.name}/{entry['file']}"
        caption = (entry.get("caption") or where) + capped(frame, where)
        blocks.append(frame_table(frame, caption=caption, max_rows=MAX_ROWS))
    blocks += _figures(exp, inputs.results_root)
    summary = exp.read_json("summary.json")
    if summary:
        rows = tuple((k, format_value(v, k)) for k, v in flatten(summary))
        blocks.append(Table(("summary", "value"), rows, caption=f"{exp.name}/summary.json."))
    return blocks + claims_for(inputs, exp.name)
