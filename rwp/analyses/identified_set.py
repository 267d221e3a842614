"""The identified set of the search, measured to its edges (``identified_set.json``).

After the coarse stages (:mod:`rwp.analyses.identifiability`), every stated range is
measured at its edges (:mod:`rwp.analyses.edges`), the shape of the tie set is fitted, and
a best guess that is itself a tie is chosen by a stated principle and re-scored. Found
after the fact by the search: not what the authors ran.

``identified_set.json`` (every number the report states about the set)
-----------------------------------------------------------------------
``level``, ``level_free_a``, ``n_observables``
    The tie score at the printed a, and over every a (the free-a search).
``edges`` / ``edges_free_a``
    ``{parameter: {lo, lo_bracket, hi, hi_bracket, resolution, lo_cause, hi_cause,
    lo_missed, hi_missed, closed}}`` at the printed a (x1_0_deg, b_times_U, b) and with a
    free (x1_0_deg, b_times_U and a). ``lo``/``hi``: the extreme tied values;
    ``*_bracket``: the value beyond that scores less (``null``: none, the edge is a
    rule's); ``resolution``: the bracket width the refinement reached at most (ln of a
    ratio for b and a); ``*_cause``: ``observable``
    (``*_missed``: the observables the non-tie misses that the tie keeps), ``fall rule``,
    ``physical domain``, ``grid limit`` or ``in pieces`` (:mod:`rwp.analyses.edges`);
    ``closed``: both edges bracketed.
``ridge``
    The shape of the tie set at the printed a in the (x1(0), b U) plane, over its tied
    cells: ``n_cells`` (of them ``n_unbounded`` at U = inf, left out of ``linear`` and
    ``principal``: they have no place along b U); ``combination`` (the tested physical coordinate,
    ``x1(0) - asin(b U / a)`` in deg: how far under the holding limit the start lies);
    ``fit`` ({``median``, ``lo``, ``hi``} of that coordinate, deg); ``spread`` (its range,
    ``hi - lo``, against the spread of x1(0) itself, ``x1_spread``);
    ``linear`` (x1(0) against b U: ``slope_deg_per_b_times_U``, ``intercept_deg``,
    ``residual_lo``/``residual_hi``/``residual_sd`` in deg: the ridge's width across);
    ``principal`` (principal directions of the tied cells in (x1(0) deg, b U / a x 100):
    ``direction`` of the long axis, ``sd_along``, ``sd_across``); ``r2_holding`` and
    ``r2_linear``: the share of the variance of x1(0) that the holding curve
    ``asin(b U / a)`` and a straight line in b U explain.
``level_below``
    Where a refined cell at the printed a scores above the coarse stages' best, the set
    at that coarse best, as measured before (``level``, ``edges``, ``ridge``,
    ``conditional``, ``fall_rule``: the same fields, the fall rule varied at that level);
    null otherwise.
``conditional``
    A list of ``{given, parameter, lo, lo_bracket, hi, hi_bracket, resolution, ties,
    statement}``: one parameter's tied range with the others held at printed values.
``best_guess``
    ``principle``; ``point`` (x1_0_deg, a, b, U, b_times_U, q21, f_variant, scaling, band,
    changed: the printed values it changes); ``score`` (its re-score) and ``ties``;
    ``readings``: each ``{name, statement, b, U, q21, q22, score, ties,
    wheel_peak_rpm_c_fixed, wheel_peak_rpm_c_over_b_fixed, u_peak}``.
``supports``
    Per discrete reading (scaling, f_variant, q21, band, b) of the tie points at the
    printed a: ``{value: count}`` and ``n`` (tie points).
``evidence``
    ``n_points_scored``, ``n_tie_points``, ``share_tied`` (at the printed a, over every
    point the search scored), ``main_grid_share_tied``, ``random_point_score`` (mean and
    median score of a point of the main grid, drawn uniformly), ``printed_point_score``.
``free_a``
    ``{level, a_lo, a_hi, a_lo_bracket, a_hi_bracket, knife_edge}``: the free-a set,
    labelled apart; ``knife_edge`` true where a's tied range is within 10 % of its best a.
``fall_rule``
    The fall rule as an arbitrary choice: ``rule`` (the replication's, |x1| > 90 deg) and
    ``alternative`` (|x1| > 180 deg); under the alternative, over the tie cells at the
    printed a and coarse starts beyond 90 deg: ``level``, ``n_tie_cells`` (of the
    replication's ``n_tie_cells_rule``), ``n_still_tied`` (the replication's tie cells that
    tie under it), ``ties_above_90`` and ``x1_0_hi`` (its measured upper edge of x1(0):
    ``hi``, ``hi_bracket``, ``hi_cause``, ``resolution``).
``knife_edges``
    At the best guess: claims whose measured value lies within 5 % of their tolerance (or
    threshold) of the pass/fail edge: ``{claim, value, threshold, margin}``.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd

from rwp import paper
from rwp.analyses import edges as E
from rwp.analyses.identifiability import B_LIMIT, X1_DOMAIN_DEG
from rwp.analyses.search_region import json_scalar

#: The fraction of a claim's tolerance (or threshold) within which a pass is a knife edge.
KNIFE = 0.05
#: A tied a range narrower than this fraction of its best a is a knife edge in a.
KNIFE_A = 0.10
#: The other fall rule scored: the bar has fallen only past the hanging position, so no
#: start below 180 deg counts as fallen at k = 0 (against the replication's 90 deg).
ALT_FALL_DEG = 180.0
PRINCIPLE = ("Change as few printed values as the data force: among the tie points at the "
             "printed a, the fewest changes of x1(0) = 76 deg, b = 1.08, |u| <= 10, "
             "q21 = 32e6, eq. (6) and 1/(Ts b); then the best fit.")  # fmt: skip


def axes(x1_step: float, bu_step: float) -> dict[str, E.Axis]:
    """The refined parameters (resolutions: x1(0) 1 deg, b U 1 rad/s^2, b and a as ratios
    1.1 and 1.01)."""
    return {
        "x1_0_deg": E.Axis("x1_0_deg", x1_step, 1.0, hi=X1_DOMAIN_DEG - 1.0,
                           hi_cause="physical domain"),
        "b_times_U": E.Axis("b_times_U", bu_step, 1.0),
        "b": E.Axis("b", math.log(2.0), math.log(1.1), log=True, hi=B_LIMIT,
                    hi_cause="physical domain"),
        "a": E.Axis("a", math.log(1.1), math.log(1.01), log=True),
    }  # fmt: skip


def edge_table(found: Sequence[E.Edge], names: Sequence[str]) -> dict[str, Any]:
    """``edges`` of the document from measured edges."""
    out = {}
    for p in names:
        lo = next((e for e in found if e.parameter == p and e.side == "lo"), None)
        hi = next((e for e in found if e.parameter == p and e.side == "hi"), None)
        if lo is None or hi is None:
            continue
        out[p] = {
            "lo": lo.tie, "lo_bracket": lo.non_tie, "hi": hi.tie, "hi_bracket": hi.non_tie,
            "resolution": lo.resolution, "lo_cause": lo.cause, "hi_cause": hi.cause,
            "lo_missed": lo.missed, "hi_missed": hi.missed,
            "closed": lo.bracketed and hi.bracketed,
        }  # fmt: skip
    return out


def ridge(cells: pd.DataFrame) -> dict[str, Any]:
    """The tie set's shape in the (x1(0), b U) plane (see the module docstring)."""
    x1 = cells["x1_0_deg"].to_numpy(float)
    bu, a = cells["b_times_U"].to_numpy(float), cells["a"].to_numpy(float)
    hold = np.degrees(np.arcsin(np.minimum(bu / a, 1.0)))
    under = x1 - hold
    var = float(np.var(x1)) or 1.0
    r2_hold = 1.0 - float(np.var(x1 - hold - np.mean(under))) / var
    # the line and the principal axes over the bounded cells: an unbounded U (b U = inf)
    # has no place along b U (it holds the bar from any start), so it is counted apart
    finite = np.isfinite(bu)
    fx, fbu = x1[finite], bu[finite]
    if len(np.unique(fbu)) > 1:
        coef = np.polyfit(fbu, fx, 1)
    else:
        coef = np.array([0.0, fx.mean() if len(fx) else math.nan])
    resid = fx - np.polyval(coef, fbu)
    r2_lin = 1.0 - float(np.var(resid)) / (float(np.var(fx)) or 1.0) if len(fx) else math.nan
    pts = np.stack([fx, 100.0 * fbu / a[finite]], axis=1)
    w, v = np.linalg.eigh(np.cov(pts.T)) if len(pts) > 2 else (np.zeros(2), np.eye(2))
    empty = len(resid) == 0
    return {
        "n_cells": int(len(cells)),
        "n_unbounded": int((~finite).sum()),
        "combination": "x1(0) - asin(b U / a) (deg): the start against the holding limit",
        "fit": {"median": float(np.median(under)), "lo": float(under.min()),
                "hi": float(under.max())},
        "spread": float(under.max() - under.min()),
        "x1_spread": float(x1.max() - x1.min()),
        "principal": {"direction": [float(v[0, 1]), float(v[1, 1])],
                      "sd_along": float(math.sqrt(max(w[1], 0.0))),
                      "sd_across": float(math.sqrt(max(w[0], 0.0)))},
        "r2_holding": r2_hold,
        "r2_linear": r2_lin,
        "linear": {"slope_deg_per_b_times_U": float(coef[0]), "intercept_deg": float(coef[1]),
                   "residual_lo": math.nan if empty else float(resid.min()),
                   "residual_hi": math.nan if empty else float(resid.max()),
                   "residual_sd": math.nan if empty else float(resid.std())},
    }  # fmt: skip


