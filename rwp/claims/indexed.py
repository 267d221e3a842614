"""A result table indexed for the claims check: each ``where`` condition's mask and each
column's conversions computed once per table, and the measured value of an ungrouped
measure reduced over numpy arrays.

``rwp check`` evaluates every claim on every experiment it applies to, and the
``verdict_robustness`` analysis does so again under each perturbation: thousands of
reductions of the same few small tables (a ``metrics.csv`` has one row per run). Done with
:func:`rwp.claims.reduce.reduce_measure` each one filters and copies the whole frame and
groups it in pandas; most of the claims' conditions (``law: ioc``) and columns recur. An
:class:`IndexedRows` holds one table and, computed on first use, the masks and arrays the
claims read; :func:`measure_one` reduces a measure with them.

:func:`measure_one` gives exactly the value, type and error of ``reduce_measure(frame,
measure)`` (no grouping). It works on numpy arrays only where that is the same computation:
columns of a numpy numeric dtype (``float64``, ``int64``, ``bool``), the aggregates ``min``,
``max``, ``only``, ``count``, ``all`` and ``any`` (``mean`` sums in pandas' own order), and a
``min``/``max`` whose minimum is not a zero present with both signs (pandas and numpy pick
different ones of ``0.0`` and ``-0.0``). Anything else is reduced by ``reduce_measure``
itself, so the two paths cannot disagree.

The memo belongs to one :class:`IndexedRows`, made for one frame that nobody modifies (the
frames :class:`rwp.claims.evaluate.ResultFiles` hands out are shared read-only); the arrays
it hands out are read-only.
"""

from __future__ import annotations

from collections.abc import Callable, Hashable, Mapping
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import NDArray

from rwp.claims.expr import parse
from rwp.claims.reduce import (
    MissingColumn,
    NoRunMatches,
    SelectionError,
    as_bool,
    condition_mask,
    describe_where,
    is_blank,
    reduce_measure,
)
from rwp.claims.schema import Measure, Selection

#: Column dtypes whose values numpy reduces exactly as pandas does (no conversion needed).
NUMERIC_KINDS = ("f", "i", "b")


class _Fallback(Exception):
    """This reduction is not one numpy does exactly as pandas: reduce it with pandas."""


def _frozen(array: NDArray) -> NDArray:
    array = np.array(array)  # a copy of our own, never a view into the frame
    array.flags.writeable = False
    return array


def truthy(series: pd.Series) -> pd.Series:
    """A column of booleans (or their text) as booleans; anything else False."""
    return series.map(lambda v: v is True or v is np.True_ or v == "True").astype(bool)


class IndexedRows:
    """One result table and, computed once each, what the claims read of it.

    Parameters
    ----------
    frame : DataFrame
        The table; it must not be modified while this object is in use.
    """

    def __init__(self, frame: pd.DataFrame) -> None:
        self.frame = frame
        self.columns = frozenset(frame.columns)
        self._memo: dict[Hashable, Any] = {}

    def __len__(self) -> int:
        return len(self.frame)

    def cached(self, key: Hashable, make: Callable[[], Any]) -> Any:
        """``make()``, computed once per ``key`` for this table."""
        if key not in self._memo:
            self._memo[key] = make()
        return self._memo[key]

    def mask(self, column: str, cond: Any) -> NDArray:
        """:func:`~rwp.claims.reduce.condition_mask` of one condition (read-only).

        The key is the condition's ``repr``, which tells ``1``, ``1.0``, ``True`` and
        ``"1"`` apart (they select differently)."""
        if column not in self.columns:
            raise MissingColumn(column)
        return self.cached(
            ("mask", column, repr(cond)),
            lambda: _frozen(condition_mask(self.frame, column, cond)),
        )

    def where(self, where: Mapping[str, Any], skip: tuple[str, ...] = ()) -> NDArray:
        """Rows meeting every condition of ``where`` (but those on ``skip`` columns), as
        :func:`~rwp.claims.reduce.select_rows` selects them; a new array."""
        out = np.ones(len(self.frame), dtype=bool)
        for column, cond in where.items():
            if column not in skip:
                out &= self.mask(column, cond)
        return out

    def values(self, column: str) -> NDArray:
        """The column as a numpy array (read-only)."""
        return self.cached(("values", column), lambda: _frozen(self.frame[column].to_numpy()))

    def kind(self, column: str) -> str:
        """The numpy kind of the column's dtype (``"O"`` for anything not numpy's)."""
        dtype = self.frame[column].dtype
        return dtype.kind if isinstance(dtype, np.dtype) else "O"

    def numeric(self, column: str) -> NDArray:
        """``pd.to_numeric(column, errors="coerce")`` as floats (read-only)."""
        return self.cached(
            ("numeric", column),
            lambda: _frozen(pd.to_numeric(self.frame[column], errors="coerce").to_numpy(float)),
        )

    def boolean(self, column: str) -> NDArray:
        """:func:`~rwp.claims.reduce.as_bool` of the column (read-only)."""
        return self.cached(
            ("boolean", column), lambda: _frozen(as_bool(self.frame[column]).to_numpy())
        )

    def blank(self, column: str) -> NDArray:
        """:func:`~rwp.claims.reduce.is_blank` of the column (read-only)."""
        return self.cached(
            ("blank", column), lambda: _frozen(is_blank(self.frame[column]).to_numpy())
        )

    def truthy(self, column: str) -> NDArray:
        """:func:`truthy` of the column (read-only)."""
        return self.cached(
            ("truthy", column), lambda: _frozen(truthy(self.frame[column]).to_numpy())
        )

    def text_is_true(self, column: str) -> NDArray:
        """Whether the column's text is ``"True"`` (read-only)."""
        return self.cached(
            ("text_true", column),
            lambda: _frozen((self.frame[column].astype(str) == "True").to_numpy()),
        )


