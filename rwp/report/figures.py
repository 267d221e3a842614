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
    primary = "q21" if kind == "fig2" and "q21" in metrics.columns else "controller"
    if primary not in metrics.columns:
        primary = "run_id"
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
        if extra:
            label += " (" + ", ".join(f"{c}={_fmt(row[c])}" for c in extra) + ")"
        label += _status(row)
        signals = {n: group[n].to_numpy(dtype=float) for n in names}
        diverged = bool(row["diverged"]) if "diverged" in row else False
        curves.append(Curve(row["run_id"], label, group["k"].to_numpy(), signals, diverged))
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
) -> Drawn:
    """Draw ``signal`` of every curve against samples on ``ax``; reference dashed.

    The y-limits are :func:`y_range`'s; runs that leave them are named by
    :attr:`Drawn.note` (for the legend).
    """
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    any_ref = False
    for i, curve in enumerate(curves):
        colour = colours[i % len(colours)]
        ax.plot(curve.k, curve.signals[signal], color=colour, lw=1.3, label=curve.label)
        ref = curve.ref(signal)
        if ref is not None:
            ax.plot(curve.k, ref, color=colour, lw=1.0, ls="--", label="_nolegend_")
            any_ref = True
    for bound in bounds:
        for sign in (1.0, -1.0):
            ax.axhline(sign * bound, color="0.5", lw=0.8, ls=":", label="_nolegend_")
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


def _legend_title(kind: str) -> str:
    return "q₂₁ [×10⁶]" if kind == "fig2" else "controller"


def _heading(spec: Any) -> str:
    figure = getattr(spec, "figure", None)
    title = getattr(figure, "title", None) or getattr(spec, "title", "") or ""
    setup = getattr(spec, "setup", "") or ""
    return f"{title} [{setup}]" if setup else str(title)


def _fig2(heading: str, curves: Sequence[Curve], bounds: Sequence[float]) -> Figure:
    fig = Figure(figsize=(8.5, 8.0))
    axes = _grid(fig, 3, 1, top=0.75, right=LEGEND_MARGIN)[:, 0]
    drawn = [
        draw_panel(
            ax, curves, signal, title=title, ylabel=ylabel, bounds=bounds if signal == "u" else ()
        )
        for ax, (signal, title, ylabel) in zip(axes, FIG2_PANELS, strict=True)
    ]
    any_ref, notes = _notes(drawn)
    _legend(axes[0], curves, _legend_title("fig2"), any_ref, outside=True, notes=notes)
    fig.suptitle(heading, fontsize=11)
    return fig


def _single(
    heading: str, curves: Sequence[Curve], panel: tuple[str, str, str], kind: str
) -> Figure:
    fig = Figure(figsize=(8.5, 4.0))
    ax = _grid(fig, 1, 1, top=0.75, right=LEGEND_MARGIN)[0, 0]
    signal, title, ylabel = panel
    any_ref, notes = _notes([draw_panel(ax, curves, signal, title=title, ylabel=ylabel)])
    _legend(ax, curves, _legend_title(kind), any_ref, outside=True, notes=notes)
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
    heading = _heading(spec)
    figures: dict[str, Figure] = {}
    if kind == "fig2":
        figures["fig2"] = _fig2(heading, curves, _bounds(metrics_df))
    elif kind == "fig3":
        figures["fig3"] = _single(heading, curves, FIG3_PANEL, kind)
    if "wheel_speed" in traj_df.columns:
        figures["wheel_speed"] = _single(heading, curves, WHEEL_PANEL, kind)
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
        "fig2": "Fig. 2 form: (a) x1, (b) x2, (c) u against samples k, one curve per q21 "
        f"(legend in units of 1e6), Eq. (33); dotted: the input bound. {context}{ref}",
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


def _column_title(exp: Experiment, width: int) -> str:
    head = textwrap.fill(f"{exp.title} [{exp.setup}]", width)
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


