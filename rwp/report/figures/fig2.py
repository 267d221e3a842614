"""Fig. 2's question across setups: what does q21 do to the IOC law's response (Section
4.1: faster settling as q21 grows, no overshoot below 30e6, overshoot above it, the angular
speed x2 settling after at least 500 ms)?

Three panels against q21, one line per setup (told apart by colour, marker and line
style): (a) the settling time of x1, (b) its
overshoot, (c) the settling time of x2, all from each setup's ``metrics.csv``. A run that
does not settle within the horizon is drawn hollow in a band of its own above the times.
The traces themselves are each experiment's own Fig. 2 figure.
"""

from __future__ import annotations

import textwrap
from collections.abc import Collection
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rwp.report.figures.base import Comparison, horizon_ms, rebuild_sentence
from rwp.report.figures.curves import Q21_UNIT, as_bool, setup_style, sweep_column
from rwp.report.figures.fig3 import setup_name
from rwp.report.figures.panels import figure_title
from rwp.report.figures.published import PUBLISHED_STYLE, PublishedTime, published_times
from rwp.report.results import Experiment, load_experiments
from rwp.style import MAX_WIDTH_INCHES, TEXT_PT

KEY = "fig2_comparison"
#: The figure's short name (the report's alt text).
ALT = "Fig. 2 across setups"
#: Panels: metrics column, panel title, y label, whether it is a time (ms, with a band for
#: runs that do not settle).
PANELS = (
    ("settling_time_s", "(a) settling time of x₁", "settling time [ms]", True),
    ("overshoot_pct", "(b) overshoot of x₁", "overshoot [%]", False),
    ("x2_settling_time_s", "(c) settling time of x₂", "settling time [ms]", True),
)
#: Figure height in inches without the legend, and per legend row.
HEIGHT, LEGEND_ROW = 3.4, 0.42
#: Height of the band of runs that do not settle, as a fraction of the horizon.
NEVER_BAND = 0.3


def _sweep(metrics: pd.DataFrame) -> pd.DataFrame:
    """The IOC runs of a q21 sweep, by q21."""
    if "law" in metrics.columns:
        metrics = metrics[metrics["law"].astype(str).isin(("ioc", "ioc_general"))]
    return metrics.sort_values("q21", kind="stable")


def _panel(
    ax: Axes,
    rows: list[tuple[Experiment, pd.DataFrame]],
    column: str,
    is_time: bool,
    horizon: float,
    published: list[PublishedTime],
) -> None:
    """One panel; runs that do not settle in the grey band above ``horizon``, each setup
    at a height of its own there so that none hides another."""
    for j, (exp, metrics) in enumerate(rows):
        if column not in metrics.columns:
            continue
        style = setup_style(j)
        colour, marker = style["color"], style["marker"]
        q = metrics["q21"].to_numpy(dtype=float) / Q21_UNIT
        values = pd.to_numeric(metrics[column], errors="coerce").to_numpy(dtype=float)
        if is_time:
            values = values * 1e3
        settled = np.isfinite(values)
        if is_time and column == "settling_time_s" and "settled" in metrics.columns:
            settled &= as_bool(metrics["settled"])
        shown = np.where(settled, values, np.nan)
        ax.plot(q, shown, color=colour, ls=style["ls"], lw=1.2, label="_nolegend_")
        ax.plot(q[settled], shown[settled], color=colour, marker=marker, ls="none", ms=4.5,
                label="_nolegend_")  # fmt: skip
        if is_time and (~settled).any():
            never = horizon * (1.04 + NEVER_BAND * 0.75 * j / max(len(rows) - 1, 1))
            ax.plot(q[~settled], np.full((~settled).sum(), never), marker=marker, ls="none",
                    mfc="none", color=colour, label="_nolegend_")  # fmt: skip
        # the legend's entry: the setup's line style and marker together
        ax.plot([], [], color=colour, ls=style["ls"], marker=marker, ms=4.5, lw=1.2,
                label=setup_name(exp))  # fmt: skip
    if is_time:
        ax.axhspan(horizon, horizon * (1 + NEVER_BAND), color="0.92", lw=0)
        ax.set_ylim(0, horizon * (1 + NEVER_BAND))
        ticks = [t for t in ax.get_yticks() if 0 <= t <= horizon]
        ax.set_yticks(
            [*ticks, horizon * (1 + NEVER_BAND / 2)], [f"{t:g}" for t in ticks] + ["never"]
        )
    for mark in published:
        ax.axhline(mark.seconds * 1e3, **PUBLISHED_STYLE)
    ax.set_xlabel("q₂₁ [×10⁶]")
    ax.grid(True, lw=0.4, alpha=0.6)


