"""The reconstruction search's map with the printed point on it: per initial angle x1(0)
and bound U, the most observables any setup there reproduces (``results/search/map.csv``),
the holding limit asin(bU/a) of the search's plant, the paper's printed point (76°,
|u| ≤ 10; ``summary.json`` ``as_printed_point``, else :mod:`rwp.paper`) and the best
point (``rank1_setup``)."""

from __future__ import annotations

from collections.abc import Collection, Sequence
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
from matplotlib import patheffects
from matplotlib.figure import Figure
from matplotlib.image import NonUniformImage

from rwp import paper
from rwp.model import Plant
from rwp.report.figures.base import Comparison
from rwp.style import TEXT_PT

KEY = "search_map"
SEARCH_DIR = "search"
FILES = ("map.csv", "summary.json", "provenance.json")
SIZE = (9.0, 5.0)
PRINTED_LABEL = "as printed"
BEST_LABEL = "best point of the main grid (rank 1)"
PRINTED_STYLE: dict[str, Any] = {"marker": "X", "ms": 11, "color": "red", "mec": "white"}
BEST_STYLE: dict[str, Any] = {"marker": "*", "ms": 14, "color": "white", "mec": "black"}


def _read_json(results_root: Path, relative: str) -> dict[str, Any]:
    from rwp.report.results import result_json  # verified through the door

    return result_json(results_root, relative) or {}


def search_plant(provenance: dict[str, Any]) -> Plant:
    """The plant the search ran (``provenance.json`` spec.config.plant), else the paper's."""
    found = provenance.get("spec", {}).get("config", {}).get("plant", {})
    keys = {k: float(v) for k, v in found.items() if k in ("a", "b", "c", "Ts")}
    return Plant(**keys)


def printed_point(summary: dict[str, Any]) -> tuple[float, float]:
    """``(x1_0_deg, u_bound)`` of the printed setup: the search's own, else the paper's."""
    point = summary.get("as_printed_point") or {}
    x1 = point.get("setup_x1_0_deg", paper.X1_0_DEG)
    u = point.get("setup_u_bound", paper.U_BOUND)
    return float(x1), float(u)


def _edges(centres: np.ndarray) -> tuple[float, float]:
    if len(centres) < 2:
        return float(centres[0]) - 0.5, float(centres[0]) + 0.5
    return (
        float(centres[0] - (centres[1] - centres[0]) / 2),
        float(centres[-1] + (centres[-1] - centres[-2]) / 2),
    )


def _column(bounds: np.ndarray, value: float) -> float:
    """Position on the map's x axis (one column per bound, in order) of bound ``value``."""
    if not np.isfinite(value):
        return (
            float(np.flatnonzero(~np.isfinite(bounds))[0])
            if (~np.isfinite(bounds)).any()
            else np.nan
        )
    finite = np.flatnonzero(np.isfinite(bounds))
    return float(finite[np.argmin(np.abs(bounds[finite] - value))])


