"""What the Fig. 2 and Fig. 3 claims identify: b U, not b and U apart; profiles and intervals.

The exact invariance
--------------------
The bar obeys the Euler model eq. (4), ``x1' = x1 + Ts x2``, ``x2' = x2 + Ts a sin x1 -
Ts b u`` with ``u = sat_U(beta(x))`` (Appendix 1, lines 18-22). Since ``b > 0``,
``b sat_U(beta) = sat_{bU}(b beta)``: the bar sees only ``v = b u``, bounded by ``b U``.

- The comparators, eq. (34) ``b beta = (1/Ts) (k1 x1 + k2 x2 + 2 a sin x1)`` and eq. (35)
  ``b beta = (1/Ts) (-j1 alpha x1 + r2 x2 + a sin x1)`` (printed scaling 1/(Ts b); the
  factor 1/Ts drops with ref. [8]'s 1/b), do not depend on b at all: their closed loops
  depend on (b, U) through ``b U`` alone, exactly.
- The IOC, eq. (33): ``b beta = kappa(b) (q21/q22 f1 + f2)`` with ``f1 = x1 + t1 x2``,
  ``f2 = x2 + Ts a sin x1`` (eq. (6); ``t1 = Ts a`` in Appendix 1) and

      kappa(b) = Ts b^2 q22 / (1 + q22 (Ts b)^2 / 2).

  Its closed loop depends on (b, U, q21, q22) through ``(b U, kappa, q21/q22)``: it is
  exactly invariant under ``(b, U, q21, q22) -> (lam b, U/lam, q21/lam^2, q22/lam^2)``. At
  the printed q22 = 12e5, b acts only through ``kappa(b)``, which rises from 0 to its limit
  ``2/Ts`` as b grows (kappa(1.08) = 0.41 of it); the largest b of the search
  (:data:`B_LIMIT`) is within 1e-7 of that limit, the end of b's domain.
- ``a`` enters the plant and every law with no such invariance (Ts is fixed), and ``c``
  acts on the wheel alone (``w' = w + Ts c u = w + Ts (c/b) v``): the readings of one
  ``b U`` differ in the wheel speed and in |u| (:mod:`rwp.analyses.best_guess`).

So the data can pin down ``b U`` and (through the IOC) ``kappa``; b is free wherever
kappa's effect is below what the claims resolve. :func:`closed_loop_gains` gives these
coordinates; tests check the invariance on simulated runs.

The staged search
-----------------
The main grid of the search (x1(0), U, f, scaling, q21, band at the printed a and b) is
joined by stages, coarse to fine: the printed a and b at x1(0) up to the physical domain
(x1(0) < 180 deg), and coarse (x1(0), b U) grids at other b (printed a) and other a
(printed b; the b U axis scaled by ``a / a_printed``, where the holding limit
``asin(b U / a)`` sits). The b and a lists are extended outward (x2, /2; b only downward,
its list ends at :data:`B_LIMIT`) while their outermost value still ties. A point's score
is the joint score of :mod:`rwp.analyses.search_region`; the profile of a parameter is the
best score over all points at each of its values (the others free); the tie set is every
point at the best score of all stages.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from typing import Annotated, Any

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field

from rwp.spec.schema import StepRange

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]
#: The largest b of the search: kappa(b) within 1e-7 of its limit 2/Ts (the end of b's
#: physical domain, b -> infinity, for the IOC at the printed q22; the comparators do not
#: see b).
B_LIMIT = 1.0e4
#: x1(0) < 180 deg: the bar starts above the lower vertical.
X1_DOMAIN_DEG = 180.0
#: Numeric parameters profiled, in the order of identifiability.csv.
PARAMETERS = ("x1_0_deg", "b_times_U", "U", "b", "a", "q21")
UNITS = {"x1_0_deg": "deg", "b_times_U": "rad/s^2", "U": "1", "b": "rad/s^2 per unit of u",
         "a": "(rad/s)^2", "q21": "s/rad^2"}  # fmt: skip


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class IdentifiabilityConfig(_Strict):
    """The stages beyond the main grid (``config.identifiability`` of search.yaml)."""

    #: Plant b of the b stages (printed a); :data:`B_LIMIT` is always added.
    b: list[Positive] = Field(min_length=1)
    #: Plant a of the a stages (printed b).
    a: list[Positive] = Field(min_length=1)
    #: Coarse x1(0) axis of the b and a stages (deg).
    x1_0_deg: StepRange
    #: Coarse b U axis of the b and a stages, at the printed a (scaled by a / a_printed).
    b_times_u: StepRange
    #: x1(0) beyond the main grid at the printed a and b, up to the physical domain (deg).
    domain_x1_0_deg: StepRange
    #: How often the b and a lists may be extended outward while their ends tie.
    extend: Annotated[int, Field(ge=0, le=10)] = 3
    #: Last, fine stages at the best point's b and a (and a x 0.9, 1.1): x1(0)
    #: in 1 deg steps and b U in a quarter of its coarse step, one coarse step either side
    #: of the best point.
    refine: bool = True


def kappa(b: Any, q22: Any, Ts: float) -> Any:
    """The IOC's gain on ``b u``: ``Ts b^2 q22 / (1 + q22 (Ts b)^2 / 2)`` (eq. (33))."""
    b = np.asarray(b, dtype=float)
    return Ts * b * b * q22 / (1.0 + 0.5 * q22 * (Ts * b) ** 2)


