"""Figures in the paper's form, per experiment and side by side across setups.

- Fig. 2 (Section 4.1): three panels, (a) x1, (b) x2, (c) u against samples k, one curve per
  q21 of the IOC law Eq. (33).
- Fig. 3 (Section 4.2): x1 against samples for each controller (IOC Eq. (33), Lyapunov
  Eq. (34), IDA-PBC Eq. (35)).
- A wheel-speed panel per experiment (the wheel, ``theta'' = c u`` of Eq. (1)).

The continuous-time reference (``x1_ref`` etc. in ``trajectories.parquet``) is drawn dashed in
the colour of its run. Runs that fell (|x1| left the holding region) or diverged are marked in
the legend. The y-range of a panel is set by the runs that did not diverge (:func:`y_range`):
a diverged run, or its reference, leaves the axes and the legend says so, so that an exploding
comparator does not squash the other curves. Side-by-side figures put at most
:data:`MAX_COLUMNS` setups in a row and wrap to further rows (:func:`comparison_layout`).
Figures use the object-oriented API only (``Figure()``, no pyplot state), and identical inputs
give identical files (:func:`figure_bytes`).
"""

from __future__ import annotations

import io
import numbers
import os
import tempfile
import textwrap
from collections.abc import Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rwp.report.results import Experiment, load_experiments
from rwp.style import styled

#: Panels of Fig. 2: trajectory column, panel title, axis label. Labels are plain text with
#: Unicode subscripts, not mathtext, whose layout took about a quarter of the drawing time.
FIG2_PANELS = (
    ("x1", "(a) angle of the pendulum x₁", "x₁ [rad]"),
    ("x2", "(b) speed of the pendulum x₂", "x₂ [rad/s]"),
    ("u", "(c) control input u", "u"),
)
FIG3_PANEL = ("x1", "angle of the pendulum x₁", "x₁ [rad]")
WHEEL_PANEL = ("wheel_speed", "wheel speed", "wheel speed [rad/s]")

#: q21 is shown in units of 1e6 in Fig. 2's legend, as in the paper's text.
Q21_UNIT = 1e6

#: Columns that, when they vary between runs of one experiment, are added to curve labels.
VARYING_COLUMNS = (
    "controller",
    "q21",
    "q22",
    "x1_0_deg",
    "x2_0",
    "u_bound",
    "f_variant",
    "scaling",
    "a",
    "b",
    "c",
    "Ts",
    "band_value",
)

#: Legends with more entries than this are left off (the caption says how many runs).
MAX_LEGEND_ENTRIES = 16
#: Legend labels are wrapped at this many characters.
LEGEND_WIDTH = 28
#: Width in inches kept right of a single experiment's axes for its legend.
LEGEND_MARGIN = 2.0

#: Largest |y| shown per signal, with its label: beyond it a curve leaves the axes even if it
#: did not diverge (x1: a full turn of the bar; the falls of Fig. 2 stay within it).
Y_CAPS: dict[str, tuple[float, str]] = {"x1": (2 * np.pi, "|x₁| = 2π")}
#: Space kept above and below the data, as a fraction of its range (matplotlib's default).
Y_PAD = 0.05
#: Legend note for a panel that diverged runs leave.
OFF_AXES_NOTE = "diverged runs leave the axes"

#: Setups per row of a side-by-side figure; more setups wrap to further rows.
MAX_COLUMNS = 4
#: Column titles of side-by-side figures are wrapped at this many characters.
TITLE_WIDTH = 46

PNG_METADATA: dict[str, Any] = {"Software": None}
FILE_MODE = 0o644
SVG_METADATA: dict[str, Any] = {"Date": None}
DETERMINISTIC_RC = {"svg.hashsalt": "rwp", "svg.fonttype": "none"}


@dataclass(frozen=True)
class Curve:
    """One run's sampled signals and its legend label."""

    run_id: Any
    label: str
    k: np.ndarray
    signals: dict[str, np.ndarray] = field(repr=False)
    diverged: bool = False
    law: str = ""

    def ref(self, name: str) -> np.ndarray | None:
        """The continuous reference of ``name`` if it holds any finite sample."""
        values = self.signals.get(f"{name}_ref")
        if values is None or not np.isfinite(values).any():
            return None
        return values


def _as_bool(values: pd.Series) -> np.ndarray:
    """``True``/``False`` columns as read from CSV (bool, or strings where NaN mixed in)."""
    if values.dtype == bool:
        return values.to_numpy()
    text = values.astype(str).str.strip().str.lower()
    return text.isin(("true", "1", "1.0", "yes")).to_numpy()


def _is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def _fmt(value: Any) -> str:
    if _is_number(value):
        if np.isinf(value):
            return "none" if value > 0 else "-inf"
        return f"{value:.4g}"
    return str(value)


def _varying(metrics: pd.DataFrame, exclude: str) -> list[str]:
    """Columns of :data:`VARYING_COLUMNS` that vary between runs of the same controller.

    A column that only differs between controllers (a law's own parameter, empty for the
    others) is named by the controller label already, so it is not repeated.
    """
    has_controller = "controller" in metrics.columns
    cols = []
    for col in VARYING_COLUMNS:
        if col == exclude or col not in metrics.columns:
            continue
        text = metrics[col].astype(str)
        if has_controller and col != "controller":
            spread = text.groupby(metrics["controller"].astype(str)).nunique(dropna=False).max()
        else:
            spread = text.nunique(dropna=False)
        if spread > 1:
            cols.append(col)
    return cols