def _comparison(kind: str, experiments: Sequence[Experiment]) -> Comparison | None:
    columns = []
    for exp in experiments:
        metrics, traj = exp.metrics(), exp.trajectories()
        if metrics is None or traj is None or traj.empty:
            continue
        curves = build_curves(metrics, traj, kind)
        if curves:
            columns.append((exp, curves, _bounds(metrics)))
    if not columns:
        return None
    panels = FIG2_PANELS if kind == "fig2" else (FIG3_PANEL,)
    titles = [_column_title(exp, TITLE_WIDTH) + "\n" + panels[0][1] for exp, _, _ in columns]
    layout = comparison_layout(
        [t.count("\n") + 1 for t in titles], len(panels), PANEL_INCHES.get(kind, (3.2, 2.7))
    )
    fig = Figure(figsize=layout.size)
    left = []
    for j, (_exp, curves, bounds) in enumerate(columns):
        axes = [fig.add_axes(rect) for rect in layout.rects[j]]
        drawn = [
            draw_panel(
                ax,
                curves,
                signal,
                title=title,
                ylabel=ylabel,
                bounds=bounds if signal == "u" else (),
            )
            for ax, (signal, title, ylabel) in zip(axes, panels, strict=True)
        ]
        any_ref, notes = _notes(drawn)
        _legend(axes[0], curves, _legend_title(kind), any_ref, outside=False, notes=notes)
        axes[0].set_title(titles[j], fontsize=8.5, y=1.0)
        off = sorted({i for d in drawn for i in d.off_axes})
        left.append([curves[i] for i in off])
    label = "Fig. 2" if kind == "fig2" else "Fig. 3"
    title = f"{label} across setups"
    fig.suptitle(title, fontsize=12, y=1 - 0.12 / layout.size[1])
    described = "; ".join(f"{exp.title} [{exp.setup}]" for exp, _, _ in columns)
    what = (
        "(a) x1, (b) x2, (c) u against samples, one curve per q21"
        if kind == "fig2"
        else "x1 of each controller against samples"
    )
    block = "a block of three panels" if kind == "fig2" else "a panel"
    caption = (
        f"{label} side by side: {what}; {block} per setup, at most {layout.columns} setups "
        "per row, read left to right and top to bottom (as printed first, then readings, "
        f"then reconstructed; each titled with its reading). Setups: {described}."
        + _off_axes_caption(left)
    )
    names = tuple(exp.name for exp, _, _ in columns)
    return Comparison(f"{kind}_comparison", fig, caption, names, title)


#: The figure kinds drawn side by side across setups, in the report's order.
COMPARISON_KINDS = ("fig2", "fig3")


def comparison(
    results_root: Path, kind: str, names: Collection[str] | None = None
) -> Comparison | None:
    """Side-by-side figure of ``kind`` across all experiments with that figure kind.

    Experiments come in the report's order (as printed, readings, reconstructed; then by
    name); experiments without trajectories are left out. None if none is left.
    """
    experiments = [
        e for e in load_experiments(Path(results_root), names) if e.kind == "simulation"
    ]
    return _comparison(kind, [e for e in experiments if e.figure_kind() == kind])


def comparisons(results_root: Path) -> list[Comparison]:
    """Side-by-side Fig. 2 and Fig. 3 across all experiments with that figure kind
    (:func:`comparison` of each of :data:`COMPARISON_KINDS` that can be drawn)."""
    out = [comparison(results_root, kind) for kind in COMPARISON_KINDS]
    return [c for c in out if c is not None]


@dataclass(frozen=True)
class RenderedComparison:
    """A side-by-side figure rendered to files: ``{"png": bytes, "svg": bytes}``."""

    key: str
    caption: str
    experiments: tuple[str, ...]
    files: dict[str, bytes] = field(repr=False)
    title: str = ""


@styled
def rendered_comparison(
    results_root: Path, kind: str, names: Collection[str] | None = None
) -> RenderedComparison | None:
    """:func:`comparison` of ``kind`` rendered by :func:`figure_files` (None if not drawable).

    A module-level function of picklable arguments, so worker processes can render the
    side-by-side figures at the same time.
    """
    comp = comparison(results_root, kind, names)
    if comp is None:
        return None
    return RenderedComparison(
        comp.key, comp.caption, comp.experiments, figure_files(comp.figure), comp.title
    )


def comparison_figures(results_root: Path) -> dict[str, Figure]:
    """``{"fig2_comparison": Figure, "fig3_comparison": Figure}`` (keys present if drawable).

    Reads ``manifest.json``, ``metrics.csv`` and ``trajectories.parquet`` of every experiment
    under ``results_root``; see :func:`comparisons`.
    """
    return {c.key: c.figure for c in comparisons(results_root)}


def figure_bytes(fig: Figure, fmt: str) -> bytes:
    """Render ``fig`` as ``png`` or ``svg`` bytes, deterministically.

    SVG ids use a fixed hash salt and no date is written; PNG carries no software stamp.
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


def figure_files(fig: Figure, formats: Sequence[str] = ("png", "svg")) -> dict[str, bytes]:
    """``{format: bytes}`` of ``fig`` for each of ``formats`` (see :func:`figure_bytes`)."""
    return {fmt: figure_bytes(fig, fmt) for fmt in formats}


def save_figure(fig: Figure, directory: Path, stem: str) -> tuple[Path, Path]:
    """Write ``<directory>/<stem>.png`` and ``.svg`` atomically; returns both paths."""
    paths = []
    for fmt, data in figure_files(fig).items():
        path = Path(directory) / f"{stem}.{fmt}"
        write_bytes_atomic(path, data)
        paths.append(path)
    return paths[0], paths[1]