def closed_loop_gains(b: Any, U: Any, q21: Any, q22: Any, Ts: float) -> tuple[Any, Any, Any]:
    """What the bar sees of (b, U, q21, q22): ``(b U, kappa q21 / q22, kappa)``.

    The IOC's ``b u`` is ``sat_{bU}(K1 f1 + K2 f2)`` with ``K1 = kappa q21/q22`` and
    ``K2 = kappa`` (see the module docstring); equal triples give equal bar trajectories.
    """
    k = kappa(b, q22, Ts)
    return np.asarray(b) * np.asarray(U), k * np.asarray(q21) / np.asarray(q22), k


@dataclass(frozen=True)
class Stage:
    """One grid of the staged search: the plant's a and b, the x1(0) and U axes."""

    name: str
    a: float
    b: float
    x1_0_deg: np.ndarray
    u_bound: np.ndarray


#: ``score_stages(stages) -> frames`` (the caller simulates and scores the stages' grids,
#: one frame per stage, in order).
ScoreStages = Callable[[list[Stage]], list[pd.DataFrame]]


#: A stage's cells: ``(x1(0) in deg, a, b, U)``, in the stage's order (x1(0), then U).
Cell = tuple[float, float, float, float]


def stage_cells(stage: Stage) -> list[Cell]:
    """The (x1(0), a, b, U) cells of a stage, x1(0) first, then U (its points' order)."""
    return [(float(x), stage.a, stage.b, float(u)) for x in stage.x1_0_deg
            for u in stage.u_bound]  # fmt: skip


class CellMemo:
    """:data:`ScoreStages` that scores each cell once over all batches.

    A widened stage repeats every cell of the stage it widens and a fine stage cells of the
    coarse ones; a cell's points (the other axes: f variant, scaling, q21, band) depend on
    that cell alone. ``score_cells(cells)`` scores new cells, ``block`` points per cell in
    cell order; each stage's frame is then taken from the scored points in its own order,
    with its name in the ``stage`` column.
    """

    def __init__(self, score_cells: Callable[[list[Cell]], pd.DataFrame], block: int) -> None:
        self.score_cells = score_cells
        self.block = block
        self.first_row: dict[Cell, int] = {}
        self.scored: pd.DataFrame | None = None

    def __call__(self, batch: list[Stage]) -> list[pd.DataFrame]:
        keys = [stage_cells(st) for st in batch]
        new = list(dict.fromkeys(k for ks in keys for k in ks if k not in self.first_row))
        if new:
            offset = 0 if self.scored is None else len(self.scored)
            self.first_row.update({k: offset + i * self.block for i, k in enumerate(new)})
            frame = self.score_cells(new).reset_index(drop=True)
            if len(frame) != len(new) * self.block:
                raise ValueError(f"{len(frame)} points scored for {len(new)} cells")
            # the first batch: pd.concat drops the None
            self.scored = pd.concat([self.scored, frame], ignore_index=True)
        scored = self.scored
        if scored is None:
            raise ValueError("no stage of the batch has a point to score")
        out = []
        for st, ks in zip(batch, keys, strict=True):
            starts = np.array([self.first_row[k] for k in ks], dtype=int)
            rows = (starts[:, None] + np.arange(self.block)).ravel()
            frame = scored.take(rows).reset_index(drop=True)
            frame["stage"] = np.full(len(frame), st.name)
            out.append(frame)
        return out


