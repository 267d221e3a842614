"""The edges of the tie set, bracketed: a tie and a non-tie within a stated resolution.

A coarse grid says of an edge only that "the next grid value scores less"; a tie region
narrower than a step, or one beyond the grid's end, is never seen. Here each edge of a
stated range is *measured*: from the most extreme tie cell on that side, a compass search
steps outward along the parameter (and, to follow a ridge that runs oblique to the axis,
diagonally in the parameter's partner of the (x1(0), b U) plane); while a step lands on a
tie it moves there (the range is widened, downward as well as upward), and when no step
ties it halves the step, until the step is within the parameter's resolution. The edge is
then ``lo in (non_tie, tie]`` (or ``hi in [tie, non_tie)``), with its cause:

- ``observable``: which observables the best point of the non-tie cell misses that the
  tie keeps (the first to fail beyond the edge);
- ``fall rule``: the non-tie starts beyond 90 deg, where the replication's fall rule
  (|x1| > pi/2 counts as fallen) has the bar fallen at k = 0, whatever the law does;
- ``physical domain``: the tie sits at the end of the parameter's domain (x1(0) at 179 deg,
  b at :data:`rwp.analyses.identifiability.B_LIMIT`, where kappa reaches 2/Ts): nothing
  lies beyond to bracket it;
- ``grid limit``: the search stopped (its round cap) with the edge still tying;
- ``in pieces``: a tie known from elsewhere lies beyond the walk's bracket (the set has a
  piece the walk did not reach): the edge is that tie, unbracketed.

Cells are ``(x1(0) deg, a, b, U)``; a cell ties when its best point (over the f variant,
scaling, q21 and band) reaches the tie ``level``. :func:`refine_edges` takes the cells known
so far and a function that scores new cells, so it can be run (and tested) on any score.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np
import pandas as pd

#: The columns of a cell table (one row per cell; ``missed``: bit i set where the cell's best
#: point misses observable i, -1 where unknown).
CELL_COLUMNS = ("x1_0_deg", "a", "b", "U", "b_times_U", "score", "fit", "missed")
#: x1(0) beyond this (deg) has fallen at k = 0 under the fall rule |x1| > pi/2.
FALL_DEG = 90.0


@dataclass(frozen=True)
class Axis:
    """One refined parameter: ``log`` axes step by ratios (``step`` and ``resolution`` in
    ln units), linear ones by differences; ``lo``/``hi``: its domain (``lo`` excluded, a
    value at ``hi`` is the last one searched, ``inf``: none)."""

    name: str
    step: float
    resolution: float
    log: bool = False
    lo: float = 0.0
    hi: float = math.inf
    #: Why ``hi`` ends the domain (the cause of an edge that ties there).
    hi_cause: str = "physical domain"

    def move(self, value: float, delta: float) -> float:
        """``value`` moved by ``delta`` (a ratio ``exp(delta)`` on a log axis), clipped to
        the domain's searched end ``hi``; NaN below the domain."""
        out = value * math.exp(delta) if self.log else value + delta
        if out <= self.lo:
            return math.nan
        return min(out, self.hi)

    def width(self, tie: float, non_tie: float) -> float:
        """The bracket's width in the axis' own units."""
        return abs(math.log(non_tie / tie)) if self.log else abs(non_tie - tie)

    def resolution_text(self) -> str:
        """The resolution as people read it."""
        if self.log:
            return f"ratio {math.exp(self.resolution):.3g}"
        return f"{self.resolution:g}"