#: Columns a sweep may run over, in the order the legend picks the first that varies (Fig. 2
#: sweeps q21; a user's spec may sweep the initial angle or the bound instead).
SWEEP_CANDIDATES = ("q21", "x1_0_deg", "u_bound", "q22", "x2_0", "band_value", "Ts")
#: Legend titles of the swept columns.
SWEEP_TITLES = {
    "q21": "q₂₁ [×10⁶]",
    "x1_0_deg": "x₁(0) [deg]",
    "u_bound": "|u| bound",
    "q22": "q₂₂",
    "x2_0": "x₂(0) [rad/s]",
    "band_value": "settling band",
    "Ts": "Ts [s]",
    "controller": "controller",
    "run_id": "run",
}
#: Laws that are baselines, not in the paper, and how the legend says so.
BASELINE_LAWS = ("lqr",)
BASELINE_NOTE = "baseline, not in the paper"
#: Line styles per law, so that curves lying on top of each other stay apart: the Lyapunov
#: law broad and pale, IDA-PBC dashed with markers over it, the LQR baseline dotted grey.
LAW_STYLES: dict[str, dict[str, Any]] = {
    "ioc": {"lw": 1.5},
    "ioc_general": {"lw": 1.5},
    "lyapunov": {"lw": 3.2, "alpha": 0.55, "zorder": 1.8},  # under the others
    "idapbc": {"lw": 1.2, "ls": "--", "marker": "o", "markevery": 60, "ms": 3.5},
    "lqr": {"lw": 1.2, "ls": ":", "color": "0.35"},
}
#: Settling band shading.
BAND_STYLE = {"color": "tab:green", "alpha": 0.14, "lw": 0}
#: Words of a figure title that say the values are the paper's, and the paper's printed
#: initial angle and input bound (Appendix 1, line 6; Section 4) they stand for.
AS_PRINTED_WORDS = ("as printed",)
PRINTED_VALUES = {"x1_0_deg": 76.0, "u_bound": 10.0}


def sweep_column(metrics: pd.DataFrame, kind: str) -> str:
    """The column curves are ordered and labelled by: for Fig. 2 the first of
    :data:`SWEEP_CANDIDATES` that varies between runs (q21 for the paper's sweep), else the
    controller."""
    if kind == "fig2":
        for col in SWEEP_CANDIDATES:
            if col in metrics.columns and metrics[col].astype(str).nunique(dropna=False) > 1:
                return col
    for col in ("controller", "run_id"):
        if col in metrics.columns:
            return col
    return "run_id"


def _sweep_words(metrics: pd.DataFrame) -> str:
    """What one curve of a Fig. 2 form stands for, e.g. ``q21 (legend in units of 1e6)``."""
    column = sweep_column(metrics, "fig2")
    if column == "q21":
        return "q21 (legend in units of 1e6)"
    return SWEEP_TITLES.get(column, column)


def band_half_width(metrics: pd.DataFrame) -> float | None:
    """Half-width in rad of the x1 settling band of the first run (``band_kind``,
    ``band_value`` and ``x1_0_rad`` of metrics.csv), or None without those columns."""
    needed = ("band_kind", "band_value", "x1_0_rad")
    if metrics.empty or any(c not in metrics.columns for c in needed):
        return None
    row = metrics.iloc[0]
    value = float(row["band_value"])
    if not np.isfinite(value):
        return None
    return value * abs(float(row["x1_0_rad"])) if row["band_kind"] == "relative" else value


def honest_title(title: str, metrics: pd.DataFrame) -> str:
    """``title``, unless it says "as printed" while the runs' initial angle or bound differ
    from the printed ones (:data:`PRINTED_VALUES`): then it names the values run instead."""
    if not any(word in title.lower() for word in AS_PRINTED_WORDS):
        return title
    changed = []
    for col, printed in PRINTED_VALUES.items():
        if col not in metrics.columns:
            continue
        values = pd.to_numeric(metrics[col], errors="coerce").to_numpy(dtype=float)
        if values.size and not np.allclose(values, printed, rtol=1e-9, atol=0.0):
            changed.append(f"{col}={_fmt(values[0])}")
    if not changed:
        return title
    return "Re-run with changed values (not as printed): " + ", ".join(changed)


def _status(row: pd.Series) -> str:
    marks = [name for name in ("fell", "diverged") if name in row and bool(row[name])]
    return f" [{', '.join(marks)}]" if marks else ""


def build_curves(metrics: pd.DataFrame, traj: pd.DataFrame, kind: str) -> list[Curve]:
    """One :class:`Curve` per run that has trajectories, in a deterministic order.

    Fig. 2 orders and labels runs by q21 (in units of 1e6); other kinds by controller label
    in run order. Columns that vary between runs (:data:`VARYING_COLUMNS`) are added to the
    label, and runs that fell or diverged are marked ``[fell]`` / ``[diverged]``.
    """
    metrics = metrics.copy()
    for flag in ("fell", "diverged"):
        if flag in metrics.columns:
            metrics[flag] = _as_bool(metrics[flag])
    primary = sweep_column(metrics, kind)
    sort_keys = [primary, "run_id"] if primary != "run_id" else ["run_id"]
    metrics = metrics.sort_values(sort_keys, kind="stable")
    extra = _varying(metrics, exclude=primary)
    groups = {rid: g.sort_values("k") for rid, g in traj.groupby("run_id", sort=True)}
    names = [c for c in traj.columns if c not in ("run_id", "k", "t")]
    curves = []
    for _, row in metrics.iterrows():
        group = groups.get(row["run_id"])
        if group is None:
            continue
        value = row[primary]
        if primary == "q21" and _is_number(value) and np.isfinite(value):
            label = f"{value / Q21_UNIT:g}"
        else:
            label = _fmt(value)
        law = str(row["law"]) if "law" in row and isinstance(row["law"], str) else ""
        if law in BASELINE_LAWS:
            label += f" ({BASELINE_NOTE})"
        if extra:
            label += " (" + ", ".join(f"{c}={_fmt(row[c])}" for c in extra) + ")"
        label += _status(row)
        signals = {n: group[n].to_numpy(dtype=float) for n in names}
        diverged = bool(row["diverged"]) if "diverged" in row else False
        curves.append(Curve(row["run_id"], label, group["k"].to_numpy(), signals, diverged, law))
    return curves


def _bounds(metrics: pd.DataFrame) -> list[float]:
    if "u_bound" not in metrics.columns:
        return []
    values = pd.to_numeric(metrics["u_bound"], errors="coerce").to_numpy(dtype=float)
    return sorted({float(v) for v in values if np.isfinite(v)})


@dataclass(frozen=True)
class YRange:
    """The y-limits of a panel and the runs (indices into the curves) that leave them."""

    lo: float
    hi: float
    off_axes: tuple[int, ...] = ()


def _finite(arrays: Sequence[np.ndarray]) -> np.ndarray:
    if not arrays:
        return np.empty(0)
    values = np.concatenate([np.asarray(a, dtype=float).ravel() for a in arrays])
    return values[np.isfinite(values)]


