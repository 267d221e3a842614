"""The reconstruction search's best set as a region, per-figure bests, and plausibility.

Used by :mod:`rwp.analyses.search`; everything here goes into ``results/search/`` under the
``region`` key of ``summary.json`` (plus the table ``ties.csv`` and the figure
``tie_map``).

Scoring (also stated in ``experiments/search.yaml``)
----------------------------------------------------
A grid point's score is the number of *observables* it reproduces. An observable is one
claim, or a group of claims listed together under ``observables`` in the config because
they measure the same quantity (``fig3_ioc_370ms`` "about 370 ms" and
``fig3_ioc_360ms_conclusion`` "about 360 ms" are both the IOC settling time of Fig. 3, one
curve): a group counts once, as reproduced when every claim in it is. Ties in the score
are broken by the fit (mean over the ``approx`` claims of ``|measured - published| /
tolerance``, capped at 10; smaller is better), then by grid order (the flat index of the
point; x1(0) ascending first). ``score_claims`` (every claim counted) is kept alongside.

``region`` keys (summary.json)
------------------------------
``scoring``
    ``{"score": str, "tie_break": str, "observables": [[claim ids], ...],
    "n_observables": int, "n_claims": int}``.
``joint``, ``fig2``, ``fig3``
    The best for both figures (all observables), for the Fig. 2 observables alone and for
    the Fig. 3 observables alone, each a dict:
    ``best_score`` (int), ``n_observables`` (int), ``n_ties`` (grid points with the best
    score), ``best_setup`` (setup_* values of the first after the tie-break; axes the
    figure does not use are left out), ``best_fit``, ``ranges`` (over the tie set:
    ``x1_0_deg`` [min, max], ``u_bound`` [min, max] with ``null`` = unsaturated,
    ``u_bound_unsaturated_in_ties`` bool, ``band`` list of "kind value" strings,
    ``fig3_q21`` sorted list, ``f_variant`` list, ``scaling`` list; the last three only
    where the figure uses the axis), ``n_cells`` (distinct (x1(0), U) cells in the tie set).
``printed_angle``
    Where x1(0) = 76 deg ranks: ``best_rank`` (best joint rank of any point at 76 deg,
    1 = first of all points), ``best_score`` there, ``n_points_with_higher_score`` (points
    anywhere scoring more), and ``as_printed_rank`` / ``as_printed_score`` (76 deg,
    |u| <= 10, eq. (6), printed scaling, q21 = 32e6, first band).
``plausibility``
    For the joint best setup, per law run (``ioc`` at each Fig. 2 q21, and the Fig. 3
    ``ioc``, ``lyapunov``, ``idapbc``): a list of dicts ``figure``, ``law``, ``q21``
    (IOC only), ``peak_abs_u``, ``u_bound`` (null = none), ``peak_over_printed_bound``
    (``peak_abs_u / printed_bound``), ``peak_abs_wheel_speed_rad_s``,
    ``final_wheel_speed_rad_s``, and the same two in rpm (``*_rpm``, rad/s x 60 / 2 pi);
    ``printed_bound`` (10); ``max_peak_abs_u``, ``max_abs_final_wheel_speed_rad_s`` and
    ``max_abs_final_wheel_speed_rpm`` over those runs.
``statement``
    One sentence for the report on the grid points (not the committed experiments).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from rwp.model import Plant
from rwp.sim import simulate

if TYPE_CHECKING:
    from matplotlib.figure import Figure

#: Axes (in grid order) each figure's claims depend on.
FIGURE_AXES = {
    "fig2": ("x1_0", "u_bound", "f_variant", "band"),
    "fig3": ("x1_0", "u_bound", "f_variant", "scaling", "fig3_q21", "band"),
}
RPM_PER_RAD_S = 60.0 / (2.0 * math.pi)


def observable_groups(claim_ids: Sequence[str], groups: Sequence[Sequence[str]]) -> list[list[str]]:
    """Each claim once: the configured groups (restricted to scored claims), then singletons."""
    scored = set(claim_ids)
    out, seen = [], set()
    for g in groups:
        members = [c for c in g if c in scored]
        if members:
            out.append(members)
            seen.update(members)
    out += [[c] for c in claim_ids if c not in seen]
    return out


def observable_score(
    flags: Mapping[str, np.ndarray], groups: Sequence[Sequence[str]]
) -> np.ndarray:
    """Number of groups whose claims all pass, at every grid point."""
    parts = [np.logical_and.reduce([np.asarray(flags[c]) for c in g]) for g in groups]
    return np.sum(np.broadcast_arrays(*parts), axis=0).astype(int)


def ranking(score: np.ndarray, fit: np.ndarray) -> np.ndarray:
    """Flat indices best first: score descending, fit ascending, then grid order."""
    s, f = score.ravel(), np.broadcast_to(fit, score.shape).ravel()
    return np.lexsort((np.arange(s.size), f, -s))


def json_scalar(v: Any) -> Any:
    """``v`` as a plain Python scalar for JSON: numpy scalars unwrapped, non-finite floats
    (an ``inf`` bound, unsaturated) as ``None``."""
    if isinstance(v, np.generic):
        v = v.item()
    if isinstance(v, float) and not math.isfinite(v):
        return None
    return v


def _ranges(grid, tie: np.ndarray, axes: Sequence[str]) -> dict[str, Any]:
    idx = np.nonzero(tie)
    x1 = grid.x1_0_deg[idx[0]]
    ub = grid.u_bound[idx[1]]
    fin = ub[np.isfinite(ub)]
    out: dict[str, Any] = {
        "x1_0_deg": [float(x1.min()), float(x1.max())],
        "u_bound": [float(fin.min()), float(fin.max())] if fin.size else [None, None],
        "u_bound_unsaturated_in_ties": bool((~np.isfinite(ub)).any()),
        "band": sorted({f"{grid.bands[i].kind} {grid.bands[i].value:g}" for i in idx[5]}),
    }
    if "fig3_q21" in axes:
        out["fig3_q21"] = sorted(float(q) for q in np.unique(grid.q21[idx[4]]))
    if "f_variant" in axes:
        out["f_variant"] = sorted({grid.f_variant[i] for i in idx[2]})
    if "scaling" in axes:
        out["scaling"] = sorted({grid.scaling[i] for i in idx[3]})
    return out


def best_of(
    grid, setup_columns, flags, fits, groups, figure: str | None,
    figures_of: Mapping[str, set[str]],
) -> tuple[dict[str, Any], np.ndarray, np.ndarray]:  # fmt: skip
    """Best score, tie set and best setup over the observables of one figure (None: both).

    ``fits`` maps an ``approx`` claim id to its capped fit array, ``figures_of`` a claim id
    to the figures it is about. Returns the summary dict, the tie mask and the ranking
    (flat indices).
    """
    if figure is None:
        chosen, axes = list(groups), FIGURE_AXES["fig3"]
    else:
        chosen = [g for g in groups if all(figure in figures_of[c] for c in g)]
        axes = FIGURE_AXES[figure]
    shape = grid.shape
    score = observable_score(flags, chosen) if chosen else np.zeros(shape, int)
    score = np.broadcast_to(score, shape)
    ids = [c for g in chosen for c in g if c in fits]
    fit = (
        np.mean([np.broadcast_to(fits[c], shape) for c in ids], axis=0) if ids else np.zeros(shape)
    )
    order = ranking(score, fit)
    best = int(order[0])
    tie = score == score.ravel()[best]
    setup = {k: json_scalar(v[0]) for k, v in setup_columns(grid, np.array([best])).items()}
    unused = {"fig2": ("setup_scaling", "setup_fig3_q21")}.get(figure or "", ())
    setup = {k: v for k, v in setup.items() if k not in unused}
    cells = np.unique(np.stack(np.nonzero(tie)[:2], axis=1), axis=0)
    return (
        {
            "best_score": int(score.ravel()[best]),
            "n_observables": len(chosen),
            "n_ties": int(tie.sum()),
            "best_setup": setup,
            "best_fit": float(np.broadcast_to(fit, shape).ravel()[best]),
            "ranges": _ranges(grid, tie, axes),
            "n_cells": int(len(cells)),
        },
        tie,
        order,
    )


def plausibility(cfg, setup: Mapping[str, Any], printed_bound: float = 10.0) -> dict[str, Any]:
    """Peak |u| and wheel speeds of the runs of one setup (see the module docstring)."""
    plant = cfg.plant.model_dump()
    x0 = np.array([[math.radians(setup["setup_x1_0_deg"]), 0.0]])
    bound = math.inf if setup["setup_u_bound"] is None else float(setup["setup_u_bound"])
    runs = [("fig2", "ioc", {"q21": q, "q22": cfg.q22}, {"f_variant": setup["setup_f_variant"]})
            for q in cfg.q21]  # fmt: skip
    runs += [
        ("fig3", "ioc", {"q21": setup["setup_fig3_q21"], "q22": cfg.q22},
         {"f_variant": setup["setup_f_variant"]}),
        ("fig3", "lyapunov", dict(cfg.lyapunov), {"scaling": setup["setup_scaling"]}),
        ("fig3", "idapbc", dict(cfg.idapbc), {"scaling": setup["setup_scaling"]}),
    ]  # fmt: skip
    rows = []
    for figure, law, params, options in runs:
        tr = simulate(law, x0, cfg.n_samples, backend="numpy", params=params, options=options,
                      plant=plant,
                      u_bound=bound)  # fmt: skip
        u, w = tr.u[0], tr.wheel_speed[0]
        peak_u = float(np.nanmax(np.abs(u)))
        peak_w, final_w = float(np.nanmax(np.abs(w))), float(w[-1])
        rows.append({
            "figure": figure, "law": law, "q21": params.get("q21") if law == "ioc" else None,
            "peak_abs_u": peak_u, "u_bound": json_scalar(bound),
            "peak_over_printed_bound": peak_u / printed_bound,
            "peak_abs_wheel_speed_rad_s": peak_w, "final_wheel_speed_rad_s": final_w,
            "peak_abs_wheel_speed_rpm": peak_w * RPM_PER_RAD_S,
            "final_wheel_speed_rpm": final_w * RPM_PER_RAD_S,
        })  # fmt: skip
    finals = [abs(r["final_wheel_speed_rad_s"]) for r in rows]
    return {
        "setup": dict(setup),
        "printed_bound": printed_bound,
        "runs": rows,
        "max_peak_abs_u": max(r["peak_abs_u"] for r in rows),
        "max_abs_final_wheel_speed_rad_s": max(finals),
        "max_abs_final_wheel_speed_rpm": max(finals) * RPM_PER_RAD_S,
    }


def region_summary(
    cfg, grid, setup_columns, claims, flags, fits, printed_flat: int
) -> tuple[dict[str, Any], pd.DataFrame, Figure, np.ndarray, np.ndarray]:
    """The ``region`` dict, the tie table, the tie-map figure, the joint score and ranking."""
    figures_of = {c.id: set(c.source.figure or []) for c in claims if c.id in flags}
    groups = observable_groups(list(flags), cfg.observables)
    best = {
        name: best_of(grid, setup_columns, flags, fits, groups, fig, figures_of)
        for name, fig in (("joint", None), ("fig2", "fig2"), ("fig3", "fig3"))
    }
    joint, tie, order = best["joint"]
    fig2, fig3 = best["fig2"][0], best["fig3"][0]
    score = np.broadcast_to(observable_score(flags, groups), grid.shape)
    rank = np.empty(score.size, dtype=np.int64)
    rank[order] = np.arange(1, score.size + 1)
    at76 = np.zeros(grid.shape, bool)
    i76 = np.flatnonzero(np.isclose(grid.x1_0_deg, 76.0))
    at76[i76] = True
    printed: dict[str, Any] = {"as_printed_rank": int(rank[printed_flat]),
                               "as_printed_score": int(score.ravel()[printed_flat])}  # fmt: skip
    if i76.size:
        best76 = int(rank.reshape(grid.shape)[at76].min())
        s76 = int(score[at76].max())
        printed.update({"best_rank": best76, "best_score": s76,
                        "n_points_with_higher_score": int((score > s76).sum())})  # fmt: skip
    else:
        printed.update({"best_rank": None, "best_score": None, "n_points_with_higher_score": None})
    flat_tie = np.flatnonzero(tie.ravel())
    ties = pd.DataFrame(setup_columns(grid, flat_tie))
    ties.insert(0, "rank", rank[flat_tie])
    ties = ties.sort_values("rank", kind="stable").reset_index(drop=True)
    ties["score"] = joint["best_score"]
    region: dict[str, Any] = {
        "scoring": {
            "score": "number of observables reproduced; a group of claims on one observable "
            "counts once, as reproduced when all its claims are",
            "tie_break": "fit (mean |measured - published| / tolerance over the approx claims, "
            "capped at 10; smaller first), then grid order",
            "observables": groups,
            "n_observables": len(groups),
            "n_claims": len(flags),
        },
        "joint": joint,
        "fig2": fig2,
        "fig3": fig3,
        "printed_angle": printed,
        "plausibility": plausibility(cfg, joint["best_setup"]),
    }
    r = joint["ranges"]
    region["statement"] = (
        f"{joint['n_ties']} grid points of the search tie at the best score "
        f"{joint['best_score']} of {len(groups)} observables, spanning x1(0) "
        f"{r['x1_0_deg'][0]:g}-{r['x1_0_deg'][1]:g} deg; grid points are candidate setups, "
        "not the committed experiments."
    )
    fig = tie_figure(grid, tie, Plant(**cfg.plant.model_dump()), joint, printed_flat)
    return region, ties, fig, score, order


def tie_figure(grid, tie: np.ndarray, plant: Plant, joint: Mapping[str, Any], printed_flat: int):
    """The tie set on the (x1(0), U) map: tied points per cell (over the other axes)."""
    from matplotlib.figure import Figure
    from matplotlib.image import NonUniformImage

    counts = tie.sum(axis=(2, 3, 4, 5)).astype(float)
    counts[counts == 0] = np.nan
    fig = Figure(figsize=(7.5, 4.8))
    fig.subplots_adjust(left=0.1, right=0.98, bottom=0.12, top=0.92)
    ax = fig.add_subplot()
    xs = np.arange(len(grid.u_bound))
    ys = grid.x1_0_deg
    half = (ys[1] - ys[0]) / 2 if len(ys) > 1 else 0.5
    extent = (-0.5, len(xs) - 0.5, float(ys[0] - half), float(ys[-1] + half))
    image = NonUniformImage(ax, interpolation="nearest", cmap="viridis", extent=extent)
    image.set_data(xs, ys, counts)
    ax.add_image(image)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    fig.colorbar(image, ax=ax, label="tied points in the cell (over f, scaling, q21, band)")
    finite = np.isfinite(grid.u_bound)
    limit = np.degrees([plant.holding_limit(u) for u in grid.u_bound[finite]])
    ax.plot(xs[finite], limit, color="0.3", lw=1.2, label="holding limit asin(bU/a)")
    best = joint["best_setup"]
    bx = (len(xs) - 1 if best["setup_u_bound"] is None
          else int(np.argmin(np.abs(grid.u_bound - best["setup_u_bound"]))))  # fmt: skip
    ax.plot(bx, best["setup_x1_0_deg"], "*", ms=12, color="red", label="rank 1")
    pi = np.unravel_index(printed_flat, grid.shape)
    ax.plot(pi[1], grid.x1_0_deg[pi[0]], "x", ms=9, color="red", label="as printed (76°, 10)")
    labels = [f"{u:g}" if np.isfinite(u) else "none" for u in grid.u_bound]
    step = max(1, len(labels) // 10)
    ax.set_xticks(xs[::step], labels[::step])
    ax.set_xlabel("saturation bound U")
    ax.set_ylabel("initial angle x1(0) (deg)")
    ax.set_title(f"Tie set at the best score ({joint['n_ties']} grid points)")
    ax.legend(loc="lower right", fontsize=8)
    return fig