def _axis(r: StepRange) -> np.ndarray:
    return np.array(r.values(), dtype=float)


def domain_stage(cfg: IdentifiabilityConfig, a0: float, b0: float) -> Stage:
    """The printed a and b at x1(0) beyond the main grid, up to the physical domain."""
    dom = _axis(cfg.domain_x1_0_deg)
    return Stage("domain", a0, b0, dom[dom < X1_DOMAIN_DEG],
                 np.append(_axis(cfg.b_times_u) / b0, math.inf))  # fmt: skip


def ab_stage(cfg: IdentifiabilityConfig, a0: float, a: float, b: float) -> Stage:
    """A coarse stage at plant (a, b): U = b U / b, the b U axis scaled by ``a / a0``."""
    bu = _axis(cfg.b_times_u) * (a / a0)
    return Stage(f"a={a:g} b={b:g}", float(a), float(b), _axis(cfg.x1_0_deg), bu / b)


def profiles(
    points: Sequence[pd.DataFrame], n_observables: int, parameters: Sequence[str] = PARAMETERS,
    memo: dict[tuple[int, str], pd.Series] | None = None,
) -> pd.DataFrame:  # fmt: skip
    """Best score per value of each parameter over every point (the others free).

    Columns: parameter, value, best_score, max_score (the number of observables), ties
    (best_score equals the best of all points). ``memo`` keeps each frame's per-value
    best scores between calls on a growing list of the same (unchanged) frames.
    """
    rows = []
    for p in parameters:
        parts = [_per_value(f, p, memo) for f in points]
        best = pd.concat(parts).groupby(level=0).max()
        rows.append(pd.DataFrame({"parameter": p, "value": best.index.to_numpy(float),
                                  "best_score": best.to_numpy(int)}))  # fmt: skip
    out = pd.concat(rows, ignore_index=True)
    top = int(out["best_score"].max())
    out["max_score"] = n_observables
    out["ties"] = out["best_score"] == top
    return out


def _per_value(frame: pd.DataFrame, p: str, memo: dict[tuple[int, str], pd.Series] | None):
    """The best score of ``frame`` per value of ``p`` (remembered in ``memo`` if given)."""
    if memo is None:
        return frame.groupby(p, sort=True)["score"].max()
    key = (id(frame), p)
    if key not in memo:
        memo[key] = frame.groupby(p, sort=True)["score"].max()
    return memo[key]


def domain_end(parameter: str, side: str, value: float) -> bool:
    """Whether ``value`` is an end of the parameter's physical domain on ``side``."""
    if parameter in ("U", "b_times_U") and side == "hi":
        return not math.isfinite(value)  # unsaturated: no bound at all
    if parameter == "b" and side == "hi":
        return value >= B_LIMIT
    if parameter == "x1_0_deg" and side == "hi":
        return value >= X1_DOMAIN_DEG - 1.0 - 1e-9
    return False


def intervals(profile: pd.DataFrame, best: dict[str, float]) -> pd.DataFrame:
    """identifiability.csv: per parameter the tied values' range, closed or not, and why.

    ``closed``: a value below ``lo`` and one above ``hi`` were scored and score less.
    ``bound``: "closed", "physical domain" (an open side at the end of the domain: x1(0)
    at 179 deg, b at :data:`B_LIMIT`, U unbounded) or "grid edge".
    """
    rows = []
    for p in PARAMETERS:
        prof = profile[profile["parameter"] == p].sort_values("value")
        values, ties = prof["value"].to_numpy(float), prof["ties"].to_numpy(bool)
        if not ties.any():
            continue
        lo, hi = float(values[ties].min()), float(values[ties].max())
        below, above = bool((values < lo).any()), bool((values > hi).any())
        closed = below and above
        ends = [s for s, v, ok in (("lo", lo, below), ("hi", hi, above)) if not ok]
        if closed:
            bound = "closed"
        elif all(domain_end(p, s, v) for s, v in (("lo", lo), ("hi", hi)) if s in ends):
            bound = "physical domain"
        else:
            bound = "grid edge"
        gaps = int(((values >= lo) & (values <= hi) & ~ties).sum())
        note = _note(p, lo, hi, bound, ends, gaps)
        rows.append({"parameter": p, "unit": UNITS[p], "lo": lo, "hi": hi,
                     "best": best.get(p), "closed": closed, "bound": bound,
                     "note": note})  # fmt: skip
    return pd.DataFrame(rows, columns=["parameter", "unit", "lo", "hi", "best", "closed",
                                       "bound", "note"])  # fmt: skip