def map_figure(
    table: pd.DataFrame,
    n_observables: int,
    plant: Plant,
    printed: tuple[float, float],
    best: tuple[float, float] | None = None,
) -> Figure:
    """The map of ``table`` (``x1_0_deg, u_bound, best_score`` per cell) with the holding
    limit, the printed point and the best point; the legend below the axes."""
    xs = np.array(sorted(table["u_bound"].astype(float).unique(), key=lambda u: (np.isinf(u), u)))
    ys = np.sort(table["x1_0_deg"].astype(float).unique())
    grid = table.pivot_table(
        index="x1_0_deg", columns="u_bound", values="best_score", aggfunc="max"
    )
    grid = grid.reindex(index=ys, columns=xs)
    fig = Figure(figsize=SIZE)
    ax = fig.add_axes((0.09, 0.25, 0.72, 0.67))
    cax = fig.add_axes((0.84, 0.25, 0.025, 0.67))
    cols = np.arange(len(xs), dtype=float)
    extent = (-0.5, len(xs) - 0.5, *_edges(ys))
    image = NonUniformImage(ax, interpolation="nearest", cmap="viridis", extent=extent)
    image.set_data(cols, ys, grid.to_numpy(dtype=float))
    image.set_clim(0, n_observables)
    ax.add_image(image)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    fig.colorbar(image, cax=cax, label=f"observables reproduced (of {n_observables})")
    finite = np.isfinite(xs)
    limit = np.degrees([plant.holding_limit(u) for u in xs[finite]])
    ax.plot(
        cols[finite],
        limit,
        color="white",
        lw=1.5,
        path_effects=[patheffects.withStroke(linewidth=3.0, foreground="black")],
        label="holding limit asin(bU/a)",
    )
    x1, u = printed
    ax.plot(
        [_column(xs, u)],
        [x1],
        ls="none",
        label=f"{PRINTED_LABEL}: x₁(0) = {x1:g}°, |u| ≤ {u:g}",
        **PRINTED_STYLE,
    )
    if best is not None:
        ax.plot(
            [_column(xs, best[1])],
            [best[0]],
            ls="none",
            label=f"{BEST_LABEL}: x₁(0) = {best[0]:g}°, |u| ≤ {best[1]:g}",
            **BEST_STYLE,
        )
    labels = [f"{v:g}" if np.isfinite(v) else "none" for v in xs]
    step = max(1, len(labels) // 10)
    ax.set_xticks(cols[::step], labels[::step])
    ax.set_xlabel("saturation bound U")
    ax.set_ylabel("initial angle x₁(0) [deg]")
    ax.set_title(
        "Observables reproduced per (x₁(0), U), best over the other axes", fontsize=TEXT_PT + 3
    )
    ax.legend(
        fontsize=TEXT_PT + 1, loc="upper left", bbox_to_anchor=(0.0, -0.14), ncol=2, frameon=False
    )
    return fig


def search_map(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """The search map of ``results_root/search/`` (None where ``map.csv`` is absent)."""
    from rwp.report.results import result_csv  # verified through the door

    table = result_csv(results_root, f"{SEARCH_DIR}/map.csv")
    columns = {"x1_0_deg", "u_bound", "best_score"}
    if table is None or table.empty or not columns <= set(table.columns):
        return None
    summary = _read_json(results_root, f"{SEARCH_DIR}/summary.json")
    n = int(summary.get("n_observables") or table["best_score"].max())
    rank1 = summary.get("rank1_setup") or {}
    best = (
        (float(rank1["setup_x1_0_deg"]), float(rank1["setup_u_bound"]))
        if {"setup_x1_0_deg", "setup_u_bound"} <= set(rank1)
        else None
    )
    printed = printed_point(summary)
    plant = search_plant(_read_json(results_root, f"{SEARCH_DIR}/provenance.json"))
    fig = map_figure(table, n, plant, printed, best)
    score = (summary.get("as_printed_point") or {}).get("score")
    caption = (
        "The reconstruction search (results/search/map.csv): per initial angle and bound, the "
        "most observables any setup there reproduces, over the f variant, scaling, Fig. 3 "
        f"q21 and band. Cross: the printed point ({printed[0]:g}°, |u| ≤ {printed[1]:g})"
        + (f", which reproduces {score} of {n}" if score is not None else "")
        + "; star: the best point of the main grid, before its edges are refined "
        "(summary.json rank1_setup; the source of the setups called reconstructed, not the "
        "best guess); white line: the holding limit "
        "asin(bU/a), above which no input |u| ≤ U holds the bar. Found after the fact; not "
        "what the authors ran."
    )
    return Comparison(KEY, fig, caption, ("search",), "Reconstruction search map")


def inputs(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    """The files :func:`search_map` reads."""
    return [Path(results_root) / SEARCH_DIR / name for name in FILES]


def needs(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    """The file without which there is no figure."""
    return [Path(results_root) / SEARCH_DIR / "map.csv"]