def supports(ties: pd.DataFrame) -> dict[str, Any]:
    """How many tie points hold each value of the discrete readings."""
    out: dict[str, Any] = {"n": int(len(ties))}
    for col in ("scaling", "f_variant", "q21", "band", "b"):
        counts = ties[col].value_counts()
        out[col] = {str(json_scalar(k) if not isinstance(k, str) else k): int(n)
                    for k, n in counts.items()}  # fmt: skip
    return out


def changed(row: pd.Series, b0: float) -> list[str]:
    """The printed values a tie point changes."""
    out = []
    if not math.isclose(float(row["x1_0_deg"]), paper.X1_0_DEG):
        out.append("x1_0_deg")
    if not math.isclose(float(row["b"]), b0):
        out.append("b")
    if not math.isclose(float(row["U"]), paper.U_BOUND):
        out.append("U")
    if not math.isclose(float(row["q21"]), paper.APPENDIX_Q[1][0]):
        out.append("q21")
    if row["f_variant"] != "paper":
        out.append("f_variant")
    if row["scaling"] != "printed":
        out.append("scaling")
    return out


def pick_guess(ties: pd.DataFrame, b0: float) -> pd.Series:
    """The tie point that changes the fewest printed values (then best fit)."""
    n = ties.apply(lambda r: len(changed(r, b0)), axis=1)
    order = ties.assign(_n=n).sort_values(["_n", "fit"], kind="stable")
    return order.iloc[0].drop("_n")


