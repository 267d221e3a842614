"""Drawing the runs of one experiment on a panel: robust y-ranges, the continuous
reference (for every run or for none), legends kept off the data, fixed layouts."""

from __future__ import annotations

import textwrap
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any, cast

import matplotlib as mpl
import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure
from matplotlib.lines import Line2D

from rwp.report.figures.curves import (
    BAND_STYLE,
    LAW_STYLES,
    LEGEND_WIDTH,
    MAX_LEGEND_ENTRIES,
    OFF_AXES_NOTE,
    SWEEP_TITLES,
    Y_CAPS,
    Y_PAD,
    Curve,
    honest_title,
    setup_style,
)
from rwp.style import TEXT_PT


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


def references_drawn(curves: Sequence[Curve], signal: str) -> bool:
    """Whether the continuous reference of ``signal`` is drawn: only if every run has one
    (a reference for some laws and not others would read as a property of those laws)."""
    return bool(curves) and all(c.ref(signal) is not None for c in curves)


def reference_note(curves: Sequence[Curve], signal: str) -> str:
    """The legend's word on the continuous reference: drawn for every run, or why for none
    ("" when no run has one)."""
    having = [c for c in curves if c.ref(signal) is not None]
    if not having:
        return ""
    if len(having) == len(curves):
        return REFERENCE_ALL
    return f"{REFERENCE_NONE}: only {len(having)} of {len(curves)} runs have one"


#: Legend texts of the continuous reference (drawn for every run, or for none).
REFERENCE_ALL = "dashed: continuous reference, every run"
REFERENCE_NONE = "continuous reference not drawn"


def _drawn(curve: Curve, signal: str, with_ref: bool) -> list[np.ndarray]:
    ref = curve.ref(signal) if with_ref else None
    return [curve.signals[signal]] + ([ref] if ref is not None else [])


def y_range(curves: Sequence[Curve], signal: str, bounds: Sequence[float] = ()) -> YRange | None:
    """Robust y-limits of ``signal``: a diverged run must not squash the others.

    The range spans the finite samples (and continuous references, where drawn:
    :func:`references_drawn`) of the runs that did not diverge, and the input bounds drawn
    (``±bounds``); if every run diverged, the finite samples of all of them. It is then
    capped at ``±`` :data:`Y_CAPS` of the signal and padded by :data:`Y_PAD` of its span on
    each side.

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
    with_ref = references_drawn(curves, signal)
    kept = [c for c in curves if not c.diverged] or list(curves)
    limits = [np.array([b, -b]) for b in bounds if np.isfinite(b)]
    values = _finite([a for c in kept for a in _drawn(c, signal, with_ref)] + limits)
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
        drawn = _finite(_drawn(curve, signal, with_ref))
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
    """What :func:`draw_panel` drew: the legend's word on the continuous reference
    (:func:`reference_note`), runs leaving the y-range."""

    reference: str = ""
    note: str = ""
    off_axes: tuple[int, ...] = ()


def curve_style(curve: Curve, index: int) -> dict[str, Any]:
    """Line style of a run: a colour of the cycle, then its law's (:data:`LAW_STYLES`)."""
    colours = mpl.rcParams["axes.prop_cycle"].by_key()["color"]
    return {"lw": 1.3, "color": colours[index % len(colours)], **LAW_STYLES.get(curve.law, {})}


