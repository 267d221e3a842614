"""Curves of one experiment's runs and how they are named: the sweep column, the labels,
the settling band, the honest title."""

from __future__ import annotations

import numbers
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

from rwp import paper

#: Panels of Fig. 2: trajectory column, panel title, axis label. Labels are plain text with
#: Unicode subscripts, not mathtext, whose layout took about a quarter of the drawing time.
#: The axis label of the input: the paper gives u no unit (Eq. (2) uses it through b u).
U_LABEL = "u (paper gives no unit)"
FIG2_PANELS = (
    ("x1", "(a) angle of the pendulum x₁", "x₁ [rad]"),
    ("x2", "(b) speed of the pendulum x₂", "x₂ [rad/s]"),
    ("u", "(c) control input u", U_LABEL),
)
#: Fig. 3's panels: x1 and, beside it, the input u against the bound (the comparators'
#: behaviour at the bound decides several verdicts).
FIG3_PANELS = (
    ("x1", "(a) angle of the pendulum x₁", "x₁ [rad]"),
    ("u", "(b) control input u, bound dotted", U_LABEL),
)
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
LEGEND_WIDTH = 26
#: Width in inches kept right of a single experiment's axes for its legend.
LEGEND_MARGIN = 2.3

#: Largest |y| shown per signal, with its label: beyond it a curve leaves the axes even if it
#: did not diverge (x1: a full turn of the bar; the falls of Fig. 2 stay within it).
Y_CAPS: dict[str, tuple[float, str]] = {"x1": (2 * np.pi, "|x₁| = 2π")}
#: Space kept above and below the data, as a fraction of its range (matplotlib's default).
Y_PAD = 0.05
#: Legend note for a panel that diverged runs leave.
OFF_AXES_NOTE = "diverged runs leave the axes"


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


def as_bool(values: pd.Series) -> np.ndarray:
    """``True``/``False`` columns as read from CSV (bool, or strings where NaN mixed in)."""
    if values.dtype == bool:
        return values.to_numpy()
    text = values.astype(str).str.strip().str.lower()
    return text.isin(("true", "1", "1.0", "yes")).to_numpy()


def is_number(value: Any) -> bool:
    return isinstance(value, numbers.Real) and not isinstance(value, bool | np.bool_)


def fmt(value: Any) -> str:
    if is_number(value):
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
#: Line styles and markers of the setups (or runs) drawn on one axes, so that they are told
#: apart without colour (in grey print, for a colour-blind reader): the i-th takes the i-th
#: marker and the i-th dash pattern (distinct pairs for the first 20).
SETUP_MARKERS = ("o", "s", "^", "D", "v", "P", "X", "*", "<", ">")
#: (No dash-dot: it marks the printed times, ``published.PUBLISHED_STYLE``.)
SETUP_DASHES: tuple[Any, ...] = ("-", "--", ":", (0, (8, 2, 1, 2, 1, 2)), (0, (2, 1)))


def setup_style(index: int) -> dict[str, Any]:
    """Colour, marker and line style of the ``index``-th setup of a figure."""
    return {
        "color": f"C{index % 10}",
        "marker": SETUP_MARKERS[index % len(SETUP_MARKERS)],
        "ls": SETUP_DASHES[index % len(SETUP_DASHES)],
    }


#: Settling band shading.
BAND_STYLE: dict[str, Any] = {"color": "tab:green", "alpha": 0.14, "lw": 0}
#: Words of a figure title that say the values are the paper's, and the paper's printed
#: initial angle and input bound (Appendix 1, line 6; Section 4) they stand for.
AS_PRINTED_WORDS = ("as printed",)
PRINTED_VALUES = {"x1_0_deg": paper.X1_0_DEG, "u_bound": paper.U_BOUND}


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


def sweep_words(metrics: pd.DataFrame) -> str:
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


def band_label(metrics: pd.DataFrame) -> str | None:
    """The legend entry of the x1 settling band, with how it is set, e.g. ``settling band
    ±0.0265 rad (2 % of |x₁(0)|)`` or ``settling band ±0.01 rad (absolute)``: setups with
    different initial angles or band rules have bands of different widths, and say why."""
    half = band_half_width(metrics)
    if half is None:
        return None
    row = metrics.iloc[0]
    if row["band_kind"] == "relative":
        how = f"{float(row['band_value']) * 100:g} % of |x₁(0)|"
    else:
        how = "absolute"
    return f"settling band ±{half:.3g} rad ({how})"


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
            changed.append(f"{col}={fmt(values[0])}")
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
            metrics[flag] = as_bool(metrics[flag])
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
        if primary == "q21" and is_number(value) and np.isfinite(value):
            label = f"{value / Q21_UNIT:g}"
        else:
            label = fmt(value)
        law = str(row["law"]) if "law" in row and isinstance(row["law"], str) else ""
        if law in BASELINE_LAWS:
            label += f" ({BASELINE_NOTE})"
        if extra:
            label += " (" + ", ".join(f"{c}={fmt(row[c])}" for c in extra) + ")"
        label += _status(row)
        signals = {n: group[n].to_numpy(dtype=float) for n in names}
        diverged = bool(row["diverged"]) if "diverged" in row else False
        curves.append(Curve(row["run_id"], label, group["k"].to_numpy(), signals, diverged, law))
    return curves


def bounds_of(metrics: pd.DataFrame) -> list[float]:
    if "u_bound" not in metrics.columns:
        return []
    values = pd.to_numeric(metrics["u_bound"], errors="coerce").to_numpy(dtype=float)
    return sorted({float(v) for v in values if np.isfinite(v)})