@dataclass
class Edge:
    """One measured edge. ``tie``: the extreme tied value; ``non_tie``: the value beyond
    it that scores less (None where the tie sits at the domain's end or the search
    stopped); ``width``: their distance (axis units); ``cause``: see the module docstring;
    ``missed``: observables (indices) the non-tie misses that the tie keeps; ``cell``: the
    tie cell ``{x1_0_deg, a, b, U, b_times_U}``."""

    parameter: str
    side: str
    tie: float
    non_tie: float | None
    width: float | None
    resolution: float
    cause: str
    missed: list[int] = field(default_factory=list)
    cell: dict[str, float] = field(default_factory=dict)
    rounds: int = 0
    #: The non-tie cell beyond the edge (empty where none).
    beyond: dict[str, float] = field(default_factory=dict)

    @property
    def bracketed(self) -> bool:
        """A tie and a non-tie within the resolution."""
        return (
            self.non_tie is not None
            and self.width is not None
            and (self.width <= self.resolution * (1 + 1e-9))
        )


def cell_key(x1: float, a: float, b: float, U: float) -> tuple[float, float, float, float]:
    """A cell's key, rounded so that one cell reached twice is one key."""
    return (round(float(x1), 9), float(f"{a:.12g}"), float(f"{b:.12g}"), float(f"{U:.12g}"))


def cell_table(points: pd.DataFrame) -> pd.DataFrame:
    """One row per cell of a point frame: its best point (score descending, fit ascending)."""
    cols = [c for c in CELL_COLUMNS if c in points.columns]
    frame = points[cols].copy()
    if "missed" not in frame.columns:
        frame["missed"] = -1
    best = frame.sort_values(["score", "fit"], ascending=[False, True], kind="stable")
    best = best.drop_duplicates(["x1_0_deg", "a", "b", "U"])
    return best.reset_index(drop=True)


def _coords(row: Mapping[str, Any]) -> dict[str, float]:
    return {k: float(row[k]) for k in ("x1_0_deg", "a", "b", "b_times_U")}


def _cell(c: Mapping[str, float]) -> tuple[float, float, float, float]:
    return cell_key(c["x1_0_deg"], c["a"], c["b"], c["b_times_U"] / c["b"])


@dataclass
class _Walk:
    axis: Axis
    side: str
    at: dict[str, float]
    step: float
    jiggle: tuple[Axis, ...]
    level: int = 0
    done: Edge | None = None
    rounds: int = 0

    @property
    def sign(self) -> int:
        return -1 if self.side == "lo" else 1

    def candidates(self) -> list[dict[str, float]]:
        """The straight step outward first, then the diagonal ones."""
        p = self.axis.name
        straight = dict(self.at)
        straight[p] = self.axis.move(self.at[p], self.sign * self.step)
        while not math.isfinite(straight[p]) and self.step > self.axis.resolution:
            self.step /= 2  # near the domain's lower end: smaller steps
            straight[p] = self.axis.move(self.at[p], self.sign * self.step)
        if not math.isfinite(straight[p]):
            return []
        out = [straight]
        for q in self.jiggle:
            hq = q.step * self.step / self.axis.step
            for s in (-1, 1, -3, 3):  # a ridge steeper than the steps' ratio, too
                c = dict(straight)
                c[q.name] = q.move(straight[q.name], s * hq)
                if math.isfinite(c[q.name]):
                    out.append(c)
        return out


class CellScores:
    """The cells scored so far and the function that scores new ones.

    ``evaluate(cells)`` returns a cell table (:data:`CELL_COLUMNS`) of the given cells (one
    row each, any order)."""

    def __init__(self, known: pd.DataFrame, evaluate: Callable[[list[tuple]], pd.DataFrame]):
        self.evaluate = evaluate
        self.rows: dict[tuple, dict[str, Any]] = {}
        self.new: list[dict[str, Any]] = []
        for row in cell_table(known).to_dict("records"):
            self.rows.setdefault(cell_key(row["x1_0_deg"], row["a"], row["b"], row["U"]), row)

    def get(self, coords: Sequence[Mapping[str, float]], known_missed: bool = False
            ) -> list[dict[str, Any]]:  # fmt: skip
        """The cell rows of ``coords`` (scoring the new cells in one call; with
        ``known_missed``, also the cells whose missed observables are not known)."""
        keys = [_cell(c) for c in coords]
        todo = list(
            dict.fromkeys(
                k
                for k in keys
                if k not in self.rows or (known_missed and int(self.rows[k]["missed"]) < 0)
            )
        )
        if todo:
            scored = self.evaluate(todo)
            for row in scored.to_dict("records"):
                key = cell_key(row["x1_0_deg"], row["a"], row["b"], row["U"])
                self.rows[key] = row
                self.new.append(row)
            missing = [k for k in todo if k not in self.rows]
            if missing:
                raise ValueError(f"evaluate returned no row for cells {missing[:3]}")
        return [self.rows[k] for k in keys]

    def table(self) -> pd.DataFrame:
        return pd.DataFrame(list(self.rows.values()))


