"""Reconstruction search: which reading of the open choices reproduces the published claims.

The paper leaves open (see ``experiments/deviations.yaml``): the initial angle against the
saturation bound (76 deg cannot be held with |u| <= 10), the first row of f (eq. (6) or
Appendix 1), the scaling of eqs. (34)-(35) (1/(Ts b) printed, 1/b in ref. [8]), which q21
Fig. 3 used, and the settling band. This analysis runs the whole grid of those readings and
scores every grid point against the Fig. 2 and Fig. 3 claims of ``experiments/claims.yaml``
with the same reductions and comparisons as ``rwp check`` (:mod:`rwp.claims.reduce`):

- Fig. 2 claims see the IOC eq. (33) sweep over the q21 values of Fig. 2 at one
  ``(x1(0), U, f variant, band)``;
- Fig. 3 claims see the IOC at one of those q21 values, and the Lyapunov eq. (34) and
  IDA-PBC eq. (35) laws at one scaling, at the same ``(x1(0), U, band)``.

Runs are simulated once per law and option by the compiled batch simulator, which gives
the settling time in every band of the grid from one simulation
(``rwp.sim.simulate`` with ``output="metrics"``; with trajectories for the x1 curves that the
"overlap" claim compares), in chunks mapped over the context's executor. Grid points are
ranked by the number of observables reproduced (claims grouped under ``observables`` in
the config measure one quantity and count once, as reproduced when all of them are), then
by closeness to the published numbers (mean of ``|measured - published| / tolerance`` over
the ``approx`` claims, capped at 10), then by grid order. The best set as a region, the
per-figure bests and the plausibility of the best setup are in ``summary.json`` under
``region`` (keys: :mod:`rwp.analyses.search_region`). The winners are found after the
fact: they are not what the authors ran. Times are compared in whole samples
(:mod:`rwp.analyses.search_samples`).

Files beside ``ranked.csv``, ``map.csv``, ``ties.csv`` and ``summary.json``:

- ``region.json``: ``joint_points``, ``fig2_points``, ``fig3_points`` (grid points of the
  main grid tied at the best joint, Fig. 2 and Fig. 3 score), ``observables``,
  ``best_score``, ``u_bound_unsaturated_in_ties`` and ``ranges`` (over the joint tie set:
  ``x1_0_deg``, ``u_bound`` as [lo, hi]; ``band``, ``fig3_q21``, ``f_variant``,
  ``scaling`` as sorted lists);
- with ``config.identifiability`` (:mod:`rwp.analyses.identifiability`):
  ``identifiability.csv`` (parameter, unit, lo, hi, best, closed, bound, note),
  ``profiles.csv`` (parameter, value, best_score, max_score, ties), ``tie_points.csv``
  (x1_0_deg, b_times_U, U, b, a, q21, f_variant, scaling, band, score, fit, stage),
  the same two tables at the printed a (``*_printed_a.csv``), the figure
  ``identifiability_profiles`` and ``best_guess.json`` (:mod:`rwp.analyses.best_guess`);
- the identified set measured to its edges (:mod:`rwp.analyses.identified_set`):
  ``identified_set.json`` (edges with their brackets and causes, the ridge, conditional
  intervals, a best guess that is a tie, shares, evidence, the free-a search apart, the
  fall rule varied; its fields in that module's docstring) and ``identified_cells.csv``
  (every cell scored at the printed a: x1_0_deg, b_times_U, b, U, a, score, tie).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import TYPE_CHECKING, Any

import numpy as np
import pandas as pd

from rwp.analyses import identifiability as ident
from rwp.analyses.best_guess import best_guess
from rwp.analyses.identified_set import measure_set
from rwp.analyses.registry import (
    AnalysisContext,
    AnalysisDef,
    AnalysisOutput,
    register,
)
from rwp.analyses.search_config import Grid, SearchConfig, build_grid, cost
from rwp.analyses.search_region import observable_groups, observable_score, region_summary
from rwp.analyses.search_samples import claim_passes
from rwp.claims.evaluate import load_claims
from rwp.claims.reduce import SelectionError, pair_difference, reduce_measure
from rwp.claims.schema import Claim
from rwp.metrics import Band
from rwp.model import Plant
from rwp.runs.executors import chunks
from rwp.runs.progress import Advance
from rwp.sim import simulate

if TYPE_CHECKING:
    from matplotlib.figure import Figure


#: Grid axes in array order; the ``setup_*`` columns of ``ranked.csv`` follow from them.
AXES = ("x1_0", "u_bound", "f_variant", "scaling", "fig3_q21", "band")
#: Group columns of the run frames, one integer code per axis.
CODES = {"x1_0": "ix", "u_bound": "ib", "f_variant": "if", "scaling": "isc",
         "fig3_q21": "iq", "band": "iband"}  # fmt: skip
FIG2_KEYS = ("ix", "ib", "if", "iband")
FIG3_KEYS = ("ix", "ib", "if", "isc", "iq", "iband")
FIT_CAP = 10.0


# ----------------------------------------------------------------------------- simulation


def _metrics_task(task: dict[str, Any]) -> list[dict[str, np.ndarray]]:
    """Metrics of one chunk of runs of one law, one dict per band (one simulation)."""
    return simulate(
        task["law"], task["x0"], task["n_samples"], output="metrics", params=task["params"],
        options=task["options"], plant=task["plant"], u_bound=task["u_bound"],
        bands=task["bands"], x2_band=task["x2_band"], fall_limit=task["fall_limit"],
    )  # fmt: skip


def _x1_task(task: dict[str, Any]) -> np.ndarray:
    """The x1 trajectories of one chunk of runs (for the overlap of two laws)."""
    traj = simulate(
        task["law"], task["x0"], task["n_samples"], params=task["params"],
        options=task["options"], plant=task["plant"], u_bound=task["u_bound"],
    )  # fmt: skip
    return traj.x1


def _runs(
    ctx: AnalysisContext, cfg: SearchConfig, grid: Grid, law: str, params: dict[str, Any],
    options: dict[str, str], codes: dict[str, np.ndarray], x1_curves: bool = False,
) -> tuple[pd.DataFrame, np.ndarray | None]:  # fmt: skip
    """Simulate runs of one law (chunked over the executor); one frame row per run x band."""
    ix, ib = codes["ix"], codes["ib"]
    n = len(ix)
    x0 = np.stack([np.radians(grid.x1_0_deg[ix]), np.zeros(n)], axis=1)
    bound = grid.bound(ix, ib)
    plant = grid.plant(cfg.plant.model_dump(), ix)
    x2_band = Band(cfg.x2_band.kind, cfg.x2_band.value)
    tasks = [
        {"law": law, "x0": x0[s], "n_samples": cfg.n_samples, "options": options,
         "params": {k: (v[s] if isinstance(v, np.ndarray) else v) for k, v in params.items()},
         "plant": {k: (v[s] if isinstance(v, np.ndarray) else v) for k, v in plant.items()},
         "u_bound": bound[s], "bands": grid.bands, "x2_band": x2_band,
         "fall_limit": math.radians(cfg.fall_limit_deg)}
        for s in chunks(n, cfg.chunk_size)
    ]  # fmt: skip
    results = ctx.executor.map(_metrics_task, tasks)
    frames = []
    for iband in range(len(grid.bands)):
        cols = {k: np.concatenate([r[iband][k] for r in results]) for k in results[0][iband]}
        frame = pd.DataFrame({**{k: v.astype(float) for k, v in codes.items()}, **cols})
        frame["iband"] = float(iband)
        frame["law"] = law
        frames.append(frame)
    curves = np.concatenate(ctx.executor.map(_x1_task, tasks)) if x1_curves else None
    return pd.concat(frames, ignore_index=True), curves


def simulate_grid(
    ctx: AnalysisContext, cfg: SearchConfig, grid: Grid, q_scale: float
) -> tuple[pd.DataFrame, pd.DataFrame, dict[str, np.ndarray]]:
    """Run frames for Fig. 2 (IOC) and Fig. 3 (IOC + comparators), and the overlap data.

    ``q_scale`` multiplies the IOC's q21 and q22 in the runs while the frames keep the
    grid's q21 as the runs' labels (the reading ``(b, U, q) -> (lam b, U/lam, q/lam^2)``
    of :mod:`rwp.analyses.identifiability`, with the figures' q21 labels as printed).

    Returns
    -------
    ioc : DataFrame
        IOC runs x bands, codes ``ix, ib, if, iq, iband``.
    comparators : DataFrame
        Lyapunov and IDA-PBC runs x bands, codes ``ix, ib, isc, iband``.
    overlap : dict
        ``ix, ib, isc`` codes, ``value`` (max |x1_Lyap - x1_IDA| / |x1(0)|) and ``n_fell``.
    """
    nx, nb = len(grid.x1_0_deg), len(grid.u_bound)
    ix, ib, iq = (a.ravel() for a in np.meshgrid(
        np.arange(nx), np.arange(nb), np.arange(len(grid.q21)), indexing="ij"))  # fmt: skip
    ioc = []
    for jf, variant in enumerate(grid.f_variant):
        codes = {"ix": ix, "ib": ib, "iq": iq, "if": np.full(ix.shape, jf)}
        params = {"q21": grid.q21[iq] * q_scale, "q22": cfg.q22 * q_scale}
        frame, _ = _runs(ctx, cfg, grid, "ioc", params, {"f_variant": variant}, codes)
        frame["q21"] = np.tile(grid.q21[iq], len(grid.bands)).astype(float)
        ioc.append(frame)
    cx, cb = (a.ravel() for a in np.meshgrid(np.arange(nx), np.arange(nb), indexing="ij"))
    comps: list[pd.DataFrame] = []
    overlap: dict[str, list[Any]] = {"ix": [], "ib": [], "isc": [], "value": [], "n_fell": []}
    for jsc, scaling in enumerate(grid.scaling):
        codes = {"ix": cx, "ib": cb, "isc": np.full(cx.shape, jsc)}
        curves: dict[str, Any] = {}
        comparators: list[tuple[str, Any]] = [("lyapunov", cfg.lyapunov), ("idapbc", cfg.idapbc)]
        for law, params in comparators:
            frame, curves[law] = _runs(
                ctx,
                cfg,
                grid,
                law,
                dict[str, Any](params),
                {"scaling": scaling},
                codes,
                x1_curves=True,
            )
            comps.append(frame)
        fell = [comps[-2]["fell"].to_numpy()[: len(cx)], comps[-1]["fell"].to_numpy()[: len(cx)]]
        overlap["ix"].append(cx)
        overlap["ib"].append(cb)
        overlap["isc"].append(codes["isc"])
        overlap["value"].append(pair_difference(curves["lyapunov"], curves["idapbc"]))
        overlap["n_fell"].append(fell[0].astype(int) + fell[1].astype(int))
    pairs = {k: np.concatenate(v) for k, v in overlap.items()}
    return pd.concat(ioc, ignore_index=True), pd.concat(comps, ignore_index=True), pairs


# ----------------------------------------------------------------------------- scoring


def _to_grid(result: pd.DataFrame, column: str, shape: tuple[int, ...], fill: Any) -> np.ndarray:
    """Spread a per-group column over the full grid, broadcasting the axes it lacks."""
    keys = [CODES[a] for a in AXES]
    used = [i for i, k in enumerate(keys) if k in result.columns]
    sub_shape = tuple(shape[i] if i in used else 1 for i in range(len(shape)))
    arr = np.full(sub_shape, fill)
    index = tuple(
        result[keys[i]].to_numpy().astype(int) if i in used else np.zeros(len(result), int)
        for i in range(len(shape))
    )
    arr[index] = result[column].to_numpy()
    return np.broadcast_to(arr, shape)


def score_claim(
    claim: Claim, ioc: pd.DataFrame, fig3: pd.DataFrame, overlap: dict[str, np.ndarray],
    shape: tuple[int, ...], Ts: float,
) -> tuple[np.ndarray, np.ndarray]:  # fmt: skip
    """Pass flags and measured values of one claim at every grid point.

    ``ioc`` holds the IOC runs (Fig. 2 claims), ``fig3`` the IOC and comparator runs
    (Fig. 3 claims), ``overlap`` the pair measure of the comparators' x1 curves. Times are
    compared in whole samples of ``Ts`` (:mod:`rwp.analyses.search_samples`).
    """
    figure = claim.source.figure or []
    measure = claim.measure
    if measure is None:
        raise ValueError(f"claim {claim.id}: a searched claim needs a measure")
    if measure.pair is not None:
        result = pd.DataFrame({k: v for k, v in overlap.items()})
    elif "fig2" in figure:
        result = reduce_measure(ioc, measure, FIG2_KEYS)
    else:
        result = reduce_measure(fig3, measure, FIG3_KEYS)
    value = pd.to_numeric(result["value"], errors="coerce").astype(float)
    raw = result["value"].to_numpy(object)
    ok = claim_passes(claim, raw if isinstance(claim.compare.value, bool) else value.to_numpy(), Ts)
    if claim.fallen_runs == "fail":
        ok &= result["n_fell"].to_numpy() == 0
    result = result.assign(_ok=ok, _value=value.to_numpy())
    return _to_grid(result, "_ok", shape, False), _to_grid(result, "_value", shape, np.nan)


def search_claims(claims: list[Claim], wanted: list[str] | None) -> list[Claim]:
    """The Fig. 2 and Fig. 3 claims scored (all, or those listed in the config)."""
    pool = [c for c in claims if c.source.kind in ("metrics", "trajectories")
            and c.source.figure and set(c.source.figure) & {"fig2", "fig3"}]  # fmt: skip
    if wanted is None:
        return pool
    by_id = {c.id: c for c in pool}
    missing = [w for w in wanted if w not in by_id]
    if missing:
        raise ValueError(f"config.claims: not Fig. 2/Fig. 3 claims: {missing}")
    return [by_id[w] for w in wanted]


def _fit(claim: Claim, values: np.ndarray) -> np.ndarray:
    """``|measured - published| / tolerance`` capped at :data:`FIT_CAP` (inf/NaN -> cap)."""
    c = claim.compare
    with np.errstate(invalid="ignore"):
        fit = np.abs(values - float(c.value)) / c.tolerance
    return np.where(np.isfinite(fit), np.minimum(fit, FIT_CAP), FIT_CAP)


def setup_columns(grid: Grid, flat: np.ndarray) -> dict[str, np.ndarray]:
    """The ``setup_*`` columns of grid points given by flat indices."""
    idx = np.unravel_index(flat, grid.shape)
    bands = grid.bands
    return {
        "setup_x1_0_deg": grid.x1_0_deg[idx[0]],
        "setup_u_bound": grid.bound(idx[0], idx[1]),
        "setup_f_variant": np.array(grid.f_variant)[idx[2]],
        "setup_scaling": np.array(grid.scaling)[idx[3]],
        "setup_fig3_q21": grid.q21[idx[4]],
        "setup_band_kind": np.array([b.kind for b in bands])[idx[5]],
        "setup_band_value": np.array([b.value for b in bands])[idx[5]],
    }


def _outer_edges(centres: np.ndarray) -> tuple[float, float]:
    """The outer cell edges of sorted cell centres (half a neighbour gap beyond each end)."""
    if len(centres) < 2:
        return float(centres[0]) - 0.5, float(centres[0]) + 0.5
    return (float(centres[0] - (centres[1] - centres[0]) / 2),
            float(centres[-1] + (centres[-1] - centres[-2]) / 2))  # fmt: skip


def _map_figure(
    grid: Grid, best: np.ndarray, n_claims: int, plant: Plant, printed: int, rank1: int
) -> Figure:
    """The (x1(0), U) map of the best score, the holding limit, the as-printed point
    (``printed``, a flat grid index: a cross) and the rank-1 point (``rank1``: a star)."""
    from matplotlib.figure import Figure
    from matplotlib.image import NonUniformImage

    fig = Figure(figsize=(7.5, 4.8))
    ax = fig.add_subplot()
    finite = np.isfinite(grid.u_bound)
    xs = np.arange(len(grid.u_bound))
    ys = grid.x1_0_deg
    # one image with a cell per grid point (the x1(0) axis is not evenly spaced), drawn
    # and written as one raster instead of a mesh of cells
    extent = (-0.5, len(xs) - 0.5, *_outer_edges(ys))
    image = NonUniformImage(ax, interpolation="nearest", cmap="viridis", extent=extent)
    image.set_data(xs, ys, best)
    image.set_clim(0, n_claims)
    ax.add_image(image)
    ax.set_xlim(extent[0], extent[1])
    ax.set_ylim(extent[2], extent[3])
    fig.colorbar(
        image, ax=ax, label=f"observables reproduced (best over the other axes, of {n_claims})"
    )
    limit = np.degrees([plant.holding_limit(u) for u in grid.u_bound[finite]])
    ax.plot(xs[finite], limit, color="white", lw=1.5, label="holding limit asin(bU/a)")
    styles: tuple[tuple[int, dict[str, Any], str], ...] = (
        (printed, {"marker": "x", "color": "red", "ms": 10, "mew": 2.2}, "as printed"),
        (rank1, {"marker": "*", "color": "orange", "ms": 14, "mec": "black"}, "rank 1"),
    )
    for index, style, label in styles:
        i_x1, i_u = np.unravel_index(index, grid.shape)[:2]
        where = f"{grid.x1_0_deg[i_x1]:g} deg, U = {labels_u(grid.u_bound[i_u])}"
        ax.plot([xs[i_u]], [ys[i_x1]], ls="none", label=f"{label} ({where})", **style)
    labels = [labels_u(u) for u in grid.u_bound]
    step = max(1, len(labels) // 10)
    ax.set_xticks(xs[::step], labels[::step])
    ax.set_xlabel("saturation bound U")
    ax.set_ylabel("initial angle x1(0) (deg)")
    if grid.x1_0_deg.max() > grid.x1_0_deg.min():
        ax.set_ylim(grid.x1_0_deg.min(), grid.x1_0_deg.max())
    ax.legend(loc="upper left", fontsize=8)
    ax.set_title("Reconstruction search: observables reproduced per (x1(0), U)")
    return fig


def labels_u(u: float) -> str:
    """A saturation bound as the map's axis writes it (``none``: no bound)."""
    return f"{u:g}" if np.isfinite(u) else "none"


@dataclass(frozen=True)
class Scored:
    """Every claim scored at every point of one grid (arrays of the grid's shape)."""

    flags: dict[str, np.ndarray]
    values: dict[str, np.ndarray]
    fits: dict[str, np.ndarray]
    skipped: dict[str, str]
    score_claims: np.ndarray
    fit: np.ndarray
    #: The comparator runs (Lyapunov, IDA-PBC) x bands, for their switching evidence.
    comparators: pd.DataFrame


def score_points(
    cfg: SearchConfig, grid: Grid, claims: list[Claim], ctx: AnalysisContext,
    q_scale: float = 1.0,
) -> Scored:  # fmt: skip
    """Simulate one grid (at ``cfg.plant``) and score every claim at every point
    (``q_scale``: see :func:`simulate_grid`)."""
    ioc, comps, overlap = simulate_grid(ctx, cfg, grid, q_scale)
    fig3 = pd.concat([ioc, comps], ignore_index=True)
    shape = grid.shape
    score_claims = np.zeros(shape, dtype=int)
    fit = np.zeros(shape)
    flags, values, skipped, fits = {}, {}, {}, {}
    for claim in claims:
        try:
            ok, val = score_claim(claim, ioc, fig3, overlap, shape, cfg.plant.Ts)
        except SelectionError as exc:
            skipped[claim.id] = str(exc)
            continue
        flags[claim.id], values[claim.id] = ok, val
        score_claims = score_claims + ok
        if claim.compare.op == "approx":
            fits[claim.id] = _fit(claim, val)
            fit = fit + fits[claim.id]
    fit = fit / max(len(fits), 1)
    return Scored(flags, values, fits, skipped, score_claims, fit, comps)


def run(cfg: SearchConfig, ctx: AnalysisContext) -> AnalysisOutput:
    """Simulate the grid, score every point against the claims, rank the points."""
    claims = search_claims(load_claims(ctx.spec_path.parent / "claims.yaml").claims, cfg.claims)
    grid = build_grid(cfg)
    steps = 1 if cfg.identifiability is None else 3
    with ctx.progress(steps, "search (main grid, identifiability stages, best guess)") as advance:
        return _run(cfg, ctx, claims, grid, advance)


def _run(
    cfg: SearchConfig, ctx: AnalysisContext, claims: list[Claim], grid: Grid, advance: Advance
) -> AnalysisOutput:
    """:func:`run` after the claims and the grid are known; ``advance(1)`` after the main
    grid is scored, after the identifiability stages and after the best guess."""
    scored = score_points(cfg, grid, claims, ctx)
    flags, values, fits, skipped = scored.flags, scored.values, scored.fits, scored.skipped
    score_claims, fit, shape = scored.score_claims, scored.fit, grid.shape
    printed = _printed_point(grid)
    region, ties, tie_fig, score, order = region_summary(
        cfg, grid, setup_columns, claims, flags, fits, printed
    )
    flat_score, flat_fit = score.ravel(), np.broadcast_to(fit, shape).ravel()
    top = order[: cfg.top]
    table = pd.DataFrame(setup_columns(grid, top))
    table.insert(0, "rank", np.arange(1, len(top) + 1))
    table["score"] = flat_score[top]
    table["n_observables"] = region["scoring"]["n_observables"]
    table["score_claims"] = score_claims.ravel()[top]
    table["n_claims"] = len(flags)
    table["fit"] = flat_fit[top]
    for cid in flags:
        table[f"pass_{cid}"] = flags[cid].ravel()[top]
    for cid in flags:
        table[f"value_{cid}"] = values[cid].ravel()[top]

    best_map = score.max(axis=(2, 3, 4, 5))
    map_table = pd.DataFrame({
        "x1_0_deg": np.repeat(grid.x1_0_deg, len(grid.u_bound)),
        "u_bound": np.tile(grid.u_bound, len(grid.x1_0_deg)),
        "best_score": best_map.ravel(),
        **{f"any_{cid}": flags[cid].any(axis=(2, 3, 4, 5)).ravel() for cid in flags},
    })  # fmt: skip
    summary = _summary(cfg, grid, claims, flags, score, flat_fit, top, skipped, printed)
    summary["region"] = region
    captions = {
        "ranked": (
            f"The {len(top)} best of {score.size} candidate setups, ranked by observables "
            f"reproduced (of {region['scoring']['n_observables']}; claims on one observable "
            "count once), then by closeness to the published numbers (fit), then grid "
            "order. Found after the fact by this search; not what the authors ran."
        ),
        "map": "Per (x1(0), U): the best score over the other axes, and which claims any "
               "setup there reproduces.",
        "search_map": (
            "Claims reproduced per initial angle and bound (best over f variant, scaling, "
            "Fig. 3 q21 and band), with the holding limit; cross: as printed; star: rank 1, "
            "found after the fact."
        ),
        "ties": "Every grid point tied at the best score, with its rank after the tie-break.",
        "tie_map": "The tie set on the (x1(0), U) map: tied grid points per cell (over the "
                   "f variant, scaling, Fig. 3 q21 and band); star: rank 1; cross: as printed.",
    }  # fmt: skip
    plant = Plant(**cfg.plant.model_dump())
    figures = {
        "search_map": _map_figure(
            grid, best_map, region["scoring"]["n_observables"], plant, printed, int(top[0])
        ),
        "tie_map": tie_fig,
    }
    tables = {"ranked": table, "map": map_table, "ties": ties}
    documents = {"region": region_document(region)}
    advance(1)
    if cfg.identifiability is not None:
        # the claims the main grid could score: the stages count the same observables
        scorable = [c for c in claims if c.id in flags]
        more = identify(cfg, scorable, ctx, grid, score, fit, advance)
        tables.update(more["tables"])
        figures.update(more["figures"])
        captions.update(more["captions"])
        summary["identifiability"] = more["summary"]
        documents["best_guess"] = more["best_guess"]
        documents["identified_set"] = more["identified_set"]
    return AnalysisOutput(
        tables=tables, figures=figures, summary=summary, captions=captions,
        documents=documents,
    )  # fmt: skip


def region_document(region: dict[str, Any]) -> dict[str, Any]:
    """region.json: the joint tie set beside the per-figure ones (main grid)."""
    joint = region["joint"]
    ranges = {k: v for k, v in joint["ranges"].items() if k != "u_bound_unsaturated_in_ties"}
    return {
        "joint_points": int(joint["n_ties"]),
        "fig2_points": int(region["fig2"]["n_ties"]),
        "fig3_points": int(region["fig3"]["n_ties"]),
        "observables": int(joint["n_observables"]),
        "best_score": int(joint["best_score"]),
        "u_bound_unsaturated_in_ties": bool(joint["ranges"]["u_bound_unsaturated_in_ties"]),
        "ranges": ranges,
    }


def identify(
    cfg: SearchConfig, claims: list[Claim], ctx: AnalysisContext, grid: Grid,
    score: np.ndarray, fit: np.ndarray, advance: Advance | None = None,
) -> dict[str, Any]:  # fmt: skip
    """The staged search over b, a and x1(0) to the physical domain
    (:mod:`rwp.analyses.identifiability`) and the best guess
    (:mod:`rwp.analyses.best_guess`); ``advance(1)`` after each of the two."""
    icfg = cfg.identifiability
    assert icfg is not None
    a0, b0 = cfg.plant.a, cfg.plant.b
    groups = observable_groups([c.id for c in claims], cfg.observables)
    everything = np.arange(int(np.prod(grid.shape)))
    main = ident.points_frame(setup_columns(grid, everything), score,
                              np.broadcast_to(fit, grid.shape), a0, b0, "main")  # fmt: skip

    # coarse to fine: the stages keep the f variants that reach the main grid's best score
    f_best = main.groupby("f_variant")["score"].max()
    variants = tuple(v for v in grid.f_variant if f_best.get(v) == f_best.max())

    block = len(variants) * len(grid.scaling) * len(grid.q21) * len(grid.bands)

    def score_cells(cells: list[ident.Cell], fall_limit_deg: float | None = None) -> pd.DataFrame:
        """Score cells ``(x1(0), a, b, U)`` in one stacked grid of one U per row (one
        simulation and scoring pass, nothing padded); ``block`` points per cell, in order;
        ``fall_limit_deg``: another fall rule than the config's."""
        x1, a_of, b_of, u = (np.array(column) for column in zip(*cells, strict=True))
        sgrid = Grid(x1, u[:1], variants, grid.scaling, grid.q21, grid.bands, a_of, b_of,
                     u[:, None])  # fmt: skip
        rule = cfg if fall_limit_deg is None else cfg.model_copy(
            update={"fall_limit_deg": fall_limit_deg})  # fmt: skip
        scored = score_points(rule, sgrid, claims, ctx)
        kept = [[c for c in g if c in scored.flags] for g in groups]
        score = np.broadcast_to(observable_score(scored.flags, [g for g in kept if g]),
                                sgrid.shape)  # fmt: skip
        missed = np.zeros(sgrid.shape, dtype=np.int64)
        for i, g in enumerate(kept):
            if g:
                ok = np.logical_and.reduce([np.broadcast_to(scored.flags[c], sgrid.shape)
                                            for c in g])  # fmt: skip
                missed = missed | (np.where(ok, 0, 1) << i)
        flat = np.arange(score.size)
        ix = np.unravel_index(flat, sgrid.shape)[0]
        frame = ident.points_frame(setup_columns(sgrid, flat), score,
                                   np.broadcast_to(scored.fit, sgrid.shape), a_of[ix],
                                   b_of[ix], "")  # fmt: skip
        frame["missed"] = missed.ravel()
        return frame

    score_stages = ident.CellMemo(score_cells, block)
    frames, records = ident.run_stages(icfg, a0, b0, main, score_stages)
    n_obs = len(groups)
    labels = {f"{b.kind} {b.value:g}": b for b in grid.bands}

    def rescore(point: pd.Series, q_scale: float) -> tuple[int, dict[str, float]]:
        """One setup re-scored (every claim's value), the IOC's q21 and q22 times
        ``q_scale`` (the q21 labels as the point's)."""
        U = float(point["U"])
        one = Grid(np.array([float(point["x1_0_deg"])]), np.array([U]),
                   (str(point["f_variant"]),), (str(point["scaling"]),), grid.q21,
                   (labels[str(point["band"])],), np.array([float(point["a"])]),
                   np.array([float(point["b"])]), np.array([[U]]))  # fmt: skip
        sc = score_points(cfg, one, claims, ctx, q_scale)
        iq = _nearest(grid.q21, float(point["q21"]))
        kept = [[c for c in g if c in sc.flags] for g in groups]
        s = np.broadcast_to(observable_score(sc.flags, [g for g in kept if g]), one.shape)
        values = {c: float(np.broadcast_to(v, one.shape)[0, 0, 0, 0, iq, 0])
                  for c, v in sc.values.items()}  # fmt: skip
        return int(s[0, 0, 0, 0, iq, 0]), values

    iset = measure_set(cfg, icfg, frames, score_cells, groups, a0, b0, claims, rescore)
    frames.append(iset.refined)
    if advance is not None:
        advance(1)
    out = ident.identified(frames, n_obs)
    at_a0 = ident.identified([f[f["a"] == a0] for f in frames if (f["a"] == a0).any()], n_obs)
    at_a0["intervals"] = at_a0["intervals"][at_a0["intervals"]["parameter"] != "a"]
    guess = best_guess(cfg, at_a0["intervals"], at_a0["ties"], out, at_a0)
    if advance is not None:
        advance(1)
    top, top0 = int(out["ties"]["score"].iloc[0]), int(at_a0["ties"]["score"].iloc[0])
    return {
        "tables": {
            "identifiability": out["intervals"],
            "profiles": out["profile"],
            "tie_points": out["ties"],
            "identifiability_printed_a": at_a0["intervals"],
            "profiles_printed_a": at_a0["profile"],
            "identified_cells": iset.cells,
        },  # fmt: skip
        "figures": {
            "identifiability_profiles": ident.profile_figure(out["profile"], at_a0["profile"], a0)
        },  # fmt: skip
        "captions": {
            "identifiability": "Per unknown: the range of its values among the setups tied "
            f"at the best score ({top} of {n_obs} observables) over every "
            "stage, whether the range closes, and what bounds it.",
            "identifiability_printed_a": "As identifiability, over the setups at the printed "
            f"a = {a0:g} (best score {top0} of {n_obs}).",
            "profiles": "Per unknown and value: the best score over the other unknowns.",
            "profiles_printed_a": f"As profiles, at the printed a = {a0:g}.",
            "identified_cells": "Every (x1(0), a, b, U) cell scored at the printed a (coarse "
            "stages and the edge refinement): its best score and whether it ties.",
            "tie_points": "Every setup tied at the best score over all stages, best fit "
            "first; found after the fact.",
            "identifiability_profiles": "Best score against each unknown, the others free "
            f"(solid), and at the printed a = {a0:g} (dashed).",
        },  # fmt: skip
        "summary": {
            "best_score": top,
            "best_score_printed_a": top0,
            "n_observables": n_obs,
            "n_tie_points": int(len(out["ties"])),
            "n_tie_points_printed_a": int(len(at_a0["ties"])),
            "stages": records,
            "f_variant_best_scores": {k: int(v) for k, v in f_best.items()},
            "stage_f_variants": list(variants),
            "n_points_scored": int(sum(len(f) for f in frames)),
            "b_limit": ident.B_LIMIT,
        },  # fmt: skip
        "best_guess": guess,
        "identified_set": iset.document,
    }


def _nearest(values: np.ndarray, target: float) -> int:
    return int(np.argmin(np.abs(values - target)))


def _printed_point(grid: Grid) -> int:
    """Flat index of the as-printed point (76 deg, |u| <= 10, eq. (6), printed scaling,
    q21 = 32e6, first band), or the nearest grid values."""
    return int(np.ravel_multi_index((
        _nearest(grid.x1_0_deg, 76.0), _nearest(grid.u_bound, 10.0),
        grid.f_variant.index("paper") if "paper" in grid.f_variant else 0,
        grid.scaling.index("printed") if "printed" in grid.scaling else 0,
        _nearest(grid.q21, 32e6), 0), grid.shape))  # fmt: skip


def _summary(cfg, grid, claims, flags, score, flat_fit, top, skipped, printed) -> dict[str, Any]:
    shape = grid.shape
    best = top[0]
    best_setup = {k: _plain(v[0]) for k, v in setup_columns(grid, np.array([best])).items()}
    n_runs = (
        len(grid.x1_0_deg)
        * len(grid.u_bound)
        * (len(grid.f_variant) * len(grid.q21) + 2 * len(grid.scaling))
    )
    per_claim = {}
    for claim in claims:
        if claim.id not in flags:
            continue
        ok = flags[claim.id]
        per_claim[claim.id] = {
            "points_reproducing": int(ok.sum()),
            "fraction_reproducing": float(ok.mean()),
            "reproduced_by_rank1": bool(ok.ravel()[best]),
        }
    never = [cid for cid, d in per_claim.items() if d["points_reproducing"] == 0]
    return {
        "grid_shape": dict(zip(AXES, map(int, shape), strict=True)),
        "n_points": int(score.size),
        "n_runs_simulated": int(n_runs),
        "n_simulations_with_bands": int(n_runs * len(grid.bands)),
        "n_samples": cfg.n_samples,
        "n_claims": len(flags),
        "n_observables": table_n_observables(flags, cfg),
        "claims": list(flags),
        "claims_not_scored": skipped,
        "best_score": int(score.ravel()[best]),
        "best_fit": float(flat_fit[best]),
        "n_points_with_best_score": int((score == score.ravel()[best]).sum()),
        "rank1_setup": best_setup,
        "as_printed_point": {
            **{k: _plain(v[0]) for k, v in setup_columns(grid, np.array([printed])).items()},
            "score": int(score.ravel()[printed]),
        },
        "per_claim": per_claim,
        "claims_never_reproduced": never,
        "statement": (
            "No grid point of the search reproduces: " + ", ".join(never)
            if never
            else "Every scored claim is reproduced by at least one grid point of the search "
            "(a candidate setup, not necessarily a committed experiment)."
        ),
        "note": "Found after the fact by the reconstruction search; not what the authors ran.",
    }


def table_n_observables(flags, cfg) -> int:
    """How many observables the score counts (``best_score`` is out of this number)."""
    return len(observable_groups(list(flags), cfg.observables))


def _plain(value: Any) -> Any:
    """JSON-friendly scalars (``inf`` bound -> ``None`` = unsaturated)."""
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


register(
    AnalysisDef(
        name="search",
        config_model=SearchConfig,
        run=run,
        description="Reconstruction search over the readings the paper leaves open",
        input_files=("claims.yaml",),
        cost=cost,
    )
)
