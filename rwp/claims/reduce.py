"""Reduce result rows to a claim's measured value and compare it with the published value.

Pure functions over ``pandas`` frames and ``numpy`` arrays, shared by ``rwp check``
(:mod:`rwp.claims.evaluate`, one experiment at a time, no grouping) and by the
reconstruction search (:mod:`rwp.analyses.search`, thousands of candidate setups at once,
grouped by the setup columns), so that both score a claim with the same code.

A reduction returns a frame with the group columns (none for ``rwp check``) and
``value`` (the measured value), ``n`` (rows selected) and ``n_fell`` (selected runs whose
bar fell or that diverged, where the rows carry a ``fell`` column).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd
from numpy.typing import ArrayLike, NDArray

from rwp.claims.expr import parse
from rwp.claims.schema import Comparison, Measure, Selection


class SelectionError(Exception):
    """A selection cannot be evaluated on these rows (missing column, no rows, ambiguity)."""


class NoRunMatches(SelectionError):
    """A selection's ``where`` matches none of the rows of a table that has rows: the
    claims file names a run the experiment does not have (a misspelt or renamed label).
    The claims check refuses it rather than judge the claim "not applicable"."""

    def refusal(self, claim_id: str, where: object) -> str:
        """The one-line refusal of claim ``claim_id`` on the results at ``where``."""
        return (
            f"claim {claim_id!r}: {self} in {where}; the claims file names a run this "
            "experiment does not have (a misspelt or renamed label?)"
        )


class MissingColumn(SelectionError):
    """A column a selection names is not in the rows (``column`` holds its name)."""

    def __init__(self, column: str) -> None:
        super().__init__(f"no column {column!r} in the results")
        self.column = column


def as_bool(series: pd.Series) -> pd.Series:
    """A column as booleans: ``True``/``False`` (``1``/``0``) and the text ``"True"``/``"False"``
    as such, anything else False."""
    if series.dtype == bool:
        return series
    mapped = series.map({True: True, False: False, "True": True, "False": False})
    return mapped.astype("boolean").fillna(False).astype(bool)


def condition_mask(frame: pd.DataFrame, column: str, cond: Any) -> NDArray:
    """Rows of ``frame`` meeting one ``where`` condition (see :class:`Selection`)."""
    if column not in frame.columns:
        raise MissingColumn(column)
    series = frame[column]
    op, value = next(iter(cond.items())) if isinstance(cond, Mapping) else ("eq", cond)
    if isinstance(value, bool) or op == "finite":
        if op == "finite":
            finite = np.isfinite(pd.to_numeric(series, errors="coerce").to_numpy(float))
            return finite if value else ~finite
        series = as_bool(series)
    if op in ("in", "not_in"):
        inside = series.isin(list(value)).to_numpy()
        return inside if op == "in" else ~inside
    if op in ("lt", "le", "gt", "ge"):
        numbers = pd.to_numeric(series, errors="coerce").to_numpy(float)
        with np.errstate(invalid="ignore"):
            return {
                "lt": numbers < value,
                "le": numbers <= value,
                "gt": numbers > value,
                "ge": numbers >= value,
            }[op]
    equal = (series == value).to_numpy(bool)
    return equal if op == "eq" else ~equal


def describe_where(where: Mapping[str, Any]) -> str:
    """A short text of a ``where`` mapping, for reasons."""
    parts = []
    for column, cond in where.items():
        op, value = next(iter(cond.items())) if isinstance(cond, Mapping) else ("eq", cond)
        symbol = {"eq": "=", "ne": "!=", "lt": "<", "le": "<=", "gt": ">", "ge": ">="}.get(op)
        parts.append(
            f"{column}{symbol}{value:g}"
            if symbol and isinstance(value, float)
            else f"{column}{symbol}{value}"
            if symbol
            else f"{column} {op} {value}"
        )
    return ", ".join(parts) or "all rows"


def select_rows(frame: pd.DataFrame, where: Mapping[str, Any]) -> pd.DataFrame:
    """The rows of ``frame`` meeting every condition of ``where``."""
    mask = np.ones(len(frame), dtype=bool)
    for column, cond in where.items():
        mask &= condition_mask(frame, column, cond)
    return frame.loc[mask]


def selection_values(rows: pd.DataFrame, selection: Selection) -> pd.Series:
    """The column (or safe expression, :mod:`rwp.claims.expr`) a selection reduces, on its
    rows. The expression was checked when the claims file was loaded; it is parsed again
    here (cheap), never run as code."""
    if selection.column is not None:
        if selection.column not in rows.columns:
            raise MissingColumn(selection.column)
        return rows[selection.column]
    parsed = parse(selection.expr or "")
    missing = [c for c in parsed.columns if c not in rows.columns]
    if missing:
        raise MissingColumn(missing[0])
    columns = {c: pd.to_numeric(rows[c], errors="coerce").to_numpy(float) for c in parsed.columns}
    values = np.broadcast_to(parsed.evaluate(columns), (len(rows),))
    return pd.Series(values, index=rows.index)


def is_missing(value: Any) -> bool:
    """Whether one measured value is missing: None, NaN, ``pd.NA``, or blank or ``nan``
    text (a value read back from a table); a boolean or a number never is."""
    if value is None or value is pd.NA or value is pd.NaT:
        return True
    if isinstance(value, str):
        return value.strip().lower() in ("", "nan")
    if isinstance(value, bool | np.bool_):
        return False
    try:
        return math.isnan(float(value))
    except (TypeError, ValueError):
        return False


def is_blank(series: pd.Series) -> pd.Series:
    """Values that are not there: NaN, None or blank text."""
    return series.isna() | (series.astype(str).str.strip() == "")


def _aggregate(values: pd.Series, how: str, by: Sequence[pd.Series] | None) -> pd.Series:
    boolean = how in ("all", "any")
    if boolean:
        blank = is_blank(values) if values.dtype == object else values.isna()
        values = as_bool(values)
    else:
        values = pd.to_numeric(values, errors="coerce")
    keys = list(by) if by else np.zeros(len(values), dtype=int)
    grouped = values.groupby(keys, sort=True)
    if boolean:  # a blank counts as False, but a group of blanks only has no value at all
        present = (~blank).groupby(keys, sort=True).any()
        value = getattr(grouped, how)()
        return value if present.all() else value.astype(object).where(present, np.nan)
    if how == "only":
        counts = grouped.size()
        if (counts != 1).any():
            bad = int(counts[counts != 1].iloc[0])
            raise SelectionError(f"expected exactly one run, found {bad}")
        return grouped.first()
    if how == "count":
        return grouped.size().astype(float)
    return getattr(grouped, how)()


def reduce_selection(
    frame: pd.DataFrame, selection: Selection, by: Sequence[str] = ()
) -> pd.DataFrame:
    """Filter, then aggregate one column per group of ``by``.

    Only the ``by`` columns that are set (not NaN) on the selected rows group them; the
    result does not depend on the others (the search broadcasts over those).

    Returns
    -------
    DataFrame
        Columns: the group columns used, ``value``, ``n``, ``n_fell``.
    """
    rows = select_rows(frame, selection.where)
    if rows.empty:
        error = NoRunMatches if len(frame) else SelectionError
        raise error(f"no run matches {describe_where(selection.where)}")
    keys = [k for k in by if k in rows.columns and rows[k].notna().all()]
    values = selection_values(rows, selection)
    groups = [rows[k] for k in keys]
    value = _aggregate(values, selection.aggregate, groups)
    fell = as_bool(rows["fell"]) if "fell" in rows.columns else pd.Series(False, rows.index)
    if keys:
        n = values.groupby(groups, sort=True).size()
        n_fell = fell.groupby(groups, sort=True).sum()
        out = pd.DataFrame({"value": value, "n": n, "n_fell": n_fell}).reset_index()
        out.columns = [*keys, "value", "n", "n_fell"]
        return out
    return pd.DataFrame({"value": [value.iloc[0]], "n": [len(rows)], "n_fell": [int(fell.sum())]})


def reduce_measure(frame: pd.DataFrame, measure: Measure, by: Sequence[str] = ()) -> pd.DataFrame:
    """The measured value of a ``select`` (optionally ``minus`` or ``divide_by``) measure,
    per group.

    The second selection is matched on the group columns both sides share and broadcast
    over the rest. A ratio over zero is NaN (no measured value).
    """
    if measure.select is None:
        raise SelectionError("a pair measure needs trajectories (see pair_difference)")
    left = reduce_selection(frame, measure.select, by)
    other = measure.minus if measure.minus is not None else measure.divide_by
    if other is None:
        return left
    right = reduce_selection(frame, other, by)
    common = [k for k in left.columns if k in right.columns and k not in ("value", "n", "n_fell")]
    merged = (
        left.merge(right, on=common, suffixes=("_l", "_r"))
        if common
        else left.merge(right, how="cross", suffixes=("_l", "_r"))
    )
    keys = [
        c
        for c in merged.columns
        if c not in {"value_l", "value_r", "n_l", "n_r", "n_fell_l", "n_fell_r"}
    ]
    a, b = merged["value_l"].to_numpy(float), merged["value_r"].to_numpy(float)
    with np.errstate(invalid="ignore", divide="ignore"):
        if measure.minus is not None:
            value = a - b
        else:
            value = np.where(b != 0, a / np.where(b != 0, b, 1.0), np.nan)
    out = merged[keys].copy()
    out["value"] = value
    out["n"] = merged["n_l"] + merged["n_r"]
    out["n_fell"] = merged["n_fell_l"] + merged["n_fell_r"]
    return out.reset_index(drop=True)


def pair_difference(left: ArrayLike, right: ArrayLike, relative: bool = True) -> NDArray:
    """Largest sample-by-sample ``|left - right|`` per run, arrays of shape ``(runs, N)``.

    ``relative``: divided by ``|left[:, 0]|`` (``|x1(0)|`` for x1 trajectories). A run with
    NaN samples on either side (a divergence) gives ``inf``: the curves do not overlap.
    """
    a = np.atleast_2d(np.asarray(left, dtype=float))
    b = np.atleast_2d(np.asarray(right, dtype=float))
    with np.errstate(invalid="ignore"):
        diff = np.abs(a - b)
    worst = np.where(np.isnan(diff).any(axis=1), np.inf, np.nanmax(np.nan_to_num(diff), axis=1))
    if relative:
        scale = np.abs(a[:, 0])
        with np.errstate(divide="ignore", invalid="ignore"):
            worst = np.where(scale > 0, worst / scale, np.where(worst > 0, np.inf, 0.0))
    return worst


def _to_bool(x: Any) -> bool | None:
    """A boolean from a bool, numpy bool, 0/1 number or "True"/"False"; else None."""
    if isinstance(x, bool | np.bool_):
        return bool(x)
    if isinstance(x, str):
        return {"True": True, "False": False}.get(x)
    if isinstance(x, int | float | np.number) and x in (0, 1):
        return bool(x)
    return None


#: The edge of a comparison is inclusive up to this relative slack (of the larger of the
#: published value and the tolerance): ``0.36`` is inside "0.4 +- 10 %" although
#: ``abs(0.36 - 0.4)`` is ``0.040000000000000036`` in floating point. Measured times are
#: whole samples (at least 1e-5 s apart), so the slack never admits a sample past an edge.
EDGE_RTOL = 1e-9


def edge_slack(comparison: Comparison) -> float:
    """The absolute slack :data:`EDGE_RTOL` gives a comparison's edge."""
    if isinstance(comparison.value, bool):
        return 0.0
    return EDGE_RTOL * max(abs(float(comparison.value)), comparison.tolerance)