@dataclass
class Rescore:
    """``score(point, b, U, q_scale) -> (score, values by claim)``: one setup re-scored."""

    score: Callable[..., tuple[int, dict[str, float]]]


def knife_edges(values: dict[str, float], claims: Sequence[Any]) -> list[dict[str, Any]]:
    """Claims whose measured value lies within :data:`KNIFE` of the pass/fail edge."""
    out = []
    for c in claims:
        v = values.get(c.id)
        if v is None or not math.isfinite(v) or isinstance(c.compare.value, bool):
            continue
        cmp = c.compare
        if cmp.op == "approx":
            tol = cmp.tolerance
            margin = (tol - abs(v - float(cmp.value))) / tol if tol else math.inf
            threshold = float(cmp.value)
        elif cmp.op in ("le", "lt", "ge", "gt"):
            threshold = float(cmp.value)
            scale = abs(threshold) or 1.0
            margin = (threshold - v) / scale if cmp.op in ("le", "lt") else (v - threshold) / scale
        else:
            continue
        if 0 <= margin < KNIFE:
            out.append({"claim": c.id, "value": v, "threshold": threshold, "margin": margin})
    return out


@dataclass
class MeasuredSet:
    """What :func:`measure_set` returns: the refined points (a point frame), the cells at
    the printed a (``identified_cells.csv``) and ``identified_set.json``."""

    refined: pd.DataFrame
    cells: pd.DataFrame
    document: dict[str, Any]


