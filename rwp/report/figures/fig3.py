"""Fig. 3's question across setups: how fast does each law settle (Section 4.2: IOC about
370 ms, Lyapunov and IDA-PBC about 470 ms)?

One row per setup, one marker per law at its measured settling time (``metrics.csv``), the
NMPC baseline and the time-optimal entry into the settling band beside them
(``results/limits/``, where the limits analysis ran), and the printed times as vertical
lines (``experiments/claims.yaml``). A run that does not settle within the horizon sits in
a column of its own right of the time axis, so no run is left out.
"""

from __future__ import annotations

import textwrap
from collections.abc import Collection, Sequence
from pathlib import Path

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rwp.report.figures.base import Comparison, horizon_ms, rebuild_sentence
from rwp.report.figures.baselines import MPC_NAME, Baseline, baselines
from rwp.report.figures.curves import as_bool, honest_title
from rwp.report.figures.panels import figure_title, legend_right
from rwp.report.figures.published import (
    PUBLISHED_STYLE,
    legend_text,
    mark_published,
    published_times,
)
from rwp.report.results import Experiment, load_experiments
from rwp.style import MAX_WIDTH_INCHES, TEXT_PT

KEY = "fig3_comparison"
#: The figure's short name (the report's alt text).
ALT = "Fig. 3 across setups"
#: Marker per law (by the ``law`` column) and for the baselines of the limits analysis.
LAW_MARKERS: dict[str, dict[str, object]] = {
    "ioc": {"marker": "o", "color": "tab:orange"},
    "lyapunov": {"marker": "s", "color": "tab:red", "alpha": 0.6},
    "idapbc": {"marker": "D", "color": "tab:blue", "ms": 5},
    "lqr": {"marker": "X", "color": "0.35"},
    "mpc": {"marker": "v", "color": "black"},
    "limit": {"marker": "|", "color": "black", "ms": 14, "mew": 2.0},
}
#: Laws by name in the legend, and which are baselines not in the paper.
LAW_LABELS = {
    "ioc": "IOC, Eq. (33)",
    "lyapunov": "Lyapunov, Eq. (34)",
    "idapbc": "IDA-PBC, Eq. (35)",
    "lqr": "LQR (baseline, not in the paper)",
    "mpc": f"{MPC_NAME} (baseline, not in the paper; limits/mpc.csv)",
    "limit": "fastest found, |u| ≤ U (limits/limits.csv)",
}
#: Rows per setup: each law a sub-row, so equal times stay apart.
ROW_ORDER = ("ioc", "lyapunov", "idapbc", "lqr", "mpc", "limit")
#: Inches: left margin (setup names), plot width, legend column, height per setup.
LEFT, RIGHT, ROW_HEIGHT = 2.6, 3.0, 0.55
#: Setup names are wrapped at this many characters (two lines at most).
NAME_WIDTH = 34


def setup_name(exp: Experiment, metrics: pd.DataFrame | None = None) -> str:
    """A setup's name of at most two lines: its title without the figure's own prefix."""
    title = honest_title(exp.title, metrics) if metrics is not None else exp.title
    for prefix in ("Fig. 3, ", "Fig. 2, ", "Fig. 3 ", "Fig. 2 "):
        title = title.removeprefix(prefix)
    lines = textwrap.wrap(title, NAME_WIDTH) or [exp.name]
    if len(lines) > 2:
        lines = [lines[0], textwrap.shorten(" ".join(lines[1:]), NAME_WIDTH, placeholder=" …")]
    return "\n".join(lines)


def _times(metrics: pd.DataFrame) -> list[tuple[str, float | None]]:
    """``(law, settling time in s or None)`` per run, in run order."""
    settled = as_bool(metrics["settled"]) if "settled" in metrics.columns else None
    out = []
    for i, row in enumerate(metrics.itertuples(index=False)):
        value = float(getattr(row, "settling_time_s", np.nan))
        ok = bool(settled[i]) if settled is not None else np.isfinite(value)
        out.append((str(getattr(row, "law", "")), value if ok and np.isfinite(value) else None))
    return out


def _row(
    ax: Axes,
    y: float,
    entries: Sequence[tuple[str, float | None]],
    never: float,
) -> int:
    """Draw one setup's markers around ``y``; returns how many did not settle."""
    slots = [law for law in ROW_ORDER if any(e[0] == law for e in entries)]
    missing = 0
    for law, seconds in entries:
        offset = ((len(slots) - 1) / 2 - slots.index(law)) * 0.6 / max(len(slots), 1)
        style = {"ms": 6, "ls": "none", **LAW_MARKERS.get(law, {"marker": "o"})}
        x = never if seconds is None else seconds * 1e3
        if seconds is None:
            missing += 1
            style = {**style, "mfc": "none"}
        ax.plot([x], [y + offset], label="_nolegend_", **style)  # type: ignore[arg-type]
    return missing