def _missed_bits(mask: Any) -> set[int]:
    m = int(mask) if mask is not None and np.isfinite(float(mask)) else -1
    if m < 0:
        return set()
    return {i for i in range(64) if m >> i & 1}


@dataclass(frozen=True)
class Job:
    """One set of edges to measure: the tie ``level``, the ``axes``, the diagonal partners
    (``jiggle``), the tie cells to start from (``select``) and ``group`` (see
    :func:`refine_edges`)."""

    level: int
    axes: tuple[Axis, ...]
    jiggle: Mapping[str, Sequence[Axis]] = field(default_factory=dict)
    select: Callable[[pd.DataFrame], pd.Series] | None = None
    group: str | None = None
    #: The edges measured (both by default).
    sides: tuple[str, ...] = ("lo", "hi")


def refine_edges(
    scores: CellScores, level: int, axes: Sequence[Axis],
    jiggle: Mapping[str, Sequence[Axis]] | None = None,
    select: Callable[[pd.DataFrame], pd.Series] | None = None, max_rounds: int = 40,
    group: str | None = None,
) -> list[Edge]:  # fmt: skip
    """Both edges of every axis of the cells at ``level`` (see the module docstring).

    ``select`` restricts the tie cells the walks start from (e.g. to the printed a);
    ``jiggle[name]``: the partner axes a walk along ``name`` also steps in diagonally;
    ``group``: a column (e.g. ``b``) whose every tied value starts walks of its own, the
    edge being the most extreme of them (a set in pieces is not missed). All walks advance
    together, one batch of new cells per round.
    """
    job = Job(level, tuple(axes), jiggle or {}, select, group)
    return refine_jobs(scores, [job], max_rounds)[0]


def _walks(table: pd.DataFrame, job: Job) -> list[_Walk]:
    tied = table[table["score"] >= job.level]
    if job.select is not None:
        tied = tied[job.select(tied)]
    if tied.empty:
        return []
    walks = []
    pieces = [tied] if job.group is None else [g for _, g in tied.groupby(job.group)]
    for axis in job.axes:
        for side in job.sides:
            for piece in pieces:
                order = piece.sort_values([axis.name, "fit"], ascending=[side == "lo", True],
                                          kind="stable")  # fmt: skip
                jig = tuple(job.jiggle.get(axis.name, ()))
                start = _coords(order.iloc[0])
                walks.append(_Walk(axis, side, start, axis.step, jig, level=job.level))
    return walks