def draw_panel(
    ax: Axes,
    curves: Sequence[Curve],
    signal: str,
    *,
    title: str,
    ylabel: str,
    bounds: Sequence[float] = (),
    band: float | None = None,
    xlabel: str = "samples k",
    band_text: str | None = None,
    markers: bool = False,
) -> Drawn:
    """Draw ``signal`` of every curve against samples on ``ax``; the continuous reference
    dashed in its run's colour if every run has one (:func:`references_drawn`); the x1
    settling band ``±band`` shaded when given; line styles per law (:data:`LAW_STYLES`).

    The y-limits are :func:`y_range`'s; runs that leave them are named by
    :attr:`Drawn.note` (for the legend). ``band_text``: the band's legend entry
    (:func:`rwp.report.figures.curves.band_label`); ``markers``: runs of one law told apart
    by a marker each too, not by colour alone (:func:`setup_style`; solid lines still, as
    dashes mean the continuous reference here).
    """
    with_ref = references_drawn(curves, signal)
    for i, curve in enumerate(curves):
        style = curve_style(curve, i)
        if markers:
            marker = setup_style(i)["marker"]
            style.update(marker=marker, ms=4, markevery=(i * 7 % 50, max(len(curve.k) // 8, 1)))
        ax.plot(curve.k, curve.signals[signal], label=curve.label, **style)
        ref = curve.ref(signal)
        if with_ref and ref is not None:
            ax.plot(curve.k, ref, color=style["color"], lw=1.0, ls="--", label="_nolegend_")
    draw_bounds(ax, bounds)
    if band is not None and signal == "x1":
        label = band_text or f"settling band ±{band:.3g} rad"
        ax.axhspan(-band, band, label=label, **BAND_STYLE)
    limits = y_range(curves, signal, bounds)
    note, off = "", cast(tuple[int, ...], ())
    if limits is not None:
        ax.set_ylim(limits.lo, limits.hi)
        note, off = off_axes_note(curves, limits.off_axes, signal), limits.off_axes
    ax.set_title(title, fontsize=TEXT_PT + 1, y=1.0)  # fixed position: no per-draw placement
    ax.set_xlabel(xlabel)
    ax.set_ylabel(ylabel)
    ax.grid(True, lw=0.4, alpha=0.6)
    return Drawn(reference_note(curves, signal), note, off)


def draw_bounds(ax: Axes, bounds: Sequence[float]) -> None:
    """The input bounds ``±U`` as dotted grey lines, out of the legend."""
    for bound in bounds:
        for sign in (1.0, -1.0):
            ax.axhline(sign * bound, color="0.5", lw=0.8, ls=":", label="_nolegend_")


def notes(drawn: Sequence[Drawn]) -> tuple[str, tuple[str, ...]]:
    """The legend's word on the reference (of the first panel that has one) and the
    distinct off-axes notes, in order."""
    offs = tuple(dict.fromkeys(d.note for d in drawn if d.note))
    reference = next((d.reference for d in drawn if d.reference), "")
    return reference, offs


def legend(
    ax: Axes,
    curves: Sequence[Curve],
    title: str,
    reference: str,
    *,
    offs: Sequence[str] = (),
    anchor: tuple[float, float] = (1.02, 1.0),
    entries: tuple[list[Any], list[str]] | None = None,
) -> None:
    """Legend of the runs right of ``ax`` (its upper left corner at ``anchor`` in axes
    fractions), so that it never covers the data.

    ``entries``: the ``(handles, labels)`` to list (default: ``ax``'s own, e.g. another
    panel's where the legend stands beside a second one). ``reference``
    (:func:`reference_note`) and ``offs`` (runs leaving the axes) are added as entries; a
    reference not drawn has no line. A fixed place, not ``loc="best"``, whose search over
    every data point is slow.
    """
    if len(curves) > MAX_LEGEND_ENTRIES:
        return
    handles, labels = entries if entries is not None else ax.get_legend_handles_labels()
    handles, labels = list(handles), list(labels)
    labels = [textwrap.fill(label, LEGEND_WIDTH) for label in labels]
    if reference:
        drawn = reference == REFERENCE_ALL
        handles.append(Line2D([], [], color="0.3", ls="--" if drawn else "none", lw=1.0))
        labels.append(textwrap.fill(reference, LEGEND_WIDTH))
    for note in offs:
        handles.append(Line2D([], [], ls="none"))
        labels.append(textwrap.fill(f"↕ {note}", LEGEND_WIDTH))
    if not handles:
        return
    ax.legend(
        handles,
        labels,
        title=title,
        fontsize=TEXT_PT,
        title_fontsize=TEXT_PT,
        framealpha=0.85,
        loc="upper left",
        bbox_to_anchor=anchor,
    )


def figure_title(fig: Figure, title: str, inches: float = 0.08) -> None:
    """The figure's title, ``inches`` below its top edge (a fixed place)."""
    fig.suptitle(title, fontsize=TEXT_PT + 3, y=1 - inches / fig.get_size_inches()[1])


def legend_right(
    ax: Axes, handles: Sequence[Any], labels: Sequence[str], width: int, *, frame: bool = True
) -> None:
    """A legend right of ``ax`` (outside the data), its labels wrapped at ``width``."""
    ax.legend(
        handles,
        [textwrap.fill(t, width) for t in labels],
        fontsize=TEXT_PT,
        loc="upper left",
        bbox_to_anchor=(1.02, 1.0),
        framealpha=0.85,
        frameon=frame,
    )


def grid_axes(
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


def legend_title(column: str) -> str:
    """The legend title of a swept column (:data:`SWEEP_TITLES`)."""
    return SWEEP_TITLES.get(column, column)


def two_lines(text: str, width: int, second: str = "") -> str:
    """``text`` (and ``second``) as a title of at most two lines of about ``width``
    characters: the first line wrapped, the rest shortened with an ellipsis."""
    lines = textwrap.wrap(text, width) or [""]
    if second:
        lines = [lines[0] if len(lines) == 1 else textwrap.shorten(text, width, placeholder=" …")]
        lines.append(textwrap.shorten(second, width, placeholder=" …"))
    elif len(lines) > 2:
        rest = " ".join(lines[1:])
        lines = [lines[0], textwrap.shorten(rest, width, placeholder=" …")]
    return "\n".join(lines)


def heading(spec: Any, metrics: pd.DataFrame | None = None) -> str:
    """The title of one experiment's figure: its figure title (honest about changed values,
    :func:`honest_title`) and setup."""
    figure = getattr(spec, "figure", None)
    title = str(getattr(figure, "title", None) or getattr(spec, "title", "") or "")
    if metrics is not None:
        title = honest_title(title, metrics)
    setup = getattr(spec, "setup", "") or ""
    return f"{title} [{setup}]" if setup else str(title)