#: The comparisons whose edge is part of what they allow (``lt``/``gt`` are strict).
INCLUSIVE_OPS = ("approx", "eq", "le", "ge")


def added_slack(comparison: Comparison) -> float:
    """The slack :func:`edge_distance` adds to the tolerance: :func:`edge_slack` where the
    comparison has a tolerance or includes its edge, none for a strict ``lt``/``gt``
    without tolerance (``measured < value`` stays strict); none for a boolean."""
    if comparison.tolerance > 0 or comparison.op in INCLUSIVE_OPS:
        return edge_slack(comparison)
    return 0.0


def edge_distance(values: ArrayLike, comparison: Comparison) -> NDArray:
    """Signed distance of each measured value to the edge of what a numeric comparison
    allows, the slack (:func:`added_slack`) included: positive inside, negative outside.

    The one computation of the edge: :func:`passes` holds where it is ``>= 0`` (``> 0``
    for ``lt``/``gt``) and :func:`rwp.claims.evaluate.margin` scales it, so a verdict and
    its margin cannot disagree on which side of the edge a value lies. The edge is
    computed first and the value subtracted from it, so ``edge - v >= 0`` is exactly
    ``v <= edge`` in floating point. NaN stays NaN.
    """
    v = np.asarray(values, dtype=float)
    target = float(comparison.value)
    tol = comparison.tolerance + added_slack(comparison)
    with np.errstate(invalid="ignore"):
        if comparison.op in ("approx", "eq"):
            return tol - np.abs(v - target)
        if comparison.op in ("le", "lt"):
            return (target + tol) - v
        return v - (target - tol)


def passes(values: ArrayLike, comparison: Comparison) -> NDArray:
    """Whether each measured value meets the comparison (see :class:`Comparison`), the edge
    included (:data:`EDGE_RTOL`: a value on the edge up to floating-point rounding passes;
    ``lt``/``gt`` stay strict where there is no tolerance), by :func:`edge_distance`.

    NaN never passes; ``inf`` fails where ``require_finite`` is set.
    """
    if isinstance(comparison.value, bool):
        v = np.asarray(values, dtype=object)
        flat = [_to_bool(x) for x in v.ravel()]
        return np.array([f is comparison.value for f in flat], dtype=bool).reshape(v.shape)
    v = np.asarray(values, dtype=float)
    distance = edge_distance(v, comparison)
    with np.errstate(invalid="ignore"):
        result = distance >= 0 if comparison.op in INCLUSIVE_OPS else distance > 0
    result &= ~np.isnan(v)
    if comparison.require_finite:
        result &= np.isfinite(v)
    return result
