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

from rwp.claims.expr import ExprError, parse

#: A filter value that equality compares with: text, a finite number or a boolean.
Scalar = str | bool | int | float

SETUPS = ("as_printed", "reading", "reconstructed")
Setup = Literal["as_printed", "reading", "reconstructed"]
_SETUPS: tuple[Setup, ...] = ("as_printed", "reading", "reconstructed")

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
    """Rows picked by ``where`` and one column (or a safe arithmetic expression,
    :mod:`rwp.claims.expr`: columns, numbers, ``+ - * /``, comparisons, ``abs``, ``min``,
    ``max``; nothing is run as code) reduced.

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
            check_condition(column, cond)
        return self


def _is_number(value: Any) -> bool:
    return isinstance(value, int | float) and not isinstance(value, bool)


def _check_scalar(place: str, value: Any) -> None:
    """A value equality can compare with: text, a boolean or a finite number."""
    if isinstance(value, str | bool):
        return
    if _is_number(value) and math.isfinite(value):
        return
    raise ValueError(f"{place}: expected text, a boolean or a finite number, got {value!r}")


def check_condition(column: str, cond: Any) -> None:
    """Refuse a ``where`` condition the evaluation could not use (one line naming it):
    ``{op: value}`` with ``op`` in :data:`FILTER_OPS`, ``lt``/``le``/``gt``/``ge`` a finite
    number, ``in``/``not_in`` a non-empty list of scalars, ``finite`` a boolean, equality a
    scalar."""
    if not isinstance(cond, dict):
        _check_scalar(f"where.{column}", cond)
        return
    if len(cond) != 1 or next(iter(cond)) not in FILTER_OPS:
        raise ValueError(f"where.{column}: expected {{op: value}} with op in {list(FILTER_OPS)}")
    op, value = next(iter(cond.items()))
    place = f"where.{column}.{op}"
    if op in ("in", "not_in"):
        if not isinstance(value, list) or not value:
            raise ValueError(f"{place}: expected a non-empty list")
        for item in value:
            _check_scalar(place, item)
    elif op in ("lt", "le", "gt", "ge"):
        if not (_is_number(value) and math.isfinite(value)):
            raise ValueError(f"{place}: expected a finite number, got {value!r}")
    elif op == "finite":
        if not isinstance(value, bool):
            raise ValueError(f"{place}: expected true or false, got {value!r}")
    else:
        _check_scalar(place, value)


class Premise(_Strict):
    """A premise of a claim: ``where`` (as in :class:`Selection`) must hold on ``all`` (or
    ``any``) of an experiment's rows, else the claim is ``not applicable`` there with the
    sentence ``otherwise`` as the reason.
    """

    where: dict[str, Any] = Field(min_length=1)
    rows: Literal["all", "any"] = "all"
    otherwise: Text

    @model_validator(mode="after")
    def _where_format(self) -> Premise:
        Selection(column="run_id", where=self.where)  # the same checks as a selection's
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
    """How the measured value is reduced: one selection, a difference or a ratio of two, or
    a pair.

    ``select`` alone gives its aggregate; with ``minus`` the difference
    ``select - minus``; with ``divide_by`` the ratio ``select / divide_by``; ``pair``
    gives :class:`Pair`'s largest difference.
    """

    select: Selection | None = None
    minus: Selection | None = None
    divide_by: Selection | None = None
    pair: Pair | None = None

    @model_validator(mode="after")
    def _one_kind(self) -> Measure:
        if (self.select is None) == (self.pair is None):
            raise ValueError("give exactly one of select or pair")
        if (self.minus is not None or self.divide_by is not None) and self.select is None:
            raise ValueError("minus and divide_by need select")
        if self.minus is not None and self.divide_by is not None:
            raise ValueError("give at most one of minus or divide_by")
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
        if not isinstance(self.value, bool) and not math.isfinite(self.value):
            raise ValueError(f"value must be finite, got {self.value!r}")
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
    setups: list[Setup] = Field(default_factory=lambda: list(_SETUPS), min_length=1)
    fallen_runs: Literal["fail", "ignore"] = "fail"
    applies_when: list[Premise] = Field(default_factory=list)
    #: True: the reason says when a selected law chatters (``u_sign_changes_per_s`` at
    #: least ``rwp.claims.evaluate.CHATTER_SWITCHES_PER_SAMPLE / Ts``): a relay's settling
    #: time or overlap is judged there, not a smooth response.
    note_chattering: StrictBool = False
    #: True: a statement the paper does not make (a question this replication asks); its
    #: rows carry ``beyond_paper`` and are counted apart from the paper's claims.
    beyond_paper: StrictBool = False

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
        if self.applies_when and self.source.kind not in ("metrics", "trajectories"):
            raise ValueError("applies_when needs source kind metrics or trajectories")
        self._check_columns()
        return self

    def selections(self) -> list[tuple[str, Selection]]:
        """Every selection of the measure, with its place (``measure.select``...)."""
        m = self.measure
        if m is None:
            return []
        found = [
            ("measure.select", m.select),
            ("measure.minus", m.minus),
            ("measure.divide_by", m.divide_by),
        ]
        if m.pair is not None:
            found += [("measure.pair.left", m.pair.left), ("measure.pair.right", m.pair.right)]
        return [(place, sel) for place, sel in found if sel is not None]

    def _check_columns(self) -> None:
        """Refuse an expression outside the safe grammar, and (for ``metrics`` and
        ``trajectories`` sources, whose columns are fixed by ``rwp.runs.tables``) a column
        that no result file has: a misspelling would otherwise make the claim silently
        ``not applicable``. Table columns are checked against the table when it is read."""
        known = known_columns(self.source.kind)
        for place, sel in self.selections():
            names: list[tuple[str, str]] = []
            if sel.expr is not None:
                try:
                    parsed = parse(sel.expr)
                except ExprError as exc:
                    raise ValueError(
                        f"claim {self.id!r}: {place}.expr {sel.expr!r}: {exc}"
                    ) from None
                names += [(f"{place}.expr", c) for c in parsed.columns]
            if sel.column is not None:
                names.append((f"{place}.column", sel.column))
            names += [(f"{place}.where", c) for c in sel.where]
            if known is None:
                continue
            if place.startswith("measure.pair") and self.measure and self.measure.pair:
                names.append(("measure.pair.align_on", self.measure.pair.align_on))
            for i, premise in enumerate(self.applies_when):
                names += [(f"applies_when.{i}.where", c) for c in premise.where]
            for where, name in names:
                if name not in known:
                    raise ValueError(f"claim {self.id!r}: {where}: {unknown_column(name, known)}")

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


def known_columns(kind: str) -> frozenset[str] | None:
    """The columns rows of a source kind can have (None: not known before reading)."""
    if kind not in ("metrics", "trajectories"):
        return None
    from rwp.runs import tables  # the result file layout; imported here: claims -> runs

    columns = set(tables.metrics_columns(with_reference=True))
    if kind == "trajectories":
        columns |= set(tables.TRAJECTORY_COLUMNS) | set(tables.REFERENCE_TRAJECTORY_COLUMNS)
    return frozenset(columns)


def unknown_column(name: str, known: frozenset[str] | set[str] | list[str]) -> str:
    """One line: the unknown column and the closest known names."""
    import difflib

    close = difflib.get_close_matches(name, sorted(known), n=3)
    hint = f"; did you mean {', '.join(repr(c) for c in close)}?" if close else ""
    return f"unknown column {name!r}{hint}"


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