def _plain(obj: Any) -> Any:
    if isinstance(obj, dict):
        return {str(k): _plain(v) for k, v in obj.items()}
    if isinstance(obj, list | tuple):
        return [_plain(v) for v in obj]
    return json_scalar(obj)


def _conditional(found: Sequence[E.Edge], axis: E.Axis, given: str) -> dict[str, Any]:
    if not found:
        return {"given": given, "parameter": axis.name, "ties": False,
                "statement": f"no tie with {given}"}  # fmt: skip
    row = edge_table(found, [axis.name])[axis.name]
    return {"given": given, "parameter": axis.name, "ties": True, **row}


def measure_set(
    cfg, icfg, frames: Sequence[pd.DataFrame], score_cells: Callable[[list], pd.DataFrame],
    groups: Sequence[Sequence[str]], a0: float, b0: float, claims: Sequence[Any],
    rescore: Callable[..., tuple[int, dict[str, float]]],
) -> MeasuredSet:  # fmt: skip
    """Measure the tie set's edges, shape, conditional intervals, best guess and evidence
    (the module docstring); ``score_cells`` scores cells ``(x1(0), a, b, U)`` into a point
    frame, ``rescore(point, q_scale)`` one setup into ``(score, values by claim)``."""
    from rwp.analyses.best_guess import runs_of

    refined: list[pd.DataFrame] = []

    def evaluate(cells: list) -> pd.DataFrame:
        frame = score_cells(list(cells))
        frame["stage"] = "refine"
        refined.append(frame)
        return E.cell_table(frame)

    known = pd.concat([E.cell_table(f) for f in frames], ignore_index=True)
    scores = E.CellScores(known, evaluate)
    ax = axes(icfg.x1_0_deg.step, icfg.b_times_u.step)
    jig = {"x1_0_deg": [ax["b_times_U"]], "b_times_U": [ax["x1_0_deg"]],
           "b": [ax["b_times_U"]], "a": [ax["b_times_U"]]}  # fmt: skip

    def at_a0(t: pd.DataFrame) -> pd.Series:
        return pd.Series(np.isclose(t["a"].to_numpy(float), a0), index=t.index)

    tab = scores.table()
    level0 = int(tab[at_a0(tab)]["score"].max())
    level = max(level0, int(tab["score"].max()))
    printed_names = ("x1_0_deg", "b_times_U", "b")
    free_names = ("x1_0_deg", "b_times_U", "a")
    x76, u0 = paper.X1_0_DEG, paper.U_BOUND
    givens = [
        (f"x1(0) = {x76:g} deg, a = {a0:g}", ax["b_times_U"],
         lambda t: at_a0(t) & np.isclose(t["x1_0_deg"], x76)),
        (f"x1(0) = {x76:g} deg, a = {a0:g}, b = {b0:g}", ax["b_times_U"],
         lambda t: at_a0(t) & np.isclose(t["x1_0_deg"], x76) & np.isclose(t["b"], b0)),
        (f"b U = {b0 * u0:g} (b = {b0:g}, |u| <= {u0:g}), a = {a0:g}", ax["x1_0_deg"],
         lambda t: at_a0(t) & np.isclose(t["b_times_U"], b0 * u0)),
    ]  # fmt: skip
    below: dict[str, Any] | None = None  # the set at the coarse best, where a refined cell beat it
    for _ in range(3):  # a refined cell may score above the coarse best: measure again
        jobs = [
            E.Job(level0, tuple(ax[p] for p in printed_names), jig, at_a0, "b"),
            E.Job(level, tuple(ax[p] for p in free_names), jig),
        ]
        jobs += [E.Job(level0, (axis,), {}, select) for _, axis, select in givens]
        printed, free, *conds = E.refine_jobs(scores, jobs)
        tab = scores.table()
        top0, top = int(tab[at_a0(tab)]["score"].max()), int(tab["score"].max())
        if top0 <= level0 and top <= level:
            break
        if below is None and top0 > level0:
            cells_b = tab[at_a0(tab) & (tab["score"] >= level0)]
            below = {"level": level0, "edges": edge_table(printed, printed_names),
                     "ridge": ridge(cells_b),
                     "conditional": [_conditional(f, axis, given) for f, (given, axis, _)
                                     in zip(conds, givens, strict=True)]}  # fmt: skip
        level0, level = top0, max(top0, top)
    conditional = [_conditional(found, axis, given)
                   for found, (given, axis, _) in zip(conds, givens, strict=True)]  # fmt: skip

    # the points: every frame and the refined cells' points
    new = pd.concat(refined, ignore_index=True) if refined else frames[0].iloc[:0].copy()
    allpts = pd.concat([*frames, new], ignore_index=True)
    pts0 = allpts[np.isclose(allpts["a"].to_numpy(float), a0)]
    ties0 = pts0[pts0["score"] >= level0].drop_duplicates(
        ["x1_0_deg", "b_times_U", "U", "b", "a", "q21", "f_variant", "scaling", "band"]
    )
    ties0 = ties0.sort_values("fit", kind="stable").reset_index(drop=True)

    cells0 = scores.table()
    cells0 = cells0[at_a0(cells0)].copy()
    cells0["tie"] = cells0["score"] >= level0
    shape = ridge(cells0[cells0["tie"]])

    guess = pick_guess(ties0, b0)
    g_score, g_values = rescore(guess, 1.0)
    bu = float(guess["b_times_U"])
    b_g = float(guess["b"])
    readings = []
    targets = [("printed b", b0), ("printed bound", bu / u0)]
    seen: set[float] = set()
    for label, b_t in [("as found", b_g), *targets]:
        lam = b_t / b_g
        if round(b_t, 9) in seen:
            continue
        seen.add(round(b_t, 9))
        for inv in (True, False) if not math.isclose(lam, 1.0) else (True,):
            qs = 1.0 / lam**2 if inv else 1.0
            point = guess.copy()
            point["b"], point["U"], point["b_times_U"] = b_t, bu / b_t, bu
            s, _ = rescore(point, qs)
            qcfg = cfg.model_copy(update={"q22": cfg.q22 * qs,
                                          "q21": [q * qs for q in cfg.q21]})  # fmt: skip
            wheel = {}
            for key, c in (("c_fixed", cfg.plant.c), ("c_over_b_fixed", cfg.plant.c * b_t / b0)):
                ccfg = qcfg.model_copy(update={"plant": cfg.plant.model_copy(update={"c": c})})
                p2 = point.copy()
                p2["q21"] = float(point["q21"]) * qs
                runs = runs_of(ccfg, p2, b_t, bu / b_t)
                wheel[key] = max(r["peak_abs_wheel_speed_rpm"] for r in runs)
                u_peak = max(r["peak_abs_u"] for r in runs)
            name = (
                label
                if math.isclose(lam, 1.0)
                else (f"{label}, q scaled by 1/lambda^2" if inv else f"{label}, q as printed")
            )
            readings.append({
                "name": name, "b": b_t, "U": bu / b_t, "q21": float(guess["q21"]) * qs,
                "q22": cfg.q22 * qs, "lambda": lam, "score": s, "ties": s >= level0,
                "wheel_peak_rpm_c_fixed": wheel["c_fixed"],
                "wheel_peak_rpm_c_over_b_fixed": wheel["c_over_b_fixed"], "u_peak": u_peak,
                "statement": (f"b = {b_t:.3g}, |u| <= {bu / b_t:.3g}, q21 = "
                              f"{float(guess['q21']) * qs:.3g}, q22 = {cfg.q22 * qs:.3g}"
                              + ("" if s >= level0 else ": not a tie")),
            })  # fmt: skip
    main = frames[0]
    p_score, _ = rescore(pd.Series({"x1_0_deg": x76, "a": a0, "b": b0, "U": u0,
                                    "b_times_U": b0 * u0, "q21": paper.APPENDIX_Q[1][0],
                                    "f_variant": "paper", "scaling": "printed",
                                    "band": str(main["band"].iloc[0])}), 1.0)  # fmt: skip
    free_tab = edge_table(free, free_names)
    fa = free_tab.get("a", {})
    best_free = allpts.sort_values(["score", "fit"], ascending=[False, True]).iloc[0]
    a_best = float(best_free["a"])
    f_score, f_values = rescore(best_free, 1.0)
    names = [g[0] for g in groups]
    fall = fall_rule_effect(score_cells, cells0[cells0["tie"]], icfg, ax, jig, a0, b0)
    if below is not None:  # where the rule sets an edge: the wider set of the coarse best
        wide = cells0[cells0["score"] >= below["level"]]
        below["fall_rule"] = fall_rule_effect(score_cells, wide, icfg, ax, jig, a0, b0,
                                              below["level"])  # fmt: skip
    doc = {
        "found_after_the_fact": True,
        "note": "Found after the fact by the reconstruction search; not what the authors ran.",
        "level": level0, "level_free_a": level, "n_observables": len(groups),
        "printed_a": a0, "printed_b": b0,
        "edges": _fix_missed(edge_table(printed, printed_names), names),
        "edges_free_a": _fix_missed(free_tab, names),
        "ridge": shape,
        "level_below": None if below is None else {
            "level": below["level"], "edges": _fix_missed(below["edges"], names),
            "ridge": below["ridge"], "fall_rule": below["fall_rule"],
            "conditional": [_fix_missed_row(c, names) for c in below["conditional"]]},
        "conditional": [_fix_missed_row(c, names) for c in conditional],
        "best_guess": {
            "principle": PRINCIPLE,
            "point": {**{k: guess[k] for k in ("x1_0_deg", "a", "b", "U", "b_times_U", "q21",
                                                 "f_variant", "scaling", "band")},
                      "changed": changed(guess, b0)},
            "score": g_score, "ties": g_score >= level0, "readings": readings,
        },
        "supports": supports(ties0),
        "evidence": {
            "n_points_scored": int(len(pts0)), "n_tie_points": int(len(ties0)),
            "share_tied": float(len(ties0) / max(len(pts0), 1)),
            "main_grid_share_tied": float((main["score"] >= level0).mean()),
            "random_point_score": {"mean": float(main["score"].mean()),
                                   "median": float(main["score"].median())},
            "printed_point_score": p_score,
        },
        "free_a": {
            "level": level, "a_best": a_best, "a_lo": fa.get("lo"), "a_hi": fa.get("hi"),
            "a_lo_bracket": fa.get("lo_bracket"), "a_hi_bracket": fa.get("hi_bracket"),
            "score_at_best": f_score,
            "knife_edge": bool(fa) and (fa["hi"] - fa["lo"]) < KNIFE_A * a_best,
            "knife_edges": knife_edges(f_values, claims),
        },
        "knife_edges": knife_edges(g_values, claims),
        "fall_rule": fall,
        "refined_cells": int(sum(len(f) for f in refined) // max(1, _block(refined))),
    }  # fmt: skip
    keep = ["x1_0_deg", "b_times_U", "b", "U", "a", "score", "tie"]
    doc = _plain(doc)
    validate(doc)
    return MeasuredSet(new, cells0[keep].reset_index(drop=True), doc)


def _block(refined: Sequence[pd.DataFrame]) -> int:
    if not refined:
        return 1
    f = refined[0]
    return max(1, len(f) // max(1, len(f.drop_duplicates(["x1_0_deg", "a", "b", "U"]))))


def _fix_missed_row(row: dict[str, Any], names: Sequence[str]) -> dict[str, Any]:
    for k in ("lo_missed", "hi_missed"):
        if k in row and row[k] and isinstance(row[k][0], int):
            row[k] = [names[i] for i in row[k] if i < len(names)]
    return row


def _fix_missed(table: dict[str, Any], names: Sequence[str]) -> dict[str, Any]:
    return {k: _fix_missed_row(v, names) for k, v in table.items()}


def validate(doc: dict[str, Any]) -> None:
    """Raise ``ValueError`` where ``identified_set.json`` states more than its data hold: an
    edge with a bracket wider than its resolution, a stated range wider than its brackets
    (a tie value at or beyond the non-tie), an edge with neither bracket nor rule, a best
    guess (or an offered reading) that is not a tie."""
    log_axes = {"b", "a"}
    for key in ("edges", "edges_free_a"):
        for p, e in (doc.get(key) or {}).items():
            for side in ("lo", "hi"):
                tie, beyond, cause = e[side], e[f"{side}_bracket"], e[f"{side}_cause"]
                if beyond is None:
                    if cause not in ("physical domain", "grid limit", "in pieces"):
                        raise ValueError(f"{key}.{p}.{side}: no bracket and no rule ({cause})")
                    continue
                outside = beyond < tie if side == "lo" else beyond > tie
                if not outside:
                    raise ValueError(f"{key}.{p}: the stated range is wider than its bracket "
                                     f"on the {side} side ({tie} against {beyond})")  # fmt: skip
                width = abs(math.log(beyond / tie)) if p in log_axes else abs(beyond - tie)
                if width > e["resolution"] * (1 + 1e-9):
                    raise ValueError(f"{key}.{p}.{side}: bracket {width:g} wider than the "
                                     f"resolution {e['resolution']:g}")  # fmt: skip
            closed = e["lo_bracket"] is not None and e["hi_bracket"] is not None
            if e["closed"] != closed:
                raise ValueError(f"{key}.{p}: closed is {e['closed']} with brackets {closed}")
    guess = doc.get("best_guess") or {}
    if guess and (not guess.get("ties") or guess.get("score", -1) < doc["level"]):
        raise ValueError("best_guess: the guess is not a tie")
    for r in guess.get("readings", []):
        if bool(r["ties"]) != (r["score"] >= doc["level"]):
            raise ValueError(f"best_guess.readings {r['name']}: ties does not match its score")
        if not r["ties"] and not r["statement"].endswith("not a tie"):
            raise ValueError(f"best_guess.readings {r['name']}: offered as a tie, scores less")


def fall_rule_effect(score_cells, ties: pd.DataFrame, icfg, ax, jig, a0: float, b0: float,
                     level: int | None = None):  # fmt: skip
    """The tie set at the printed a under the other fall rule (:data:`ALT_FALL_DEG`): the
    replication's tie cells and coarse starts beyond 90 deg re-scored, then the x1(0)
    edges measured under it (``fall_rule`` of the module docstring)."""

    def evaluate(cells: list) -> pd.DataFrame:
        return E.cell_table(score_cells(list(cells), ALT_FALL_DEG))

    start = [E.cell_key(r.x1_0_deg, r.a, r.b, r.U) for r in ties.itertuples()]
    x1s = np.arange(94.0, X1_DOMAIN_DEG, icfg.x1_0_deg.step)
    start += [E.cell_key(x, a0, b0, bu / b0) for x in x1s for bu in icfg.b_times_u.values()]
    known = evaluate(start)
    scores = E.CellScores(known, evaluate)
    level = int(known["score"].max()) if level is None else level
    keys = {E.cell_key(r.x1_0_deg, r.a, r.b, r.U) for r in ties.itertuples()}
    mine = known[[E.cell_key(r.x1_0_deg, r.a, r.b, r.U) in keys for r in known.itertuples()]]
    job = E.Job(level, (ax["x1_0_deg"],), jig, sides=("hi",))
    found = E.refine_jobs(scores, [job])[0]
    table = scores.table()
    tied = table[table["score"] >= level]
    return {
        "rule": "|x1| > 90 deg counts as fallen",
        "alternative": f"|x1| > {ALT_FALL_DEG:g} deg counts as fallen",
        "level": level,
        "n_tie_cells_rule": int(len(ties)),
        "n_tie_cells": int(len(tied)),
        "n_still_tied": int((mine["score"] >= level).sum()),
        "ties_above_90": bool((tied["x1_0_deg"] > E.FALL_DEG).any()),
        "x1_0_hi": next(
            (
                {
                    "hi": e.tie,
                    "hi_bracket": e.non_tie,
                    "hi_cause": e.cause,
                    "resolution": e.resolution,
                }
                for e in found
            ),
            None,
        ),
    }
