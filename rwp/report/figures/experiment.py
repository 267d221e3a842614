"""The figures of one simulation experiment, in the paper's form.

- Fig. 2 (Section 4.1): three panels, (a) x1, (b) x2, (c) u against samples k, one curve per
  q21 of the IOC law Eq. (33).
- Fig. 3 (Section 4.2): (a) x1 against samples for each controller (IOC Eq. (33),
  Lyapunov Eq. (34), IDA-PBC Eq. (35)) and, beside it, (b) the input u with the bound.
- A wheel-speed panel (the wheel, ``theta'' = c u`` of Eq. (1)).

The legend stands right of the axes, the title has at most two lines, and the continuous
reference is drawn for every run or for none (:func:`rwp.report.figures.panels.draw_panel`).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import pandas as pd
from matplotlib.figure import Figure

from rwp.report.figures.curves import (
    FIG2_PANELS,
    FIG3_PANELS,
    LEGEND_MARGIN,
    WHEEL_PANEL,
    Curve,
    as_bool,
    band_half_width,
    band_label,
    bounds_of,
    build_curves,
    sweep_column,
    sweep_words,
)
from rwp.report.figures.panels import (
    TEXT_PT,
    Drawn,
    draw_panel,
    grid_axes,
    heading,
    legend,
    legend_title,
    notes,
    two_lines,
)
from rwp.style import MAX_WIDTH_INCHES

#: Title lines are wrapped at this many characters (two lines at most).
TITLE_WIDTH = 80


def _panels(
    axes: Sequence[Any],
    panels: Sequence[tuple[str, str, str]],
    curves: Sequence[Curve],
    bounds: Sequence[float],
    band: float | None,
    band_text: str | None,
    *,
    markers: bool = False,
) -> list[Drawn]:
    """One panel per ``(signal, title, ylabel)`` of ``panels`` on the matching axes; the
    input bound drawn on the u panel only (:func:`rwp.report.figures.panels.draw_panel`)."""
    return [
        draw_panel(
            ax,
            curves,
            signal,
            title=panel_title,
            ylabel=ylabel,
            bounds=bounds if signal == "u" else (),
            band=band,
            band_text=band_text,
            markers=markers,
        )
        for ax, (signal, panel_title, ylabel) in zip(axes, panels, strict=True)
    ]


def _fig2(
    title: str,
    curves: Sequence[Curve],
    bounds: Sequence[float],
    column: str = "q21",
    band: float | None = None,
    band_text: str | None = None,
) -> Figure:
    fig = Figure(figsize=(8.5, 8.0))
    axes = grid_axes(fig, 3, 1, top=0.95, right=LEGEND_MARGIN)[:, 0]
    drawn = _panels(axes, FIG2_PANELS, curves, bounds, band, band_text, markers=True)
    reference, offs = notes(drawn)
    legend(axes[0], curves, legend_title(column), reference, offs=offs)
    fig.suptitle(two_lines(title, TITLE_WIDTH), fontsize=TEXT_PT + 2)
    return fig


def _fig3(
    title: str,
    curves: Sequence[Curve],
    bounds: Sequence[float],
    column: str,
    band: float | None = None,
    band_text: str | None = None,
) -> Figure:
    """Fig. 3's form: x1 of each controller and, beside it, the input u with the bound."""
    fig = Figure(figsize=(MAX_WIDTH_INCHES, 4.2))
    axes = grid_axes(fig, 1, 2, top=0.85, right=LEGEND_MARGIN, wspace=0.85)[0]
    drawn = _panels(axes, FIG3_PANELS, curves, bounds, band, band_text)
    reference, offs = notes(drawn)
    handles, labels = axes[0].get_legend_handles_labels()
    legend(axes[1], curves, legend_title(column), reference, offs=offs, entries=(handles, labels))
    fig.suptitle(two_lines(title, TITLE_WIDTH), fontsize=TEXT_PT + 2)
    return fig


