"""The published claims as data: pydantic models of ``experiments/claims.yaml``.

Every checkable statement of the paper is one :class:`Claim`: where it stands (section or
figure and a short quote), the statement, where its measured value comes from
(:class:`Source`), how that value is reduced from rows (:class:`Measure`), and how it is
compared with the published value (:class:`Comparison`), with the tolerance and its
justification. Unknown keys are refused everywhere.

Sources
-------
``metrics``       ``results/<stem>/metrics.csv`` of simulation specs (one row per run).
``trajectories``  ``results/<stem>/trajectories.parquet`` (long format), joined with the run's
                  ``metrics.csv`` row on ``run_id`` so that rows can be filtered by law.
``table``         ``results/<stem>/<table>.csv`` of an analysis spec.
``summary``       one key of ``results/<stem>/summary.json`` of an analysis spec (``key``,
                  for the claim's one setup), or several (``keys``: one per setup and
                  label, each a row of the claims table).
"""

from __future__ import annotations

import math
from typing import Annotated, Any, Literal

from pydantic import BaseModel, ConfigDict, Field, StrictBool, model_validator

SETUPS = ("as_printed", "reading", "reconstructed")
Setup = Literal["as_printed", "reading", "reconstructed"]

#: Row-filter operators: ``{column: value}`` means ``eq``; ``{column: {op: value}}`` otherwise.
FILTER_OPS = ("eq", "ne", "lt", "le", "gt", "ge", "in", "not_in", "finite")
#: Reductions of the selected rows of one column to one value.
AGGREGATES = ("min", "max", "mean", "all", "any", "only", "count")
#: Comparisons of a measured value with the published one.
COMPARE_OPS = ("approx", "le", "lt", "ge", "gt", "eq")

Text = Annotated[str, Field(min_length=1)]
Identifier = Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Where(_Strict):
    """Where the claim stands in the paper, with a short verbatim quote."""

    section: Text
    quote: Text


class Selection(_Strict):
    """Rows picked by ``where`` and one column (or a ``pandas.eval`` expression) reduced.

    ``where`` maps a column to a value (equality) or to ``{op: value}`` with ``op`` in
    :data:`FILTER_OPS` (``finite`` takes ``true``/``false``).
    """

    column: str | None = None
    expr: str | None = None
    where: dict[str, Any] = Field(default_factory=dict)
    aggregate: Literal["min", "max", "mean", "all", "any", "only", "count"] = "only"

    @model_validator(mode="after")
    def _one_value(self) -> Selection:
        if (self.column is None) == (self.expr is None):
            raise ValueError("give exactly one of column or expr")
        for column, cond in self.where.items():
            if isinstance(cond, dict):
                if len(cond) != 1 or next(iter(cond)) not in FILTER_OPS:
                    raise ValueError(
                        f"where.{column}: expected {{op: value}} with op in {list(FILTER_OPS)}"
                    )
                op, value = next(iter(cond.items()))
                if op in ("in", "not_in") and not isinstance(value, list):
                    raise ValueError(f"where.{column}.{op}: expected a list")
                numeric = isinstance(value, int | float) and not isinstance(value, bool)
                if op in ("lt", "le", "gt", "ge") and not numeric:
                    raise ValueError(f"where.{column}.{op}: expected a number, got {value!r}")
        return self


class Pair(_Strict):
    """Largest sample-by-sample difference between two selected signals (aligned on ``k``).

    ``relative``: divided by ``|left|`` at the first aligned sample (``|x1(0)|`` for x1).
    """

    left: Selection
    right: Selection
    align_on: str = "k"
    relative: StrictBool = True


class Measure(_Strict):
    """How the measured value is reduced: one selection, a difference of two, or a pair.

    ``select`` alone gives its aggregate; with ``minus`` the difference
    ``select - minus``; ``pair`` gives :class:`Pair`'s largest difference.
    """

    select: Selection | None = None
    minus: Selection | None = None
    pair: Pair | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Measure:
        if (self.select is None) == (self.pair is None):
            raise ValueError("give exactly one of select or pair")
        if self.minus is not None and self.select is None:
            raise ValueError("minus needs select")
        return self


class SummaryKey(_Strict):
    """One summary key a claim reads, the setup it stands for, and a label for the row."""

    setup: Setup
    key: Text
    label: str = ""