def _note(p: str, lo: float, hi: float, bound: str, ends: list[str], gaps: int) -> str:
    span = f"{lo:g} to {hi:g}" if math.isfinite(hi) else f"{lo:g} to unbounded"
    gap = f", with {gaps} untied values inside" if gaps else ""
    if bound == "closed":
        return f"Tied from {span}{gap}; the values scored on both sides score less."
    sides = []
    for s, v in (("lo", lo), ("hi", hi)):
        if s in ends:
            word = {"lo": "below", "hi": "above"}[s]
            why = "where the physical domain ends" if domain_end(p, s, v) else "at the grid's end"
            sides.append(f"open {word} {why}")
    return f"Tied from {span}{gap}; " + " and ".join(sides) + "."


def tie_points(points: Sequence[pd.DataFrame]) -> pd.DataFrame:
    """Every point at the best score of all stages, best fit first."""
    top = max(int(f["score"].max()) for f in points)
    ties = pd.concat([f[f["score"] == top] for f in points], ignore_index=True)
    ties = ties.drop_duplicates([*PARAMETERS, "f_variant", "scaling", "band"])
    return ties.sort_values(["fit", "stage"], kind="stable").reset_index(drop=True)


def identified(frames: Sequence[pd.DataFrame], n_observables: int) -> dict[str, pd.DataFrame]:
    """Profiles, tie points and intervals of a set of point frames (best fit first)."""
    profile = profiles(frames, n_observables)
    ties = tie_points(frames)
    best = {p: float(ties.iloc[0][p]) for p in PARAMETERS}
    return {"profile": profile, "ties": ties, "intervals": intervals(profile, best)}


def edge_ties(frame: pd.DataFrame, stage: Stage) -> dict[str, bool]:
    """Whether a stage's own best points touch the ends of its x1(0) and U axes
    (other than the ends of the physical domain)."""
    top = frame[frame["score"] == frame["score"].max()]
    x1, U = stage.x1_0_deg, stage.u_bound[np.isfinite(stage.u_bound)]
    return {
        "x1_lo": bool((top["x1_0_deg"] <= x1.min()).any()) and x1.min() > 1.0,
        "x1_hi": bool((top["x1_0_deg"] >= x1.max()).any()) and x1.max() < X1_DOMAIN_DEG - 1,
        "U_lo": bool((top["U"] <= U.min()).any()) if U.size else False,
        "U_hi": bool((top["U"] >= U.max()).any()) if U.size else False,
    }