def _drawn(curve: Curve, signal: str) -> list[np.ndarray]:
    ref = curve.ref(signal)
    return [curve.signals[signal]] + ([ref] if ref is not None else [])


def y_range(curves: Sequence[Curve], signal: str, bounds: Sequence[float] = ()) -> YRange | None:
    """Robust y-limits of ``signal``: a diverged run must not squash the others.

    The range spans the finite samples (and continuous references) of the runs that did
    not diverge, and the input bounds drawn (``±bounds``); if every run diverged, the finite
    samples of all of them. It is then capped at ``±`` :data:`Y_CAPS` of the signal and
    padded by :data:`Y_PAD` of its span on each side.

    Parameters
    ----------
    curves : sequence of Curve
        The runs drawn on the panel (``Curve.diverged`` from ``metrics.csv``).
    signal : str
        Trajectory column: ``x1``, ``x2``, ``u`` or ``wheel_speed``.
    bounds : sequence of float
        Input bounds drawn as ``±bound`` lines (kept in view).

    Returns
    -------
    YRange or None
        ``lo``, ``hi`` and the indices of the curves with a finite sample outside them;
        None if there is no finite sample at all.
    """
    kept = [c for c in curves if not c.diverged] or list(curves)
    limits = [np.array([b, -b]) for b in bounds if np.isfinite(b)]
    values = _finite([a for c in kept for a in _drawn(c, signal)] + limits)
    if not values.size:
        return None
    lo, hi = float(values.min()), float(values.max())
    if signal in Y_CAPS:
        cap = Y_CAPS[signal][0]
        lo, hi = min(max(lo, -cap), cap), max(min(hi, cap), -cap)
    span = hi - lo if hi > lo else max(abs(hi), 1.0)  # a flat line: a band around it
    lo, hi = lo - Y_PAD * span, hi + Y_PAD * span
    off = []
    for i, curve in enumerate(curves):
        drawn = _finite(_drawn(curve, signal))
        if drawn.size and (drawn.min() < lo or drawn.max() > hi):
            off.append(i)
    return YRange(lo, hi, tuple(off))


def off_axes_note(curves: Sequence[Curve], off_axes: Sequence[int], signal: str = "x1") -> str:
    """Legend text for runs that leave a panel's y-range ("" if none does)."""
    if not off_axes:
        return ""
    if all(curves[i].diverged for i in off_axes):
        return OFF_AXES_NOTE
    label = Y_CAPS[signal][1] if signal in Y_CAPS else "the y-range"
    return f"runs beyond {label} leave the axes"


@dataclass(frozen=True)
class Drawn:
    """What :func:`draw_panel` drew: a continuous reference, runs leaving the y-range."""

    any_ref: bool
    note: str = ""
    off_axes: tuple[int, ...] = ()


def draw_panel(
    ax: Axes,
    curves: Sequence[Curve],
    signal: str,
    *,
    title: str,
    ylabel: str,
    bounds: Sequence[float] = (),
    band: float | None = None,
) -> Drawn:
    """Draw ``signal`` of every curve against samples on ``ax``; reference dashed; the x1
    settling band ``±band`` shaded when given; line styles per law (:data:`LAW_STYLES`).

    The y-limits are :func:`y_range`'s; runs that leave them are named by
    :attr:`Drawn.note` (for the legend).
    """
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    any_ref = False
    for i, curve in enumerate(curves):
        style = {"lw": 1.3, "color": colours[i % len(colours)], **LAW_STYLES.get(curve.law, {})}
        colour = style["color"]
        ax.plot(curve.k, curve.signals[signal], label=curve.label, **style)
        ref = curve.ref(signal)
        if ref is not None:
            ax.plot(curve.k, ref, color=colour, lw=1.0, ls="--", label="_nolegend_")
            any_ref = True
    for bound in bounds:
        for sign in (1.0, -1.0):
            ax.axhline(sign * bound, color="0.5", lw=0.8, ls=":", label="_nolegend_")
    if band is not None and signal == "x1":
        ax.axhspan(-band, band, label=f"settling band ±{band:.3g} rad", **BAND_STYLE)
    limits = y_range(curves, signal, bounds)
    note, off = "", ()
    if limits is not None:
        ax.set_ylim(limits.lo, limits.hi)
        note, off = off_axes_note(curves, limits.off_axes, signal), limits.off_axes
    ax.set_title(title, fontsize=10, y=1.0)  # fixed position: no per-draw title placement
    ax.set_xlabel("samples k")
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.4, alpha=0.6)
    return Drawn(any_ref, note, off)


def _notes(drawn: Sequence[Drawn]) -> tuple[bool, tuple[str, ...]]:
    """Whether any panel drew a reference, and the distinct off-axes notes, in order."""
    notes = tuple(dict.fromkeys(d.note for d in drawn if d.note))
    return any(d.any_ref for d in drawn), notes


def _legend(
    ax: Axes,
    curves: Sequence[Curve],
    title: str,
    any_ref: bool,
    *,
    outside: bool,
    notes: Sequence[str] = (),
) -> None:
    """Legend of the runs; ``outside`` puts it right of the axes, else in the upper right.

    ``notes`` (runs leaving the axes) are added as entries without a line. A fixed place,
    not ``loc="best"``, whose search over every data point is slow.
    """
    if len(curves) > MAX_LEGEND_ENTRIES:
        return
    handles, labels = ax.get_legend_handles_labels()
    labels = [textwrap.fill(label, LEGEND_WIDTH) for label in labels]
    if any_ref:
        handles.append(Line2D([], [], color="0.3", ls="--", lw=1.0))
        labels.append("continuous reference")
    for note in notes:
        handles.append(Line2D([], [], ls="none"))
        labels.append(textwrap.fill(f"↕ {note}", LEGEND_WIDTH))
    if not handles:
        return
    where = (
        {"loc": "upper left", "bbox_to_anchor": (1.01, 1.0)} if outside else {"loc": "upper right"}
    )
    ax.legend(handles, labels, title=title, fontsize=7, title_fontsize=8, framealpha=0.85, **where)