def indexed(rows: pd.DataFrame | IndexedRows) -> IndexedRows:
    """``rows`` as an :class:`IndexedRows` (a new one, with an empty memo, for a frame)."""
    return rows if isinstance(rows, IndexedRows) else IndexedRows(rows)


# ----------------------------------------------------------------------------- reductions


def _selection_array(rows: IndexedRows, selection: Selection, mask: NDArray) -> NDArray:
    """The values a selection reduces, on the selected rows (as
    :func:`~rwp.claims.reduce.selection_values`); :class:`_Fallback` for a column that is
    not numpy numeric."""
    if selection.column is not None:
        if selection.column not in rows.columns:
            raise MissingColumn(selection.column)
        if rows.kind(selection.column) not in NUMERIC_KINDS:
            raise _Fallback
        return rows.values(selection.column)[mask]
    parsed = parse(selection.expr or "")
    missing = [c for c in parsed.columns if c not in rows.columns]
    if missing:
        raise MissingColumn(missing[0])
    if any(rows.kind(c) not in NUMERIC_KINDS for c in parsed.columns):
        raise _Fallback
    columns = {c: rows.numeric(c)[mask] for c in parsed.columns}
    n = int(mask.sum())
    return np.array(np.broadcast_to(parsed.evaluate(columns), (n,)))


def _extreme(values: NDArray, how: str) -> Any:
    """``min``/``max`` skipping NaN (NaN where every value is), as pandas gives it."""
    if values.dtype.kind != "f":
        return values.min() if how == "min" else values.max()
    present = values[~np.isnan(values)]
    if present.size == 0:
        return np.float64(np.nan)
    best = present.min() if how == "min" else present.max()
    if best == 0:
        zeros = np.signbit(present[present == 0])
        if zeros.any() and not zeros.all():  # which zero pandas keeps is its own business
            raise _Fallback
    return best


def _aggregate_one(values: NDArray, how: str) -> Any:
    """One group's aggregate (see :func:`~rwp.claims.reduce.reduce_selection`); ``all`` and
    ``any`` of booleans only (other values: :class:`_Fallback`)."""
    if how in ("all", "any"):
        if values.dtype != bool:
            raise _Fallback
        return np.bool_(values.all() if how == "all" else values.any())
    if how == "only":
        if len(values) != 1:
            raise SelectionError(f"expected exactly one run, found {len(values)}")
        return values[0]
    if how == "count":
        return np.float64(len(values))
    if how in ("min", "max"):
        return _extreme(values, how)
    raise _Fallback  # mean: summed in pandas' order


def select_one(rows: IndexedRows, selection: Selection) -> tuple[Any, int, int]:
    """``(value, n, n_fell)`` of one selection over all the rows (no grouping), exactly as
    :func:`~rwp.claims.reduce.reduce_selection` gives them; :class:`_Fallback` where numpy
    would not compute the same."""
    mask = rows.where(selection.where)
    if not mask.any() or not rows.columns:
        error = NoRunMatches if len(rows) and rows.columns else SelectionError
        raise error(f"no run matches {describe_where(selection.where)}")
    column, how = selection.column, selection.aggregate
    if how in ("all", "any") and column is not None:  # as_bool is element by element
        if column not in rows.columns:
            raise MissingColumn(column)
        if rows.blank(column)[mask].all():  # only blanks: no value (as reduce_selection)
            value = np.float64(np.nan)
        else:
            value = _aggregate_one(rows.boolean(column)[mask], how)
    else:
        value = _aggregate_one(_selection_array(rows, selection, mask), how)
    n_fell = int(rows.boolean("fell")[mask].sum()) if "fell" in rows.columns else 0
    return value, int(mask.sum()), n_fell


def measure_one(rows: pd.DataFrame | IndexedRows, measure: Measure) -> tuple[Any, int, int]:
    """``(value, n, n_fell)`` of a measure over all the rows: the one row of
    ``reduce_measure(frame, measure)`` (same value and type, same errors), through the
    memo of ``rows`` where numpy computes the same, by ``reduce_measure`` otherwise."""
    table = indexed(rows)
    if measure.select is None:
        raise SelectionError("a pair measure needs trajectories (see pair_difference)")
    try:
        left = select_one(table, measure.select)
        other = measure.minus if measure.minus is not None else measure.divide_by
        if other is None:
            return left
        right = select_one(table, other)
    except _Fallback:
        out = reduce_measure(table.frame, measure)
        return out["value"].iloc[0], int(out["n"].iloc[0]), int(out["n_fell"].iloc[0])
    a, b = np.float64(left[0]), np.float64(right[0])
    with np.errstate(invalid="ignore", divide="ignore"):
        if measure.minus is not None:
            value = a - b
        else:
            value = a / b if b != 0 else np.float64(np.nan)
    return value, left[1] + right[1], left[2] + right[2]