def widen(stage: Stage, edges: dict[str, bool]) -> Stage:
    """The stage with its axes extended by a quarter of their span where ties touch them."""
    x1, U = stage.x1_0_deg, stage.u_bound
    fin = U[np.isfinite(U)]
    dx, du = (x1[1] - x1[0]) if x1.size > 1 else 4.0, (fin[1] - fin[0]) if fin.size > 1 else 1.0
    n_x, n_u = max(1, x1.size // 4), max(1, fin.size // 4)
    if edges["x1_lo"]:
        x1 = np.concatenate([x1[0] - dx * np.arange(n_x, 0, -1), x1])
        x1 = x1[x1 > 0]
    if edges["x1_hi"]:
        x1 = np.concatenate([x1, x1[-1] + dx * np.arange(1, n_x + 1)])
        x1 = x1[x1 < X1_DOMAIN_DEG]
    if edges["U_lo"]:
        fin = np.concatenate([fin[0] - du * np.arange(n_u, 0, -1), fin])
        fin = fin[fin > 0]
    if edges["U_hi"]:
        fin = np.concatenate([fin, fin[-1] + du * np.arange(1, n_u + 1)])
    U = np.concatenate([fin, U[~np.isfinite(U)]])
    return Stage(stage.name, stage.a, stage.b, x1, U)


#: The fine stages' a, as factors of the best point's a (a resolved to 10 %).
FINE_A = (0.9, 1.0, 1.1)


def fine_stage(cfg: IdentifiabilityConfig, best: pd.Series, factor: float = 1.0) -> Stage:
    """A fine stage around the best point (see ``IdentifiabilityConfig.refine``), at the
    best point's b and ``factor`` times its a (the b U axis scaled with a)."""
    dx, du = cfg.x1_0_deg.step, cfg.b_times_u.step
    x1 = float(best["x1_0_deg"]) + np.arange(-dx, dx + 0.5, 1.0)
    bu = (float(best["b_times_U"]) + np.arange(-4, 5) * du / 4) * factor
    a, b = float(best["a"]) * factor, float(best["b"])
    return Stage(f"fine a={a:g} b={b:g}", a, b, x1[(x1 > 0) & (x1 < X1_DOMAIN_DEG)],
                 bu[bu > 0] / b)  # fmt: skip


def _best(frames: Sequence[pd.DataFrame], memo: dict[int, pd.Series] | None = None) -> pd.Series:
    """The best point of all frames: score descending, fit ascending (each frame's own
    best remembered in ``memo`` if given, for a growing list of unchanged frames)."""
    memo = {} if memo is None else memo
    for f in frames:
        if id(f) not in memo:
            memo[id(f)] = f.sort_values(["score", "fit"], ascending=[False, True],
                                        kind="stable").iloc[0]  # fmt: skip
    tops = [memo[id(f)] for f in frames]
    return sorted(tops, key=lambda r: (-int(r["score"]), float(r["fit"])))[0]


def run_stages(
    cfg: IdentifiabilityConfig, a0: float, b0: float, main: pd.DataFrame,
    score_stages: ScoreStages,
) -> tuple[list[pd.DataFrame], list[dict[str, Any]]]:  # fmt: skip
    """Score the stages coordinate by coordinate: the domain stage, then in rounds the b
    list (with :data:`B_LIMIT`) at the best point's a and the a list at its b, widening a
    stage once where its own best points touch its axes, and extending the b list downward
    (/2) and the a list both ways (/2, x2), at most ``cfg.extend`` times each side, while
    their ends tie (b's upper end is :data:`B_LIMIT`). Stops when a round adds no stage.
    Each round's stages are scored in one batch. Returns the point frames (the main grid's
    first) and one record per stage."""
    frames, records = [main], []
    done: set[str] = {f"a={a0:g} b={b0:g}"}  # the main grid
    b_list, a_list = sorted({*cfg.b, b0, B_LIMIT}), sorted({*cfg.a, a0})
    grown = {"b_lo": 0, "a_lo": 0, "a_hi": 0}

    pending: list[Stage] = []  # stages to score again, widened
    # Each frame's best point and per-value best scores, kept while frames is only appended
    # to (the frames stay alive in it, so their ids are not reused).
    tops: dict[int, pd.Series] = {}
    per_value: dict[tuple[int, str], pd.Series] = {}

    def score(batch: list[Stage]) -> bool:
        """Score new stages and the widened ones in one batch; queue those whose best
        points touch their axes for the next batch, widened (once)."""
        batch = [st for st in batch if st.name not in done]
        batch = list({st.name: st for st in batch}.values()) + pending
        if not batch:
            return False
        got = score_stages(batch)
        again = {id(st) for st in pending}
        pending.clear()
        for st, frame in zip(batch, got, strict=True):
            edges = edge_ties(frame, st) if st.name != "domain" else {}
            done.add(st.name)
            frames.append(frame)  # the widened stage's points repeat these (dropped in ties)
            if any(edges.values()) and id(st) not in again:
                pending.append(widen(st, edges))
                continue
            fin = st.u_bound[np.isfinite(st.u_bound)]
            records.append({
                "stage": st.name, "a": st.a, "b": st.b,
                "x1_0_deg": [float(st.x1_0_deg.min()), float(st.x1_0_deg.max())],
                "u_bound": [float(fin.min()), float(fin.max())],
                "n_x1_0": int(st.x1_0_deg.size), "n_u_bound": int(st.u_bound.size),
                "best_score": int(frame["score"].max()),
                "open_edges": sorted(k for k, v in edges.items() if v),
            })  # fmt: skip
        return True

    first = [domain_stage(cfg, a0, b0)]
    for _ in range(4 * cfg.extend + 2):
        best = _best(frames, tops)
        a_star, b_star = float(best["a"]), float(best["b"])
        batch = first + [ab_stage(cfg, a0, a_star, b) for b in b_list if b != b_star]
        batch += [ab_stage(cfg, a0, a, b_star) for a in a_list if a != a_star]
        first = []
        added = score(batch)
        prof = profiles(frames, 0, ("b", "a"), per_value)
        for p, values in (("b", b_list), ("a", a_list)):
            rows = prof[prof["parameter"] == p].sort_values("value")
            if bool(rows["ties"].iloc[0]) and grown[f"{p}_lo"] < cfg.extend:
                values.insert(0, float(rows["value"].iloc[0]) / 2)
                grown[f"{p}_lo"] += 1
                added = True
            # b's list ends at B_LIMIT (the end of its domain, scored in the first round):
            # only a's list is extended upward
            if p == "a" and bool(rows["ties"].iloc[-1]) and grown["a_hi"] < cfg.extend:
                values.append(float(rows["value"].iloc[-1]) * 2)
                grown["a_hi"] += 1
                added = True
        if not added:  # nothing scored this round, so nothing is pending either
            break
    if cfg.refine:
        best = _best(frames, tops)
        score([fine_stage(cfg, best, f) for f in FINE_A])
    while pending:
        score([])
    return frames, records


def band_labels(kinds: np.ndarray, values: np.ndarray) -> list[str]:
    """``"<kind> <value:g>"`` per point, each distinct band formatted once."""
    pairs = list(zip(np.asarray(kinds).tolist(), np.asarray(values).tolist(), strict=True))
    text = {pair: f"{pair[0]} {pair[1]:g}" for pair in dict.fromkeys(pairs)}
    return [text[pair] for pair in pairs]


def points_frame(
    columns: dict[str, np.ndarray], score: np.ndarray, fit: np.ndarray, a: Any, b: Any,
    stage: Any,
) -> pd.DataFrame:  # fmt: skip
    """One stage's points, long form: ``columns`` are the ``setup_*`` columns of every
    point (flat order), ``score`` and ``fit`` the joint score and fit arrays."""
    U = np.asarray(columns["setup_u_bound"], dtype=float)
    return pd.DataFrame({
        "x1_0_deg": columns["setup_x1_0_deg"], "b_times_U": b * U, "U": U,
        "b": np.broadcast_to(b, U.shape), "a": np.broadcast_to(a, U.shape),
        "q21": columns["setup_fig3_q21"], "f_variant": columns["setup_f_variant"],
        "scaling": columns["setup_scaling"],
        "band": band_labels(columns["setup_band_kind"], columns["setup_band_value"]),
        "score": np.asarray(score).ravel(), "fit": np.asarray(fit).ravel(), "stage": stage,
    })  # fmt: skip


def profile_figure(profile: pd.DataFrame, at_a0: pd.DataFrame | None = None, a0: float = 0.0):
    """The profile of each parameter: best score against its value (others free; dashed:
    at the printed a)."""
    from matplotlib.figure import Figure
    from matplotlib.ticker import NullFormatter

    params = [p for p in PARAMETERS if (profile["parameter"] == p).any()]
    fig = Figure(figsize=(9.0, 5.6))
    fig.subplots_adjust(left=0.07, right=0.98, bottom=0.1, top=0.88, hspace=0.55, wspace=0.3)
    top = int(profile["best_score"].max())
    for i, p in enumerate(params):
        ax = fig.add_subplot(2, 3, i + 1)
        for prof, style, label in ((profile, "-", "others free"),
                                   (at_a0, "--", f"a = {a0:g}")):  # fmt: skip
            if prof is None:
                continue
            rows = prof[prof["parameter"] == p].sort_values("value")
            v = rows["value"].to_numpy(float)
            ok = np.isfinite(v)
            ax.plot(v[ok], rows["best_score"].to_numpy()[ok], style, marker=".", ms=3,
                    color="0.2" if style == "-" else "tab:blue", lw=1, label=label)  # fmt: skip
            tied = rows["ties"].to_numpy(bool) & ok
            ax.plot(v[tied], rows["best_score"].to_numpy()[tied], "o", ms=4,
                    mfc="none" if style == "--" else "tab:red", color="tab:red")  # fmt: skip
        if p in ("b", "a", "b_times_U", "U"):
            ax.set_xscale("log")
            ax.xaxis.set_minor_formatter(NullFormatter())
        ax.axhline(top, color="tab:red", lw=0.6, ls=":")
        ax.set_title(f"{p} [{UNITS[p]}]", fontsize=9)
        ax.tick_params(labelsize=8)
        if i == 0:
            ax.legend(fontsize=7, loc="lower right")
        if i % 3 == 0:
            ax.set_ylabel("best score", fontsize=8)
    fig.suptitle("Best score against each unknown, the others free (red: tied at the best)",
                 fontsize=10)  # fmt: skip
    return fig
