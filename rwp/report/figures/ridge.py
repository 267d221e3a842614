"""The tie set of the search in the plane where it is a ridge: x1(0) against b U at the
printed a (``results/search/identified_cells.csv``: every scored cell and whether it ties),
with the holding limit ``asin(b U / a)`` (no input holds the bar above it), the ridge's
fitted line, the measured edges and the best guess (``identified_set.json``). No file, no
figure."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path

import numpy as np
from matplotlib.figure import Figure

from rwp.report.figures.base import Comparison
from rwp.report.figures.curves import as_bool
from rwp.report.figures.panels import figure_title, legend_right
from rwp.report.results import result_csv, result_json
from rwp.style import MAX_WIDTH_INCHES

KEY = "identified_ridge"
SEARCH_DIR = "search"
CELLS_FILE = "identified_cells.csv"
SET_FILE = "identified_set.json"
REQUIRED = ("x1_0_deg", "b_times_U", "a", "tie")


def ridge_figure(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """x1(0) against b U at the printed a: tied cells, untied cells, the holding limit, the
    ridge's line, the edges and the best guess (None without the files)."""
    # both verified against the search's manifest: a file edited after the run is refused
    cells = result_csv(results_root, f"{SEARCH_DIR}/{CELLS_FILE}")
    doc = result_json(results_root, f"{SEARCH_DIR}/{SET_FILE}")
    if cells is None or doc is None or cells.empty or any(c not in cells for c in REQUIRED):
        return None
    tie = as_bool(cells["tie"])
    a0 = float(doc.get("printed_a", cells["a"].iloc[0]))
    fig = Figure(figsize=(MAX_WIDTH_INCHES, 4.2))
    ax = fig.add_axes((0.08, 0.13, 0.6, 0.75))
    x, y = cells["b_times_U"].to_numpy(float), cells["x1_0_deg"].to_numpy(float)
    near = np.isfinite(x) & (x < 3 * a0)
    score = cells["score"].to_numpy(float) if "score" in cells else np.zeros(len(cells))
    below = doc.get("level_below") or {}
    under = near & ~tie & (score >= below["level"]) if below else np.zeros(len(x), bool)
    rest = near & ~tie & ~under
    ax.plot(x[rest], y[rest], ".", ms=2, color="0.75", label="scored, not tied")
    if under.any():
        ax.plot(x[under], y[under], "o", ms=3, color="tab:orange",
                label=f"at {below['level']} (the coarse stages' best)")  # fmt: skip
    ax.plot(x[near & tie], y[near & tie], "o", ms=3.5, color="tab:red",
            label=f"tied ({int(tie.sum())} cells, any b, q21, band)")  # fmt: skip
    bu = np.linspace(max(1.0, float(np.nanmin(x[near]))), float(np.nanmax(x[near])), 300)
    ax.plot(bu, np.degrees(np.arcsin(np.minimum(bu / a0, 1.0))), color="0.2", lw=1.4,
            label=f"holding limit asin(b·U/a), a = {a0:g}")  # fmt: skip
    shape = below.get("ridge") if below else doc.get("ridge", {})
    lin = (shape or {}).get("linear")
    if lin:
        ax.plot(
            bu,
            lin["intercept_deg"] + lin["slope_deg_per_b_times_U"] * bu,
            "--",
            color="tab:blue",
            lw=1.0,
            label=f"ridge fit ({lin['residual_lo']:+.0f} to {lin['residual_hi']:+.0f}°)",
        )
    edges = doc.get("edges", {})
    for p, axis_line in (("x1_0_deg", ax.axhline), ("b_times_U", ax.axvline)):
        e = edges.get(p)
        if e:
            for side in ("lo", "hi"):
                if e.get(side) is not None:
                    axis_line(e[side], color="tab:green", lw=0.8, ls=":")
    guess = doc.get("best_guess", {}).get("point")
    if guess:
        ax.plot([guess["b_times_U"]], [guess["x1_0_deg"]], "*", ms=13, color="orange",
                mec="black", label="best guess (a tie)")  # fmt: skip
    ax.set_xlabel("b·U (rad/s²)")
    ax.set_ylabel("initial angle x₁(0) (°)")
    ax.set_ylim(0, min(180.0, float(np.nanmax(y)) + 5))
    ax.grid(True, lw=0.4, alpha=0.6)
    handles, labels = ax.get_legend_handles_labels()
    legend_right(ax, handles, labels, 30, frame=False)
    title = "The tie set at the printed a in (b·U, x₁(0))"
    figure_title(fig, title)
    caption = (
        f"Every cell the search scored at the printed a = {a0:g} "
        "(results/search/identified_cells.csv), red where it ties at the best score over the "
        "other readings, orange at the coarse stages' best where the refinement beat it; "
        "black: the holding limit; dashed: the straight line fitted through the wider of "
        "the two sets (identified_set.json ridge); dotted green: the measured edges of "
        "x₁(0) and b·U "
        "(identified_set.json); star: the best guess. Found after the fact; not what the "
        "authors ran."
    )
    return Comparison(KEY, fig, caption, ("search",), title)


def inputs(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    """The files :func:`ridge_figure` reads."""
    folder = Path(results_root) / SEARCH_DIR
    return [folder / CELLS_FILE, folder / SET_FILE]


def needs(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    """The files without which there is no figure."""
    return inputs(results_root, experiments_dir, names)