def _entries(metrics: pd.DataFrame, baseline: Baseline | None) -> list[tuple[str, float | None]]:
    entries = _times(metrics)
    if baseline is not None and baseline.mpc_settled is not None:
        entries.append(("mpc", baseline.mpc_settling_s))
    if baseline is not None and baseline.limit_s is not None:
        entries.append(("limit", baseline.limit_s))
    return entries


def fig3_comparison(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """The settling times of every Fig. 3 setup's laws, with the NMPC baseline and the
    time-optimal limit where the limits analysis ran; None without a Fig. 3 experiment
    with metrics."""
    root = Path(results_root)
    rows = []
    for exp in load_experiments(root, names):
        if exp.kind != "simulation" or exp.figure_kind() != "fig3":
            continue
        metrics = exp.metrics()
        if metrics is None or metrics.empty:
            continue
        rows.append((exp, metrics))
    if not rows:
        return None
    base = baselines(root)
    horizon = horizon_ms([m for _, m in rows])
    never = horizon * 1.2
    height = 1.4 + ROW_HEIGHT * len(rows)
    fig = Figure(figsize=(MAX_WIDTH_INCHES, max(height, 3.2)))
    width, fig_h = fig.get_size_inches()
    ax = fig.add_axes(
        (LEFT / width, 0.75 / fig_h, (width - LEFT - RIGHT) / width, (fig_h - 1.4) / fig_h)
    )
    missing = 0
    for i, (exp, metrics) in enumerate(rows):
        missing += _row(ax, -i, _entries(metrics, base.get(exp.name)), never)
    ax.set_yticks([-i for i in range(len(rows))], [setup_name(e, m) for e, m in rows])
    ax.tick_params(axis="y", labelsize=TEXT_PT + 0.5)
    ax.set_ylim(-len(rows) + 0.5, 0.5)
    ax.set_xlim(0, horizon * 1.35)
    ax.axvspan(horizon, horizon * 1.35, color="0.92", lw=0)
    ticks = [t for t in ax.get_xticks() if 0 <= t <= horizon]
    ax.set_xticks([*ticks, never], [f"{t:g}" for t in ticks] + ["does not\nsettle"])
    ax.set_xlabel("settling time [ms]")
    ax.grid(True, axis="x", lw=0.4, alpha=0.6)
    for i in range(1, len(rows)):
        ax.axhline(-i + 0.5, color="0.85", lw=0.6)
    published = published_times(experiments_dir)
    mark_published(ax, published, 1e3)
    seen = {law for _, m in rows for law, _ in _times(m)}
    seen |= {law for e, m in rows for law, _ in _entries(m, base.get(e.name))}
    handles = [
        Line2D([], [], ls="none", **{"ms": 6, **LAW_MARKERS[law]})  # type: ignore[arg-type]
        for law in ROW_ORDER
        if law in seen
    ]
    labels = [LAW_LABELS[law] for law in ROW_ORDER if law in seen]
    handles += [
        Line2D([], [], marker="o", mfc="none", color="0.3", ls="none"),
        Line2D([], [], **PUBLISHED_STYLE),
    ]
    labels += ["hollow: does not settle within the horizon", legend_text(published)]
    legend_right(ax, handles, labels, 30)
    title = "Fig. 3: how fast each law settles, per setup"
    figure_title(fig, title)
    times = "; ".join(f"{m.seconds * 1e3:.0f} ms ({m.where})" for m in published)
    caption = (
        "Settling time of each law in each Fig. 3 setup (metrics.csv settling_time_s; a "
        "marker per law, each law in a sub-row of its own so that equal times stay apart). "
        f"{missing} run{'s' if missing != 1 else ''} do not settle within the horizon "
        "(hollow markers, right). Beside the laws: the nonlinear MPC baseline and the "
        "fastest entry into the settling band any input |u| ≤ U allows (results/limits/, "
        "for the setups the limits analysis ran; elsewhere not computed). Dash-dotted "
        f"verticals: the times the paper prints ({times or 'claims.yaml not available'})."
        + rebuild_sentence([e for e, _ in rows])
    )
    return Comparison(KEY, fig, caption, tuple(e.name for e, _ in rows), ALT)
