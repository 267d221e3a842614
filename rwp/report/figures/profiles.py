"""The profile of each unknown the reconstruction search identifies: the best score over
the other unknowns against the unknown's value (``results/search/profiles.csv``:
``parameter, value, best_score, max_score, ties``), one panel per parameter, with the
identified interval and how it is bounded (``identifiability.csv``: ``parameter, unit, lo,
hi, best, closed, bound``) where that file is present. No file, no figure."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib.axes import Axes
from matplotlib.figure import Figure

from rwp.report.figures.base import Comparison
from rwp.report.figures.curves import as_bool
from rwp.report.figures.panels import figure_title, legend_right
from rwp.style import MAX_WIDTH_INCHES, TEXT_PT

KEY = "profiles"
SEARCH_DIR = "search"
PROFILES_FILE = "profiles.csv"
IDENTIFIABILITY_FILE = "identifiability.csv"
REQUIRED = ("parameter", "value", "best_score", "max_score", "ties")
#: Panels per row, and inches per row of panels.
COLUMNS, ROW_INCHES = 2, 2.7
#: Key prefix and panel width in inches of a parameter's figure of its own.
KEY_ONE, PW_ALONE = "profile", 4.0
INTERVAL_STYLE: dict[str, Any] = {"color": "tab:green", "alpha": 0.18, "lw": 0}


def _interval(ident: pd.DataFrame | None, parameter: str) -> pd.Series | None:
    if ident is None or "parameter" not in ident.columns:
        return None
    rows = ident[ident["parameter"].astype(str) == parameter]
    return rows.iloc[0] if len(rows) else None


def _number(value: object) -> float:
    number = pd.to_numeric(pd.Series([value]), errors="coerce").iloc[0]
    return float(number)


def _panel(ax: Axes, rows: pd.DataFrame, parameter: str, interval: pd.Series | None) -> None:
    values = pd.to_numeric(rows["value"], errors="coerce")
    numeric = bool(values.notna().all())
    if numeric:
        order = np.argsort(values.to_numpy(dtype=float), kind="stable")
        rows = rows.iloc[order]
        x = values.to_numpy(dtype=float)[order]
    else:
        x = np.arange(len(rows), dtype=float)
        ax.set_xticks(x, rows["value"].astype(str).tolist())
    score = pd.to_numeric(rows["best_score"], errors="coerce").to_numpy(dtype=float)
    top = float(pd.to_numeric(rows["max_score"], errors="coerce").max())
    ties = as_bool(rows["ties"])
    ax.plot(x, score, "-", color="tab:blue", lw=1.2, marker="o", ms=3, label="best score")
    ax.plot(x[ties], score[ties], "o", color="tab:red", ms=5, label="tied at the best")
    if np.isfinite(top):
        ax.axhline(top, color="0.4", lw=0.9, ls="--", label=f"most possible ({top:g})")
    unit = ""
    if interval is not None and numeric:
        lo, hi = _number(interval.get("lo")), _number(interval.get("hi"))
        unit = str(interval.get("unit", "") or "")
        if np.isfinite(lo) and np.isfinite(hi):
            bound = str(interval.get("bound", "") or "")
            ax.axvspan(
                lo, hi, label=f"identified: {lo:.3g} to {hi:.3g} ({bound})", **INTERVAL_STYLE
            )
        best = _number(interval.get("best"))
        if np.isfinite(best):
            ax.axvline(best, color="tab:green", lw=1.2, label=f"best value {best:.3g}")
    ax.set_title(parameter + (f" [{unit}]" if unit and unit != "nan" else ""), fontsize=TEXT_PT + 2)
    ax.set_xlabel(parameter)
    ax.set_ylabel("best score")
    ax.grid(True, lw=0.4, alpha=0.6)
    if np.isfinite(top):
        ax.set_ylim(min(0.0, float(np.nanmin(score)) if score.size else 0.0), top * 1.08 + 0.5)
    handles, labels = ax.get_legend_handles_labels()
    legend_right(ax, handles, labels, 24, frame=False)


def read_profiles(results_root: Path) -> tuple[pd.DataFrame, pd.DataFrame | None] | None:
    """``profiles.csv`` (and ``identifiability.csv`` or None), or None where the profiles
    are absent or lack a column of :data:`REQUIRED`."""
    from rwp.report.results import result_csv  # verified through the door

    profiles = result_csv(results_root, f"{SEARCH_DIR}/{PROFILES_FILE}")
    if profiles is None or profiles.empty or any(c not in profiles.columns for c in REQUIRED):
        return None
    ident = result_csv(results_root, f"{SEARCH_DIR}/{IDENTIFIABILITY_FILE}")
    return profiles, ident


def _caption(ident: pd.DataFrame | None, what: str) -> str:
    return (
        f"{what} (results/search/profiles.csv; the free-a search: a moves too, off its "
        "printed value): the best score over every other unknown against its value; red: "
        "values tied at the best score; dashed: the most observables there are."
        + (
            " Shaded: the identified interval and what bounds it (identifiability.csv)."
            if ident is not None
            else ""
        )
        + " A flat top means the data do not pin the unknown down there."
    )


def _parameters(profiles: pd.DataFrame) -> list[str]:
    return list(dict.fromkeys(profiles["parameter"].astype(str)))


def _mine(profiles: pd.DataFrame, parameter: str) -> pd.DataFrame:
    return profiles[profiles["parameter"].astype(str) == parameter]


def profiles_figure(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """One panel per parameter of ``profiles.csv``, in file order (None without it)."""
    read = read_profiles(results_root)
    if read is None:
        return None
    profiles, ident = read
    parameters = _parameters(profiles)
    rows = -(-len(parameters) // COLUMNS)
    height = 0.55 + rows * ROW_INCHES
    fig = Figure(figsize=(MAX_WIDTH_INCHES, height))
    pw, gap, left = 2.45, 2.55, 0.65
    for i, parameter in enumerate(parameters):
        r, c = divmod(i, COLUMNS)
        ax = fig.add_axes(
            (
                (left + c * (pw + gap)) / MAX_WIDTH_INCHES,
                (height - 0.45 - (r + 1) * ROW_INCHES + 0.55) / height,
                pw / MAX_WIDTH_INCHES,
                (ROW_INCHES - 0.95) / height,
            )
        )
        _panel(ax, _mine(profiles, parameter), parameter, _interval(ident, parameter))
    title = "What the search pins down: the profile of each unknown"
    figure_title(fig, title)
    return Comparison(KEY, fig, _caption(ident, "Per unknown of the search"), ("search",), title)


def profile_figures(results_root: Path) -> list[Comparison]:
    """A figure of its own per parameter of ``profiles.csv`` (key ``profile_<parameter>``),
    for pages that show one unknown at a time; empty without the file."""
    read = read_profiles(results_root)
    if read is None:
        return []
    profiles, ident = read
    out = []
    for parameter in _parameters(profiles):
        fig = Figure(figsize=(PW_ALONE + 3.0, ROW_INCHES + 0.4))
        width, height = fig.get_size_inches()
        ax = fig.add_axes((0.75 / width, 0.55 / height, PW_ALONE / width, 1 - 1.05 / height))
        _panel(ax, _mine(profiles, parameter), parameter, _interval(ident, parameter))
        title = f"Profile of {parameter}"
        caption = _caption(ident, f"The profile of {parameter}")
        out.append(Comparison(f"{KEY_ONE}_{parameter}", fig, caption, ("search",), title))
    return out


def inputs(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    """The files :func:`profiles_figure` reads."""
    folder = Path(results_root) / SEARCH_DIR
    return [folder / PROFILES_FILE, folder / IDENTIFIABILITY_FILE]


def needs(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    """The file without which there is no figure."""
    return [Path(results_root) / SEARCH_DIR / PROFILES_FILE]