def fig2_comparison(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """Settling time, overshoot and x2's settling time against q21 for every Fig. 2 setup
    that sweeps q21; None without one."""
    rows, left_out = [], []
    for exp in load_experiments(Path(results_root), names):
        if exp.kind != "simulation" or exp.figure_kind() != "fig2":
            continue
        metrics = exp.metrics()
        if metrics is None or metrics.empty or "q21" not in metrics.columns:
            continue
        if sweep_column(metrics, "fig2") != "q21":
            left_out.append(exp.name)
            continue
        rows.append((exp, _sweep(metrics)))
    if not rows:
        return None
    horizon = horizon_ms([m for _, m in rows])
    ncol = 3
    legend_rows = -(-len(rows) // ncol)
    height = HEIGHT + LEGEND_ROW * legend_rows
    fig = Figure(figsize=(MAX_WIDTH_INCHES, height))
    width = MAX_WIDTH_INCHES
    left, gap, right = 0.75, 0.95, 0.2
    pw = (width - left - right - 2 * gap) / 3
    bottom = (0.55 + LEGEND_ROW * legend_rows) / height
    ph = (HEIGHT - 1.35) / height
    axes = [
        fig.add_axes(((left + i * (pw + gap)) / width, bottom, pw / width, ph)) for i in range(3)
    ]
    printed = []
    for ax, (column, title, ylabel, is_time) in zip(axes, PANELS, strict=True):
        marks = published_times(experiments_dir, "fig2", column) if is_time else []
        _panel(ax, rows, column, is_time, horizon, marks)
        printed += [f"{m.seconds * 1e3:.0f} ms in {title[:3]}" for m in marks]
        ax.set_title(title, fontsize=TEXT_PT + 2)
        ax.set_ylabel(ylabel)
    handles, labels = axes[0].get_legend_handles_labels()
    handles.append(Line2D([], [], marker="o", mfc="none", color="0.3", ls="none"))
    labels.append("hollow, in the grey band: does not settle within the horizon")
    if printed:
        handles.append(Line2D([], [], **PUBLISHED_STYLE))
        labels.append("printed: " + ", ".join(printed))
    fig.legend(
        handles,
        [textwrap.fill(t, 36) for t in labels],
        fontsize=TEXT_PT,
        ncol=ncol,
        loc="lower center",
        bbox_to_anchor=(0.5, 0.02),
        frameon=False,
    )
    title = "Fig. 2: what q₂₁ does to the IOC law, per setup"
    figure_title(fig, title)
    caption = (
        "For every Fig. 2 setup that sweeps q21 (one line each, its own marker and line "
        "style), against q21 in units of 1e6: "
        "(a) the settling time of x1, (b) its overshoot, (c) the settling time of x2, read "
        "from each setup's metrics.csv (IOC law, Eq. (33)). Hollow markers in the grey band: "
        "runs that do not settle within the horizon. Black dash-dotted: the times the paper "
        "prints (experiments/claims.yaml). Each setup's traces are its own Fig. 2 figure."
        + (f" Left out (not a q21 sweep): {', '.join(left_out)}." if left_out else "")
        + rebuild_sentence([e for e, _ in rows])
    )
    return Comparison(KEY, fig, caption, tuple(e.name for e, _ in rows), ALT)