def _single(
    title: str,
    curves: Sequence[Curve],
    panel: tuple[str, str, str],
    column: str,
    band: float | None = None,
) -> Figure:
    fig = Figure(figsize=(8.5, 4.0))
    ax = grid_axes(fig, 1, 1, top=0.75, right=LEGEND_MARGIN)[0, 0]
    signal, panel_title, ylabel = panel
    drawn = draw_panel(ax, curves, signal, title=panel_title, ylabel=ylabel, band=band)
    reference, offs = notes([drawn])
    legend(ax, curves, legend_title(column), reference, offs=offs)
    fig.suptitle(two_lines(title, TITLE_WIDTH), fontsize=TEXT_PT + 2)
    return fig


def experiment_figures(
    spec: Any, metrics_df: pd.DataFrame, traj_df: pd.DataFrame | None
) -> dict[str, Figure]:
    """Figures of one simulation experiment, keyed by file stem.

    Parameters
    ----------
    spec : simulation spec
        Read duck-typed: ``spec.figure.kind`` (``fig2`` | ``fig3`` | ``none``),
        ``spec.figure.title``, ``spec.title``, ``spec.setup``.
    metrics_df : DataFrame
        The experiment's ``metrics.csv`` rows (``run_id``, ``controller``, ``q21``, ``fell``,
        ``diverged``, ...).
    traj_df : DataFrame or None
        Long-format trajectories (``run_id, k, x1, x2, u, wheel_speed`` and optionally the
        ``*_ref`` columns). None or empty: no figures (metrics-only experiment).

    Returns
    -------
    dict
        ``"fig2"`` (Fig. 2's three panels, Eq. (33) swept over q21) or ``"fig3"`` (x1 and u
        per controller, Eqs. (33)-(35)) according to ``spec.figure.kind``, and ``"wheel_speed"``.
    """
    if traj_df is None or traj_df.empty:
        return {}
    kind = str(getattr(getattr(spec, "figure", None), "kind", "none") or "none")
    curves = build_curves(metrics_df, traj_df, kind)
    if not curves:
        return {}
    title = heading(spec, metrics_df)
    column = sweep_column(metrics_df, kind)
    band = band_half_width(metrics_df)
    label = band_label(metrics_df)
    figures: dict[str, Figure] = {}
    if kind == "fig2":
        figures["fig2"] = _fig2(title, curves, bounds_of(metrics_df), column, band, label)
    elif kind == "fig3":
        figures["fig3"] = _fig3(title, curves, bounds_of(metrics_df), column, band, label)
    if "wheel_speed" in traj_df.columns:
        figures["wheel_speed"] = _single(title, curves, WHEEL_PANEL, column)
    return figures


def _count(metrics: pd.DataFrame, flag: str) -> int:
    return int(as_bool(metrics[flag]).sum()) if flag in metrics.columns else 0


def experiment_captions(spec: Any, metrics_df: pd.DataFrame) -> dict[str, str]:
    """Captions for the figures of :func:`experiment_figures` (for ``manifest.json``).

    Counts of runs that fell or diverged are taken from ``metrics_df``.
    """
    title = getattr(spec, "title", "") or ""
    setup = getattr(spec, "setup", "") or ""
    reading = getattr(spec, "reading", "") or ""
    n = len(metrics_df)
    status = (
        f"{n} runs; {_count(metrics_df, 'fell')} fell, {_count(metrics_df, 'diverged')} diverged."
    )
    context = f"{title} (setup: {setup}; reading: {reading}). {status}"
    ref = (
        " Dashed: the continuous-time reference of each run, drawn only where every run has "
        "one (the legend says which)."
    )
    return {
        "fig2": "Fig. 2 form: (a) x1, (b) x2, (c) u against samples k, one curve per "
        f"{sweep_words(metrics_df)}, Eq. (33); dotted: the input bound; shaded: the settling "
        f"band. {context}{ref}",
        "fig3": f"Fig. 3 form: x1 of each controller against samples k. {context}{ref}",
        "wheel_speed": f"Wheel speed against samples k. {context}{ref}",
    }