class Source(_Strict):
    """Which result files the measured value comes from.

    ``experiments``: glob patterns on spec stems in the experiments folder; ``figure``: keep
    only simulation specs drawing one of these figures; ``analysis``: keep only analysis
    specs running this registered analysis.
    """

    kind: Literal["metrics", "trajectories", "table", "summary"]
    experiments: list[str] = Field(default_factory=lambda: ["*"], min_length=1)
    figure: list[Literal["fig2", "fig3", "none"]] | None = None
    analysis: str | None = None
    table: str | None = None
    key: str | None = None
    keys: list[SummaryKey] | None = None

    @model_validator(mode="after")
    def _consistent(self) -> Source:
        if self.kind in ("table", "summary") and self.analysis is None:
            raise ValueError(f"kind {self.kind} needs analysis")
        if self.kind == "table" and self.table is None:
            raise ValueError("kind table needs table")
        if self.kind == "summary" and (self.key is None) == (self.keys is None):
            raise ValueError("kind summary needs exactly one of key or keys")
        if self.kind != "summary" and (self.key is not None or self.keys is not None):
            raise ValueError("key and keys are only for kind summary")
        return self


class Comparison(_Strict):
    """``measured op value``, with tolerance.

    ``approx``: ``|measured - value| <= max(abs, rel |value|)``. ``le``/``lt``:
    ``measured <= value + tol`` / ``<``; ``ge``/``gt``: ``measured >= value - tol`` / ``>``,
    where ``tol = max(abs, rel |value|)``. ``eq`` is exact (booleans, counts).
    ``require_finite``: an infinite measured value (did not settle) fails the claim.
    """

    op: Literal["approx", "le", "lt", "ge", "gt", "eq"]
    value: float | StrictBool
    abs: float = 0.0
    rel: float = 0.0
    require_finite: StrictBool = True

    @model_validator(mode="after")
    def _tolerances(self) -> Comparison:
        if not (math.isfinite(self.abs) and math.isfinite(self.rel)):
            raise ValueError("tolerances must be finite")
        if self.abs < 0 or self.rel < 0:
            raise ValueError("tolerances must not be negative")
        if self.op == "approx" and self.abs == 0 and self.rel == 0:
            raise ValueError("approx needs abs or rel")
        if isinstance(self.value, bool) and self.op != "eq":
            raise ValueError("a boolean value needs op eq")
        return self

    @property
    def tolerance(self) -> float:
        """Absolute tolerance ``max(abs, rel |value|)``."""
        return max(self.abs, self.rel * abs(float(self.value)))


class Claim(_Strict):
    """One checkable statement of the paper."""

    id: Identifier
    where: Where
    statement: Text
    source: Source
    measure: Measure | None = None
    compare: Comparison
    unit: str = ""
    tolerance_note: Text
    setups: list[Setup] = Field(default_factory=lambda: list(SETUPS), min_length=1)
    fallen_runs: Literal["fail", "ignore"] = "fail"

    @model_validator(mode="after")
    def _measure_matches_source(self) -> Claim:
        src = self.source
        single = src.kind == "table" or (src.kind == "summary" and src.keys is None)
        if single and len(self.setups) != 1:
            raise ValueError(f"a {src.kind} claim without keys lists exactly one setup")
        if src.keys is not None:
            labels = [(k.setup, k.label) for k in src.keys]
            if len(set(labels)) != len(labels):
                raise ValueError("source.keys: (setup, label) pairs must be unique")
        if self.source.kind == "summary" and self.measure is not None:
            raise ValueError("a summary claim takes no measure")
        if self.source.kind != "summary" and self.measure is None:
            raise ValueError(f"a {self.source.kind} claim needs a measure")
        if self.measure is not None and self.measure.pair is not None:
            if self.source.kind != "trajectories":
                raise ValueError("measure.pair needs source kind trajectories")
        return self

    @property
    def published(self) -> str:
        """The published value with its comparison, for the claims table."""
        c = self.compare
        unit = f" {self.unit}" if self.unit else ""
        if c.op == "approx":
            tol = f" ± {c.rel:.0%}" if c.rel and not c.abs else f" ± {c.tolerance:g}{unit}"
            return f"≈ {c.value:g}{unit}{tol}"
        if c.op == "eq":
            return f"= {c.value}{unit}"
        symbol = {"le": "≤", "lt": "<", "ge": "≥", "gt": ">"}[c.op]
        tol = f" (tol. {c.tolerance:g})" if c.tolerance else ""
        return f"{symbol} {c.value:g}{unit}{tol}"


class ClaimsFile(_Strict):
    """``experiments/claims.yaml``: a list of claims with unique ids."""

    claims: list[Claim] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique_ids(self) -> ClaimsFile:
        seen: set[str] = set()
        for claim in self.claims:
            if claim.id in seen:
                raise ValueError(f"duplicate claim id {claim.id!r}")
            seen.add(claim.id)
        return self

    def get(self, claim_id: str) -> Claim:
        """The claim with this id (``KeyError`` naming the known ids)."""
        for claim in self.claims:
            if claim.id == claim_id:
                return claim
        raise KeyError(f"unknown claim {claim_id!r}; known: {[c.id for c in self.claims]}")