def refine_jobs(scores: CellScores, jobs: Sequence[Job], max_rounds: int = 40) -> list[list[Edge]]:
    """:func:`refine_edges` of several jobs at once, their walks advancing together (one
    batch of new cells per round for all); one list of edges per job."""
    table = scores.table()
    per_job = [_walks(table, job) for job in jobs]
    walks = [w for ws in per_job for w in ws]
    for _ in range(max_rounds):
        active = [w for w in walks if w.done is None]
        if not active:
            break
        proposals = {}
        for w in active:
            cands = w.candidates()
            if not cands:  # the next step leaves the domain below: its end is the edge
                w.done = Edge(w.axis.name, w.side, w.at[w.axis.name], None, None,
                              w.axis.resolution, "physical domain", cell=dict(w.at),
                              rounds=w.rounds)  # fmt: skip
                continue
            proposals[id(w)] = cands
        flat = [c for cs in proposals.values() for c in cs]
        rows = iter(scores.get(flat)) if flat else iter(())
        for w in active:
            if w.done is not None:
                continue
            cands = proposals[id(w)]
            got = [next(rows) for _ in cands]
            w.rounds += 1
            _step(w, cands, got, scores)
    out = []
    table = scores.table()
    for job, ws in zip(jobs, per_job, strict=True):
        best: dict[tuple[str, str], Edge] = {}
        for w in ws:
            e = w.done or Edge(w.axis.name, w.side, w.at[w.axis.name], None, None,
                               w.axis.resolution, "grid limit", cell=dict(w.at),
                               rounds=w.rounds)  # fmt: skip
            key = (e.parameter, e.side)
            sign = -1 if e.side == "lo" else 1
            if key not in best or sign * (e.tie - best[key].tie) > 0:
                best[key] = e
        out.append([_settle(e, table, job) for e in best.values()])
    # which observables fail first beyond each edge: both cells of every bracket, at once
    bracketed = [e for es in out for e in es if e.beyond]
    if bracketed:
        rows = scores.get([c for e in bracketed for c in (e.beyond, e.cell)], known_missed=True)
        for k, e in enumerate(bracketed):
            row, tie_row = rows[2 * k], rows[2 * k + 1]
            e.missed = sorted(_missed_bits(row["missed"]) - _missed_bits(tie_row["missed"]))
    return out


def _settle(e: Edge, table: pd.DataFrame, job: Job) -> Edge:
    """The edge at the most extreme tie known (another walk may have found one beyond the
    walk's own, inside its bracket); a known tie beyond the bracket leaves the edge
    unbracketed (``in pieces``: the set has a piece beyond the walk's reach)."""
    tied = table[table["score"] >= job.level]
    if job.select is not None:
        tied = tied[job.select(tied)]
    if tied.empty:
        return e
    sign = -1 if e.side == "lo" else 1
    values = tied[e.parameter].to_numpy(float)
    far = float(values.max() if sign > 0 else values.min())
    if sign * (far - e.tie) <= 0:
        return e
    row = tied.iloc[int(np.argmax(sign * values))]
    cell = _coords(row)
    if e.non_tie is not None and sign * (far - e.non_tie) < 0:
        axis = next(a for a in job.axes if a.name == e.parameter)
        return Edge(e.parameter, e.side, far, e.non_tie, axis.width(far, e.non_tie),
                    e.resolution, e.cause, e.missed, cell, e.rounds, e.beyond)  # fmt: skip
    return Edge(e.parameter, e.side, far, None, None, e.resolution, "in pieces", [], cell,
                e.rounds)  # fmt: skip


def _step(w: _Walk, cands: list[dict[str, float]], got: list[dict[str, Any]],
          scores: CellScores) -> None:  # fmt: skip
    """One round of a walk: move to an outward tie, or halve the step, or finish."""
    level, p = w.level, w.axis.name
    outward = [c for c, r in zip(cands, got, strict=True)
               if r["score"] >= level and w.sign * (c[p] - w.at[p]) > 0]  # fmt: skip
    if outward:
        w.at = outward[0]
        return
    straight = cands[0]
    if w.at[p] >= w.axis.hi and w.side == "hi":
        w.done = Edge(p, w.side, w.at[p], None, None, w.axis.resolution,
                      w.axis.hi_cause, cell=dict(w.at), rounds=w.rounds)  # fmt: skip
        return
    width = w.axis.width(w.at[p], straight[p])
    if width <= w.axis.resolution * (1 + 1e-9):
        beyond = straight["x1_0_deg"]
        if p == "x1_0_deg" and w.side == "hi" and beyond > FALL_DEG >= w.at[p]:
            cause = "fall rule"
        else:
            cause = "observable"
        w.done = Edge(p, w.side, w.at[p], straight[p], width, w.axis.resolution, cause, [],
                      dict(w.at), w.rounds, dict(straight))  # fmt: skip
        return
    w.step /= 2
