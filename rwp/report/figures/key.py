"""The key figure: Fig. 3 as printed beside the setup that reproduces the most of it: x1
of each law against time with the paper's printed settling times, the settling band and
the NMPC baseline's settling time (where the limits analysis ran it), and under it the
input u with its bound."""

from __future__ import annotations

import textwrap
from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rwp.report.figures.base import Comparison
from rwp.report.figures.baselines import MPC_NAME, Baseline, baselines
from rwp.report.figures.curves import (
    BAND_STYLE,
    U_LABEL,
    band_half_width,
    band_label,
    bounds_of,
    build_curves,
    fmt,
    honest_title,
    is_number,
)
from rwp.report.figures.panels import (
    curve_style,
    draw_bounds,
    figure_title,
    grid_axes,
    y_range,
)
from rwp.report.figures.published import (
    LAW_NAMES,
    PUBLISHED_STYLE,
    PublishedTime,
    legend_text,
    mark_published,
    published_times,
)
from rwp.report.results import Experiment, load_experiments
from rwp.style import MAX_WIDTH_INCHES, TEXT_PT

KEY_FIGURE_KEY = "key_fig3"
#: Width and height in inches: the report's column wide, legends under the panels.
KEY_FIGURE_SIZE = (MAX_WIDTH_INCHES, 8.4)
#: Marker of the NMPC baseline's settling time (its trajectory is not stored).
MPC_STYLE: dict[str, Any] = {"marker": "v", "ms": 8, "color": "black", "ls": "none"}
#: Panel titles are wrapped at this many characters (two lines at most).
PANEL_TITLE_WIDTH = 58
#: The legend's word on the continuous reference of this figure (drawn for no law).
NO_REFERENCE = "continuous reference: not drawn for any law"


def claims_frame(results_root: Path) -> pd.DataFrame | None:
    """``results_root/claims.csv``, or None where it is absent."""
    from rwp.report.results import source_csv  # through the door

    return source_csv(results_root, "claims.csv")


def best_reconstruction(
    experiments: Sequence[Experiment], claims: pd.DataFrame | None
) -> Experiment | None:
    """The Fig. 3 experiment outside the as-printed setup that reproduces the most Fig. 3
    claims (claims.csv); reconstructed setups win ties, then the report's order."""
    others = [e for e in experiments if e.setup != "as_printed"]
    if not others:
        return None

    def score(exp: Experiment) -> tuple[int, int]:
        count = 0
        if claims is not None:
            rows = claims[
                (claims["experiment"].astype(str) == exp.name)
                & claims["claim_id"].astype(str).str.startswith("fig3_")
            ]
            count = int((rows["verdict"].astype(str) == "reproduced").sum())
        return (-count, 0 if exp.setup == "reconstructed" else 1)

    return min(others, key=score)


def run_values(metrics: pd.DataFrame) -> str:
    """The initial angle and bound of the runs, e.g. ``x₁(0) = 76°, |u| ≤ 10``."""
    parts = []
    if "x1_0_deg" in metrics.columns:
        parts.append(f"x₁(0) = {fmt(float(metrics['x1_0_deg'].iloc[0]))}°")
    if "u_bound" in metrics.columns:
        parts.append(f"|u| ≤ {fmt(float(metrics['u_bound'].iloc[0]))}")
    return ", ".join(parts)


def panel_title(text: str) -> str:
    """A panel's title in full, wrapped at :data:`PANEL_TITLE_WIDTH` (the run's values are
    in the x label, so the title itself is never shortened): two lines for every title of
    the replication's specs, more only for a longer one of a user's."""
    return "\n".join(textwrap.wrap(text, PANEL_TITLE_WIDTH)) or text


def _overlap(claims: pd.DataFrame | None, name: str) -> bool:
    if claims is None:
        return False
    rows = claims[
        (claims["experiment"].astype(str) == name)
        & (claims["claim_id"].astype(str) == "fig3_comparators_overlap")
    ]
    return bool(len(rows)) and str(rows["verdict"].iloc[0]) == "reproduced"