def _grid(
    fig: Figure,
    rows: int,
    cols: int,
    *,
    top: float,
    right: float = 0.25,
    left: float = 0.85,
    bottom: float = 0.55,
    hspace: float = 0.8,
    wspace: float = 0.95,
) -> np.ndarray:
    """``rows x cols`` axes with margins and gaps in inches (a fixed layout, drawn once).

    A fixed layout instead of matplotlib's constrained layout, which re-measures every text
    on each draw and dominated the time to draw the side-by-side figures.
    """
    width, height = fig.get_size_inches()
    cell_w = (width - left - right - wspace * (cols - 1)) / cols
    cell_h = (height - top - bottom - hspace * (rows - 1)) / rows
    return fig.subplots(
        rows,
        cols,
        squeeze=False,
        gridspec_kw={
            "left": left / width,
            "right": 1 - right / width,
            "bottom": bottom / height,
            "top": 1 - top / height,
            "wspace": wspace / cell_w,
            "hspace": hspace / cell_h,
        },
    )


def _legend_title(column: str) -> str:
    return SWEEP_TITLES.get(column, column)


def _heading(spec: Any, metrics: pd.DataFrame | None = None) -> str:
    figure = getattr(spec, "figure", None)
    title = str(getattr(figure, "title", None) or getattr(spec, "title", "") or "")
    if metrics is not None:
        title = honest_title(title, metrics)
    setup = getattr(spec, "setup", "") or ""
    return f"{title} [{setup}]" if setup else str(title)


def _fig2(
    heading: str,
    curves: Sequence[Curve],
    bounds: Sequence[float],
    legend: str = "q21",
    band: float | None = None,
) -> Figure:
    fig = Figure(figsize=(8.5, 8.0))
    axes = _grid(fig, 3, 1, top=0.75, right=LEGEND_MARGIN)[:, 0]
    drawn = [
        draw_panel(
            ax,
            curves,
            signal,
            title=title,
            ylabel=ylabel,
            bounds=bounds if signal == "u" else (),
            band=band,
        )
        for ax, (signal, title, ylabel) in zip(axes, FIG2_PANELS, strict=True)
    ]
    any_ref, notes = _notes(drawn)
    _legend(axes[0], curves, _legend_title(legend), any_ref, outside=True, notes=notes)
    fig.suptitle(heading, fontsize=11)
    return fig