def _key_panel(
    ax: Axes,
    u_ax: Axes,
    exp: Experiment,
    metrics: pd.DataFrame,
    traj: pd.DataFrame,
    published: Sequence[PublishedTime],
    claims: pd.DataFrame | None,
    baseline: Baseline | None,
) -> None:
    curves = build_curves(metrics, traj, "fig3")
    ts = float(metrics["Ts"].iloc[0]) if "Ts" in metrics.columns else 1e-3
    settle = dict(zip(metrics["run_id"], metrics.get("settling_time_s", []), strict=False))
    band = band_half_width(metrics)
    if band is not None:
        ax.axhspan(-band, band, label=band_label(metrics), **BAND_STYLE)
    for i, curve in enumerate(curves):
        value = settle.get(curve.run_id)
        seconds = float(value) if value is not None and is_number(value) else float("nan")
        measured = f"settles {seconds * 1e3:.0f} ms" if np.isfinite(seconds) else "does not settle"
        ax.plot(
            curve.k * ts * 1e3,
            curve.signals["x1"],
            label=f"{curve.label}: {measured}",
            **curve_style(curve, i),
        )
    if baseline is not None and baseline.mpc_settled is not None:
        if baseline.mpc_settling_s is not None:
            ax.plot(
                [baseline.mpc_settling_s * 1e3],
                [band or 0.0],
                label=f"{MPC_NAME} (baseline, not in the paper): settles "
                f"{baseline.mpc_settling_s * 1e3:.0f} ms",
                **MPC_STYLE,
            )
        else:
            ax.plot([], [], label=f"{MPC_NAME} (baseline): does not settle", **MPC_STYLE)
    lo, hi = ax.get_ylim()
    limits = y_range(curves, "x1")
    if limits is not None:
        lo, hi = min(limits.lo, -(band or 0.0)), max(limits.hi, band or 0.0)
        ax.set_ylim(lo, hi)
    mark_published(ax, published, 1e3)
    if _overlap(claims, exp.name):
        ax.text(
            0.98,
            0.5,
            "IDA-PBC (dashed) lies\nunder Lyapunov",
            transform=ax.transAxes,
            ha="right",
            va="center",
            fontsize=TEXT_PT,
        )
    n = int(metrics["n_samples"].iloc[0]) if "n_samples" in metrics.columns else len(curves[0].k)
    ax.set_xlim(0, n * ts * 1e3)
    title = honest_title(exp.title, metrics)
    ax.set_title(
        panel_title(f"{title} [{exp.setup}]"),
        fontsize=TEXT_PT + 1,
        pad=16,  # room for the printed times' labels above the axes
    )
    ax.set_xlabel("time [ms]")
    ax.set_ylabel("x₁ [rad]")
    ax.grid(True, lw=0.4, alpha=0.6)
    _input_panel(u_ax, metrics, curves, ts, n)
    xlabel = "time [ms] (samples k at Ts = 1 ms)" if ts == 1e-3 else "time [ms]"
    u_ax.set_xlabel(f"{xlabel}; {run_values(metrics)}")
    handles, labels = ax.get_legend_handles_labels()
    handles += [Line2D([], [], **PUBLISHED_STYLE), Line2D([], [], ls="none")]
    labels += [legend_text(published), NO_REFERENCE]
    u_ax.legend(  # under the input panel: it covers no data
        handles,
        [textwrap.fill(t, 44) for t in labels],
        fontsize=TEXT_PT,
        loc="upper left",
        bbox_to_anchor=(0.0, -0.3),
        framealpha=0.85,
    )


def _input_panel(
    ax: Axes, metrics: pd.DataFrame, curves: Sequence[Any], ts: float, n: int
) -> None:
    """The input u of each law against time, under its x1 panel, with the bound |u| <= U
    dotted (``metrics.csv`` ``u_bound``): where the input saturates, the law is not the
    one the paper's equations give."""
    bounds = bounds_of(metrics)
    for i, curve in enumerate(curves):
        ax.plot(curve.k * ts * 1e3, curve.signals["u"], label="_nolegend_", **curve_style(curve, i))
    draw_bounds(ax, bounds)
    limits = y_range(curves, "u", bounds)
    if limits is not None:
        ax.set_ylim(limits.lo, limits.hi)
    ax.set_xlim(0, n * ts * 1e3)
    ax.set_title("control input u, bound dotted", fontsize=TEXT_PT + 1)
    ax.set_ylabel(U_LABEL)
    ax.grid(True, lw=0.4, alpha=0.6)


def key_comparison(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """The key figure: Fig. 3 as printed beside the best reconstruction
    (:func:`best_reconstruction`), x1 against time with the published settling times
    (:func:`published_times`) as vertical lines, the settling band shaded and the NMPC
    baseline's settling time (``results/limits/mpc.csv``) marked. None without an
    as-printed and another Fig. 3 experiment with trajectories."""
    root = Path(results_root)
    fig3 = [
        e
        for e in load_experiments(root, names)
        if e.kind == "simulation" and e.figure_kind() == "fig3" and e.trajectories_path()
    ]
    printed = next((e for e in fig3 if e.setup == "as_printed"), None)
    claims = claims_frame(root)
    best = best_reconstruction(fig3, claims)
    if printed is None or best is None:
        return None
    published = published_times(experiments_dir)
    base = baselines(root)
    fig = Figure(figsize=KEY_FIGURE_SIZE)
    grid = grid_axes(
        fig, 2, 2, top=1.1, right=0.25, left=0.75, bottom=2.75, wspace=0.75, hspace=0.75
    )
    for column, exp in enumerate((printed, best)):
        metrics, traj = exp.metrics(), exp.trajectories()
        assert metrics is not None and traj is not None
        _key_panel(
            grid[0, column], grid[1, column], exp, metrics, traj, published, claims,
            base.get(exp.name),
        )
    title = "Fig. 3 as printed (left) and the setup reproducing most of it (right)"
    figure_title(fig, title)
    marks = "; ".join(
        f"{m.seconds * 1e3:.0f} ms for {', '.join(LAW_NAMES.get(x, x) for x in m.laws)} ({m.where})"
        for m in published
    )
    specs = [
        str(e.manifest.get("spec_file") or f"experiments/{e.name}.yaml") for e in (printed, best)
    ]
    caption = (
        f"x₁ of each controller against time (top) and its input u (bottom; dotted: the "
        f"bound). Left: {printed.title} ({specs[0]}); right: "
        f"{best.title} ({specs[1]}), the setup that reproduces the most Fig. 3 claims in "
        "claims.csv. Shaded: the settling band; dash-dotted verticals: the settling times the "
        f"paper prints ({marks or 'experiments/claims.yaml not available'}); the legend gives "
        "each run's measured settling time (metrics.csv). LQR and NMPC: baselines not in the "
        "paper; the triangle marks the NMPC's settling time (results/limits/mpc.csv, where "
        "the limits analysis ran it; its trajectory is not stored). No continuous reference "
        f"is drawn here. Rebuild: rwp run {specs[0]} {specs[1]}, then rwp report."
    )
    return Comparison(KEY_FIGURE_KEY, fig, caption, (printed.name, best.name), title)