def _single(
    heading: str,
    curves: Sequence[Curve],
    panel: tuple[str, str, str],
    legend: str,
    band: float | None = None,
) -> Figure:
    fig = Figure(figsize=(8.5, 4.0))
    ax = _grid(fig, 1, 1, top=0.75, right=LEGEND_MARGIN)[0, 0]
    signal, title, ylabel = panel
    drawn = draw_panel(ax, curves, signal, title=title, ylabel=ylabel, band=band)
    any_ref, notes = _notes([drawn])
    _legend(ax, curves, _legend_title(legend), any_ref, outside=True, notes=notes)
    fig.suptitle(heading, fontsize=11)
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
        ``"fig2"`` (Fig. 2's three panels, Eq. (33) swept over q21) or ``"fig3"`` (x1 per
        controller, Eqs. (33)-(35)) according to ``spec.figure.kind``, and ``"wheel_speed"``.
    """
    if traj_df is None or traj_df.empty:
        return {}
    kind = str(getattr(getattr(spec, "figure", None), "kind", "none") or "none")
    curves = build_curves(metrics_df, traj_df, kind)
    if not curves:
        return {}
    heading = _heading(spec, metrics_df)
    legend = sweep_column(metrics_df, kind)
    band = band_half_width(metrics_df)
    figures: dict[str, Figure] = {}
    if kind == "fig2":
        figures["fig2"] = _fig2(heading, curves, _bounds(metrics_df), legend, band)
    elif kind == "fig3":
        figures["fig3"] = _single(heading, curves, FIG3_PANEL, legend, band)
    if "wheel_speed" in traj_df.columns:
        figures["wheel_speed"] = _single(heading, curves, WHEEL_PANEL, legend)
    return figures


def _count(metrics: pd.DataFrame, flag: str) -> int:
    return int(_as_bool(metrics[flag]).sum()) if flag in metrics.columns else 0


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
    ref = " Dashed: continuous-time reference."
    return {
        "fig2": "Fig. 2 form: (a) x1, (b) x2, (c) u against samples k, one curve per "
        f"{_sweep_words(metrics_df)}, Eq. (33); dotted: the input bound; shaded: the settling "
        f"band. {context}{ref}",
        "fig3": f"Fig. 3 form: x1 of each controller against samples k. {context}{ref}",
        "wheel_speed": f"Wheel speed against samples k. {context}{ref}",
    }


@dataclass(frozen=True)
class Comparison:
    """A side-by-side figure across setups, its caption and the experiments it shows;
    ``title`` is the figure's short title (the report's alt text)."""

    key: str
    figure: Figure
    caption: str
    experiments: tuple[str, ...]
    title: str = ""


#: Fixed layout of the side-by-side figures, in inches: margins, the gap between columns,
#: the suptitle, a line of a column title and the space under it, the gap between stacked
#: panels (x label and the next panel's title), the space under a row's last panel and
#: the extra gap between rows of setups.
LAYOUT_INCHES = {
    "left": 0.85,
    "right": 0.25,
    "wspace": 0.95,
    "suptitle": 0.45,
    "title_line": 0.15,
    "title_pad": 0.12,
    "hspace": 0.8,
    "bottom": 0.55,
    "row_gap": 0.3,
}
#: Width and height in inches of one panel of a side-by-side figure, per figure kind.
PANEL_INCHES = {"fig2": (3.2, 2.2), "fig3": (3.2, 2.7)}


@dataclass(frozen=True)
class Layout:
    """Where the axes of a side-by-side figure go.

    Attributes
    ----------
    size : (float, float)
        Figure width and height in inches.
    rects : tuple
        Per setup, per panel (top to bottom): ``(left, bottom, width, height)`` in figure
        fractions, for ``Figure.add_axes``.
    rows, columns : int
        Rows of setups and setups per row.
    """

    size: tuple[float, float]
    rects: tuple[tuple[tuple[float, float, float, float], ...], ...]
    rows: int
    columns: int


def comparison_layout(
    title_lines: Sequence[int],
    n_panels: int,
    panel: tuple[float, float] = PANEL_INCHES["fig2"],
    *,
    max_columns: int = MAX_COLUMNS,
) -> Layout:
    """A fixed layout of one block of ``n_panels`` stacked panels per setup, at most
    ``max_columns`` setups per row, further setups wrapped to new rows.

    ``title_lines[j]`` is the number of lines of setup ``j``'s column title; each row of
    setups gets the height of its longest title. A fixed layout instead of matplotlib's
    constrained layout, which re-measures every text on each draw.
    """
    n = len(title_lines)
    if n == 0 or n_panels < 1 or max_columns < 1:
        raise ValueError("a layout needs at least one setup, one panel and one column")
    inch = LAYOUT_INCHES
    pw, ph = panel
    columns = min(max_columns, n)
    rows = -(-n // columns)
    width = inch["left"] + inch["right"] + columns * pw + (columns - 1) * inch["wspace"]
    tops = [
        max(title_lines[r * columns : (r + 1) * columns]) * inch["title_line"] + inch["title_pad"]
        for r in range(rows)
    ]
    stack = n_panels * ph + (n_panels - 1) * inch["hspace"] + inch["bottom"]
    height = inch["suptitle"] + sum(tops) + rows * stack + (rows - 1) * inch["row_gap"]
    rects = []
    row_top = height - inch["suptitle"]
    for r in range(rows):
        y = row_top - tops[r]
        for c in range(min(columns, n - r * columns)):
            left = inch["left"] + c * (pw + inch["wspace"])
            rects.append(
                tuple(
                    (
                        left / width,
                        (y - (i + 1) * ph - i * inch["hspace"]) / height,
                        pw / width,
                        ph / height,
                    )
                    for i in range(n_panels)
                )
            )
        row_top = y - stack - inch["row_gap"]
    return Layout((width, height), tuple(rects), rows, columns)


def _column_title(exp: Experiment, width: int, metrics: pd.DataFrame | None = None) -> str:
    title = honest_title(exp.title, metrics) if metrics is not None else exp.title
    head = textwrap.fill(f"{title} [{exp.setup}]", width)
    reading = textwrap.fill(exp.reading, width) if exp.reading else ""
    return f"{head}\n{reading}" if reading else head


def _off_axes_caption(left: Sequence[Sequence[Curve]]) -> str:
    """Caption sentence on the runs that leave the axes (``left``: per setup, those runs)."""
    diverged = [sum(c.diverged for c in curves) for curves in left]
    others = sum(len(curves) for curves in left) - sum(diverged)
    if not sum(diverged) and not others:
        return ""
    parts = []
    if sum(diverged):
        setups = sum(1 for d in diverged if d)
        parts.append(
            f"{sum(diverged)} diverged run{'s' if sum(diverged) > 1 else ''} "
            f"(in {setups} setup{'s' if setups > 1 else ''}) leave the axes: each panel's "
            "y-range is set by the runs that did not diverge"
        )
    if others:
        cap = Y_CAPS["x1"][1]
        parts.append(f"{others} run{'s' if others > 1 else ''} beyond {cap} leave the axes")
    return " " + "; ".join(parts) + "."


def _comparison(
    kind: str, experiments: Sequence[Experiment], experiments_dir: Path | None = None
) -> Comparison | None:
    columns = []
    for exp in experiments:
        metrics, traj = exp.metrics(), exp.trajectories()
        if metrics is None or traj is None or traj.empty:
            continue
        curves = build_curves(metrics, traj, kind)
        if curves:
            columns.append((exp, curves, _bounds(metrics), metrics))
    if not columns:
        return None
    panels = FIG2_PANELS if kind == "fig2" else (FIG3_PANEL,)
    titles = [
        _column_title(exp, TITLE_WIDTH, metrics) + "\n" + panels[0][1]
        for exp, _, _, metrics in columns
    ]
    layout = comparison_layout(
        [t.count("\n") + 1 for t in titles], len(panels), PANEL_INCHES.get(kind, (3.2, 2.7))
    )
    fig = Figure(figsize=layout.size)
    left = []
    marks: dict[str, list[PublishedTime]] = {}
    for j, (_exp, curves, bounds, metrics) in enumerate(columns):
        axes = [fig.add_axes(rect) for rect in layout.rects[j]]
        drawn = [
            draw_panel(
                ax,
                curves,
                signal,
                title=title,
                ylabel=ylabel,
                bounds=bounds if signal == "u" else (),
                band=band_half_width(metrics),
            )
            for ax, (signal, title, ylabel) in zip(axes, panels, strict=True)
        ]
        ts = float(metrics["Ts"].iloc[0]) if "Ts" in metrics.columns else 1e-3
        for signal, column in PUBLISHED_PANELS.get(kind, ()):
            at = [i for i, p in enumerate(panels) if p[0] == signal]
            if at and experiments_dir is not None:
                mark_published(
                    axes[at[0]],
                    marks.setdefault(column, published_times(experiments_dir, kind, column)),
                    1.0 / ts,
                )
        any_ref, notes = _notes(drawn)
        legend = _legend_title(sweep_column(metrics, kind))
        _legend(axes[0], curves, legend, any_ref, outside=False, notes=notes)
        axes[0].set_title(titles[j], fontsize=8.5, y=1.0)
        off = sorted({i for d in drawn for i in d.off_axes})
        left.append([curves[i] for i in off])
    label = "Fig. 2" if kind == "fig2" else "Fig. 3"
    title = f"{label} across setups"
    fig.suptitle(title, fontsize=12, y=1 - 0.12 / layout.size[1])
    described = "; ".join(f"{exp.title} [{exp.setup}]" for exp, _, _, _ in columns)
    specs = [str(exp.manifest.get("spec_file") or "") for exp, _, _, _ in columns]
    specs = [s for s in specs if s]
    swept = sorted({_sweep_words(metrics) for _, _, _, metrics in columns})
    what = (
        f"(a) x1, (b) x2, (c) u against samples, one curve per {' or '.join(swept)}"
        if kind == "fig2"
        else "x1 of each controller against samples"
    )
    block = "a block of three panels" if kind == "fig2" else "a panel"
    caption = (
        f"{label} side by side: {what}; {block} per setup, at most {layout.columns} setups "
        "per row, read left to right and top to bottom (as printed first, then readings, "
        f"then reconstructed; each titled with its reading). Setups: {described}. Shaded: "
        "the settling band; dash-dotted verticals: the times the paper prints for this figure "
        "(experiments/claims.yaml); Lyapunov broad and pale, IDA-PBC dashed with markers (where it "
        "overlaps Lyapunov it lies under it); LQR dotted grey, a baseline not in the paper."
        + _off_axes_caption(left)
        + (
            f" Specs: {', '.join(specs)}; rebuild one with rwp run <spec>, e.g. rwp run "
            f"{specs[0]}, then rwp report."
            if specs
            else ""
        )
    )
    names = tuple(exp.name for exp, _, _, _ in columns)
    return Comparison(f"{kind}_comparison", fig, caption, names, title)


#: The figures of the report drawn from several experiments, in the report's order: the key
#: figure, then Fig. 2 and Fig. 3 side by side across setups.
COMPARISON_KINDS = ("key", "fig2", "fig3")
#: Kinds drawn from ``claims.csv`` too (the key figure's best reconstruction and its overlap
#: note): looked up and drawn only once the claims of this run are written, never earlier.
AFTER_CLAIMS = frozenset({"key"})
#: File names of each kind in ``results/figures/`` (without the extension).
COMPARISON_KEYS = {"key": "key_fig3", "fig2": "fig2_comparison", "fig3": "fig3_comparison"}
#: Files of an experiment folder that are not inputs of a figure drawn from it.
NOT_INPUTS = ("run.log",)


def comparison(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """The figure of ``kind`` (:data:`COMPARISON_KINDS`): the key figure
    (:func:`key_comparison`) or the side-by-side figure of ``fig2``/``fig3`` across all
    experiments with that figure kind.

    Experiments come in the report's order (as printed, readings, reconstructed; then by
    name); experiments without trajectories are left out. None if none is left. ``names``:
    only those experiments (the replication's), where given.
    """
    if kind == "key":
        return key_comparison(results_root, experiments_dir, names)
    found = load_experiments(Path(results_root), names)
    experiments = [e for e in found if e.kind == "simulation"]
    chosen = [e for e in experiments if e.figure_kind() == kind]
    return _comparison(kind, chosen, experiments_dir)


def comparisons(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> list[Comparison]:
    """Every figure of :data:`COMPARISON_KINDS` that can be drawn (see :func:`comparison`)."""
    out = [comparison(results_root, kind, experiments_dir, names) for kind in COMPARISON_KINDS]
    return [c for c in out if c is not None]


@dataclass(frozen=True)
class RenderedComparison:
    """A figure of :data:`COMPARISON_KINDS` rendered to files (``{"png": bytes, ...}``);
    ``digest`` is :func:`comparison_digest` of its inputs."""

    key: str
    caption: str
    experiments: tuple[str, ...]
    files: dict[str, bytes] = field(repr=False)
    title: str = ""
    digest: str = ""


def comparison_digest(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None,
    formats: Sequence[str],
    names: Collection[str] | None = None,
) -> str:
    """SHA-256 of everything the figure of ``kind`` is drawn from: this module's source, the
    matplotlib version, the formats, and every data file (not figures) of the experiments it
    may show; for the key figure also claims.csv and claims.yaml."""
    import hashlib

    root = Path(results_root)
    digest = hashlib.sha256()
    digest.update(Path(__file__).read_bytes())
    digest.update(f"{mpl.__version__}|{','.join(formats)}|{kind}".encode())
    digest.update(repr(None if names is None else sorted(names)).encode())
    shown = "fig3" if kind == "key" else kind
    for exp in load_experiments(root, names):
        if exp.kind != "simulation" or exp.figure_kind() != shown:
            continue
        for path in sorted(p for p in exp.path.iterdir() if p.is_file()):
            if path.suffix in (".png", ".svg") or path.name in NOT_INPUTS:
                continue
            digest.update(f"{exp.name}/{path.name}".encode())
            digest.update(path.read_bytes())
    extra = [root / "claims.csv"] if kind == "key" else []
    if experiments_dir is not None:
        extra.append(Path(experiments_dir) / "claims.yaml")  # the published times drawn
    if extra:
        for path in extra:
            digest.update(path.read_bytes() if path.is_file() else b"absent")
    return digest.hexdigest()


def cache_record_path(results_root: Path, key: str) -> Path:
    """Where the figure ``key``'s cache record (digest, caption) is kept."""
    return Path(results_root) / "figures" / f"{key}.inputs.json"


def cached_comparison(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None,
    formats: Sequence[str],
    names: Collection[str] | None = None,
) -> RenderedComparison | None:
    """The figure of ``kind`` as rendered earlier, if its inputs are unchanged (its cache
    record holds the same :func:`comparison_digest` and every file is there); else None."""
    import json

    key = COMPARISON_KEYS[kind]
    record_path = cache_record_path(results_root, key)
    if not record_path.is_file():
        return None
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
    except ValueError:
        return None
    digest = comparison_digest(results_root, kind, experiments_dir, formats, names)
    files = {fmt: Path(results_root) / "figures" / f"{key}.{fmt}" for fmt in formats}
    if record.get("digest") != digest or not all(p.is_file() for p in files.values()):
        return None
    return RenderedComparison(
        key,
        str(record.get("caption", "")),
        tuple(record.get("experiments", ())),
        {fmt: path.read_bytes() for fmt, path in files.items()},
        str(record.get("title", "")),
        digest,
    )


def cache_record(comp: RenderedComparison) -> bytes:
    """The cache record of a rendered figure (read back by :func:`cached_comparison`)."""
    import json

    record = {
        "digest": comp.digest,
        "caption": comp.caption,
        "title": comp.title,
        "experiments": list(comp.experiments),
    }
    return (json.dumps(record, indent=2, sort_keys=True) + "\n").encode("utf-8")


@styled
def rendered_comparison(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None = None,
    formats: Sequence[str] = ("png",),
    names: Collection[str] | None = None,
) -> RenderedComparison | None:
    """The figure of ``kind`` rendered to ``formats`` (None if not drawable); taken from the
    cache (:func:`cached_comparison`) when its inputs are unchanged, so a cached reproduce
    draws nothing.

    A module-level function of picklable arguments, so worker processes can render the
    figures at the same time.
    """
    cached = cached_comparison(results_root, kind, experiments_dir, formats, names)
    if cached is not None:
        return cached
    digest = comparison_digest(results_root, kind, experiments_dir, formats, names)
    comp = comparison(results_root, kind, experiments_dir, names)
    if comp is None:
        return None
    return RenderedComparison(
        comp.key,
        comp.caption,
        comp.experiments,
        figure_files(comp.figure, formats),
        comp.title,
        digest,
    )


def comparison_figures(results_root: Path) -> dict[str, Figure]:
    """``{"fig2_comparison": Figure, "fig3_comparison": Figure}`` (keys present if drawable).

    Reads ``manifest.json``, ``metrics.csv`` and ``trajectories.parquet`` of every experiment
    under ``results_root``; see :func:`comparisons`.
    """
    return {c.key: c.figure for c in comparisons(results_root) if c.key != KEY_FIGURE_KEY}


def figure_bytes(fig: Figure, fmt: str) -> bytes:
    """Render ``fig`` as ``png`` or ``svg`` bytes, deterministically: the one figure-writing
    policy of rwp (per-experiment figures through the runner and the report's own figures).

    SVG ids use a fixed hash salt, text stays text and no date is written; PNG carries no
    software stamp. Identical figures give identical bytes.
    """
    metadata = {"png": PNG_METADATA, "svg": SVG_METADATA}[fmt]
    buffer = io.BytesIO()
    with mpl.rc_context(DETERMINISTIC_RC):
        fig.savefig(buffer, format=fmt, metadata=metadata)
    return buffer.getvalue()


def write_bytes_atomic(path: Path, data: bytes) -> None:
    """Write ``data`` to ``path`` through a temporary file in the same folder and a rename."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            handle.write(data)
        os.chmod(tmp, FILE_MODE)  # mkstemp creates 0600; results are for everyone to read
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def figure_files(fig: Figure, formats: Sequence[str] = ("png",)) -> dict[str, bytes]:
    """``{format: bytes}`` of ``fig`` for each of ``formats`` (see :func:`figure_bytes`)."""
    return {fmt: figure_bytes(fig, fmt) for fmt in formats}


def save_figure(fig: Figure, directory: Path, stem: str) -> tuple[Path, Path]:
    """Write ``<directory>/<stem>.png`` and ``.svg`` atomically; returns both paths."""
    paths = []
    for fmt, data in figure_files(fig, ("png", "svg")).items():
        path = Path(directory) / f"{stem}.{fmt}"
        write_bytes_atomic(path, data)
        paths.append(path)
    return paths[0], paths[1]


# --- the key figure: Fig. 3 as printed beside the best reconstruction ----------------------

#: Laws by the names the published Fig. 3 times give them (their claims select by law).
LAW_NAMES = {"ioc": "IOC", "lyapunov": "Lyapunov", "idapbc": "IDA-PBC", "lqr": "LQR"}
KEY_FIGURE_KEY = COMPARISON_KEYS["key"]
KEY_FIGURE_SIZE = (11.0, 4.4)
#: Line style of a published settling time.
PUBLISHED_STYLE = {"color": "black", "ls": "-.", "lw": 0.9}


@dataclass(frozen=True)
class PublishedTime:
    """A settling time printed in the paper for Fig. 3 (from ``experiments/claims.yaml``)."""

    seconds: float
    laws: tuple[str, ...]
    where: str


#: Published times drawn on a figure's panels: figure kind -> ((signal, metric column), ...).
PUBLISHED_PANELS = {
    "fig2": (("x1", "settling_time_s"), ("x2", "x2_settling_time_s")),
    "fig3": (("x1", "settling_time_s"),),
}


def published_times(
    experiments_dir: Path | None, figure: str = "fig3", column: str = "settling_time_s"
) -> list[PublishedTime]:
    """The times the paper prints for a figure, one per distinct value, read from the claims:
    ``source.figure`` lists ``figure``, the measure selects ``column`` (of every run or of
    one law), the comparison is ``approx`` or ``ge`` (about / at least), and the quote is from
    a section on that figure (not the conclusions').

    Empty if ``experiments_dir`` or its ``claims.yaml`` is missing.
    """
    path = Path(experiments_dir) / "claims.yaml" if experiments_dir is not None else None
    if path is None or not path.is_file():
        return []
    from rwp.claims import ClaimsError, load_claims
    from rwp.report.results import ReportInputError

    try:
        claims = load_claims(path).claims
    except ClaimsError as exc:
        raise ReportInputError(str(exc)) from None
    label = f"Fig. {figure.removeprefix('fig')}"
    found: dict[float, tuple[list[str], list[str]]] = {}
    for claim in claims:
        select = getattr(claim.measure, "select", None)
        figures = claim.source.figure or []
        if select is None or figure not in figures or claim.compare.op not in ("approx", "ge"):
            continue
        law = select.where.get("law", "")
        if select.column != column or not isinstance(law, str):
            continue
        if label not in claim.where.section:
            continue
        laws, wheres = found.setdefault(float(claim.compare.value), ([], []))
        if law and law not in laws:
            laws.append(law)
        wheres.append(claim.where.section)
    return [
        PublishedTime(value, tuple(laws), "; ".join(dict.fromkeys(wheres)))
        for value, (laws, wheres) in sorted(found.items())
    ]


def mark_published(
    ax: Axes, marks: Sequence[PublishedTime], scale: float, top: float | None = None
) -> None:
    """Vertical dash-dotted lines at the published times (``seconds * scale`` on the x axis:
    1e3 for ms, 1/Ts for samples), each labelled with its value and laws."""
    hi = ax.get_ylim()[1] if top is None else top
    for mark in marks:
        names = ", ".join(LAW_NAMES.get(law, law) for law in mark.laws)
        x = mark.seconds * scale
        ax.axvline(x, **PUBLISHED_STYLE, label="_nolegend_")
        text = f" published {mark.seconds * 1e3:.0f} ms" + (f": {names}" if names else "")
        ax.text(x, hi, text, rotation=90, va="top", ha="right", fontsize=6.5)


def _claims_frame(results_root: Path) -> pd.DataFrame | None:
    path = Path(results_root) / "claims.csv"
    return pd.read_csv(path) if path.is_file() else None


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


def _run_values(metrics: pd.DataFrame) -> str:
    parts = []
    if "x1_0_deg" in metrics.columns:
        parts.append(f"x₁(0) = {_fmt(float(metrics['x1_0_deg'].iloc[0]))}°")
    if "u_bound" in metrics.columns:
        parts.append(f"|u| ≤ {_fmt(float(metrics['u_bound'].iloc[0]))}")
    return ", ".join(parts)


def _key_panel(
    ax: Axes,
    exp: Experiment,
    metrics: pd.DataFrame,
    traj: pd.DataFrame,
    published: Sequence[PublishedTime],
    claims: pd.DataFrame | None,
) -> None:
    curves = build_curves(metrics, traj, "fig3")
    ts = float(metrics["Ts"].iloc[0]) if "Ts" in metrics.columns else 1e-3
    settle = dict(zip(metrics["run_id"], metrics.get("settling_time_s", []), strict=False))
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    band = band_half_width(metrics)
    if band is not None:
        ax.axhspan(-band, band, label=f"settling band ±{band:.3g} rad", **BAND_STYLE)
    for i, curve in enumerate(curves):
        style = {"lw": 1.3, "color": colours[i % len(colours)], **LAW_STYLES.get(curve.law, {})}
        value = settle.get(curve.run_id)
        measured = (
            f"settles {value * 1e3:.0f} ms"
            if _is_number(value) and np.isfinite(value)
            else "does not settle"
        )
        ax.plot(
            curve.k * ts * 1e3, curve.signals["x1"], label=f"{curve.label}: {measured}", **style
        )
    lo, hi = ax.get_ylim()
    limits = y_range(curves, "x1")
    if limits is not None:
        lo, hi = min(limits.lo, -(band or 0.0)), max(limits.hi, band or 0.0)
        ax.set_ylim(lo, hi)
    mark_published(ax, published, 1e3, hi)
    overlap = False
    if claims is not None:
        rows = claims[
            (claims["experiment"].astype(str) == exp.name)
            & (claims["claim_id"].astype(str) == "fig3_comparators_overlap")
        ]
        overlap = bool(len(rows)) and str(rows["verdict"].iloc[0]) == "reproduced"
    if overlap:
        ax.text(
            0.98,
            0.04,
            "IDA-PBC (dashed) lies under Lyapunov",
            transform=ax.transAxes,
            ha="right",
            va="bottom",
            fontsize=7.5,
        )
    n = int(metrics["n_samples"].iloc[0]) if "n_samples" in metrics.columns else len(curves[0].k)
    ax.set_xlim(0, n * ts * 1e3)
    title = honest_title(exp.title, metrics)
    ax.set_title(
        textwrap.fill(f"{title} [{exp.setup}]", 60) + "\n" + _run_values(metrics), fontsize=9
    )
    ax.set_xlabel("time [ms] (samples k at Ts = 1 ms)" if ts == 1e-3 else "time [ms]")
    ax.set_ylabel("x₁ [rad]")
    ax.grid(True, lw=0.4, alpha=0.6)
    handles, labels = ax.get_legend_handles_labels()
    handles.append(Line2D([], [], **PUBLISHED_STYLE))
    labels.append("published settling time")
    ax.legend(
        handles,
        [textwrap.fill(t, 40) for t in labels],
        fontsize=7,
        loc="upper right",
        framealpha=0.85,
    )


def key_comparison(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """The key figure: Fig. 3 as printed beside the best reconstruction
    (:func:`best_reconstruction`), x1 against time with the published settling times
    (:func:`published_times`) as vertical lines and the settling band shaded. None without
    an as-printed and another Fig. 3 experiment with trajectories."""
    root = Path(results_root)
    fig3 = [
        e
        for e in load_experiments(root, names)
        if e.kind == "simulation" and e.figure_kind() == "fig3" and e.trajectories_path()
    ]
    printed = next((e for e in fig3 if e.setup == "as_printed"), None)
    claims = _claims_frame(root)
    best = best_reconstruction(fig3, claims)
    if printed is None or best is None:
        return None
    published = published_times(experiments_dir)
    fig = Figure(figsize=KEY_FIGURE_SIZE)
    axes = _grid(fig, 1, 2, top=0.85, right=0.3, left=0.75, bottom=0.6, wspace=0.75)[0]
    for ax, exp in zip(axes, (printed, best), strict=True):
        metrics, traj = exp.metrics(), exp.trajectories()
        assert metrics is not None and traj is not None
        _key_panel(ax, exp, metrics, traj, published, claims)
    title = "Fig. 3 as printed (left) and its best reconstruction (right)"
    fig.suptitle(title, fontsize=11, y=1 - 0.1 / KEY_FIGURE_SIZE[1])
    marks = "; ".join(
        f"{m.seconds * 1e3:.0f} ms for {', '.join(LAW_NAMES.get(x, x) for x in m.laws)} ({m.where})"
        for m in published
    )
    specs = [
        str(e.manifest.get("spec_file") or f"experiments/{e.name}.yaml") for e in (printed, best)
    ]
    caption = (
        f"x₁ of each controller against time. Left: {printed.title} ({specs[0]}); right: "
        f"{best.title} ({specs[1]}), the setup that reproduces the most Fig. 3 claims in "
        "claims.csv. Shaded: the settling band; dash-dotted verticals: the settling times the "
        f"paper prints ({marks or 'experiments/claims.yaml not available'}); the legend gives "
        "each run's measured settling time (metrics.csv). LQR: a baseline not in the paper. "
        f"Rebuild: rwp run {specs[0]} {specs[1]}, then rwp report."
    )
    return Comparison(KEY_FIGURE_KEY, fig, caption, (printed.name, best.name), title)


def compact_png(data: bytes, max_width: int = 1400) -> bytes:
    """A smaller PNG of the same figure for embedding in the HTML page: at most
    ``max_width`` pixels wide and reduced to a 256-colour palette (Pillow, deterministic).

    Line plots on a white ground lose nothing visible; the page stays under its size limit.
    """
    from PIL import Image as PILImage

    with PILImage.open(io.BytesIO(data)) as image:
        image = image.convert("RGB")
        if image.width > max_width:
            height = round(image.height * max_width / image.width)
            image = image.resize((max_width, height), PILImage.Resampling.LANCZOS)
        image = image.quantize(colors=256, method=PILImage.Quantize.FASTOCTREE, dither=0)
        out = io.BytesIO()
        image.save(out, format="PNG", compress_level=9)
    return out.getvalue()
