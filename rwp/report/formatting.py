"""One way to print every number of the report, written for people.

Rules (the same in Markdown and HTML; the result files keep full precision):

- floats: three significant figures, at least the integer digits up to four significant
  figures (54,753 → ``54,750``), thousands separators (``10,530``), no e-notation where a
  plain number fits; very large or very small magnitudes as ``3.2 × 10⁷``;
- integers below 1e6 exactly (``1,130``), larger ones like floats; booleans ``yes``/``no``;
- a unit, given or taken from the column name (:func:`unit_of`), with a prefix where it
  reads better: seconds below one as ``370 ms``, a fraction (``%``) as ``28.4 %``;
- settling times (columns with ``settling_time`` in their name) that are infinite:
  ``did not settle``; an infinite ``u_bound``: ``none`` (unsaturated);
- differences of settling times (``ref_d_*``) that are not finite: ``n/a``;
- missing values (empty CSV cells, NaN): an em dash.
"""

from __future__ import annotations

import math
import numbers
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
import pandas as pd

from rwp.report.document import Table

MISSING = "—"
DID_NOT_SETTLE = "did not settle"
SIGNIFICANT = 3
#: Most significant figures kept to show a number's integer digits (54,753 → 54,750).
MOST_SIGNIFICANT = 4
#: Integers below this magnitude print exactly; larger ones (q21 read back as an integer
#: column, e.g. 5000000) print like floats, so 5e6 and 3.2e7 look alike.
EXACT_INTEGERS_BELOW = 1_000_000
#: Magnitudes printed as plain numbers; outside, as ``m × 10ⁿ``.
PLAIN_RANGE = (1e-3, 1e6)
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")
#: Units read from a column's name ending (``headline_band_limit_s`` → ``s``).
COLUMN_UNITS = (("_rpm", "rpm"), ("_ms", "ms"), ("_pct", "pct"), ("_deg", "°"), ("_s", "s"))


def unit_of(column: str) -> str:
    """The unit a column's name spells at its end ("" when none): ``_s`` seconds, ``_ms``,
    ``_rpm``, ``_deg`` degrees, ``_pct`` a percentage already."""
    for ending, unit in COLUMN_UNITS:
        if column.endswith(ending):
            return unit
    return ""


def _is_missing(value: Any) -> bool:
    if value is None:
        return True
    if isinstance(value, float | np.floating) and math.isnan(value):
        return True
    return isinstance(value, str) and value == ""


def plain(value: float, significant: int = SIGNIFICANT) -> str:
    """A finite real number for people: ``significant`` figures (more, up to
    :data:`MOST_SIGNIFICANT`, to keep the integer digits), thousands separators, and
    ``m × 10ⁿ`` only outside :data:`PLAIN_RANGE`."""
    if value == 0:
        return "0"
    magnitude = abs(value)
    exponent = math.floor(math.log10(magnitude))
    if not PLAIN_RANGE[0] <= magnitude < PLAIN_RANGE[1]:
        mantissa = float(f"{value / 10.0**exponent:.{significant - 1}f}")
        if abs(mantissa) >= 10:  # 9.995 rounds up to 10.0
            mantissa, exponent = mantissa / 10, exponent + 1
        text = f"{mantissa:.{significant - 1}f}".rstrip("0").rstrip(".")
        return f"{text} × 10{str(exponent).translate(_SUPERSCRIPT)}".replace("-", "−")
    figures = min(max(significant, exponent), MOST_SIGNIFICANT)
    decimals = max(figures - 1 - exponent, 0)
    rounded = round(value, figures - 1 - exponent)
    text = f"{rounded:,.{decimals}f}"
    if "." in text:
        text = text.rstrip("0").rstrip(".")
    return "0" if text in ("-0", "") else text.replace("-", "−")


#: Powers written in data files with a caret (``rad/s^2``), shown as superscripts.
SUPERSCRIPTS = {"^2": "²", "^3": "³", "^-1": "⁻¹", "^-2": "⁻²"}


def unit_text(unit: str) -> str:
    """A unit as people read it: ``rad/s^2`` is shown ``rad/s²`` (data files keep ASCII)."""
    for caret, sup in sorted(SUPERSCRIPTS.items(), key=lambda kv: -len(kv[0])):
        unit = unit.replace(caret, sup)
    return unit


def with_unit(value: float, unit: str) -> str:
    """A finite number with its unit, prefixed where that reads better: seconds below one
    in ms, a fraction (``%``) as a percentage, ``pct`` (a percentage already) with ``%``."""
    if unit == "s" and 0 < abs(value) < 1:
        return f"{plain(value * 1000)} ms"
    if unit == "%":
        return f"{plain(value * 100)} %"
    if unit == "pct":
        return f"{plain(value)} %"
    if unit == "°":
        return f"{plain(value)}°"
    return f"{plain(value)} {unit_text(unit)}" if unit else plain(value)


def format_number(
    value: float | numbers.Real | np.bool_, column: str = "", unit: str | None = None
) -> str:
    """Format a real number by the rules of this module, given its column name; ``unit``
    (where given) instead of the unit of the column's name; ``unit=""``: a bare number."""
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    unit = unit_of(column) if unit is None else unit
    if isinstance(value, numbers.Integral) and abs(int(value)) < EXACT_INTEGERS_BELOW:
        if unit in ("", "°", "rpm", "ms"):
            number = f"{int(value):,}".replace("-", "−")
            return number + ("°" if unit == "°" else f" {unit}" if unit else "")
    value = float(value)
    if math.isnan(value):
        return MISSING
    if math.isinf(value):
        if column.startswith("ref_d_"):
            return "n/a"
        if "settling_time" in column and value > 0:
            return DID_NOT_SETTLE
        if column == "u_bound" and value > 0:
            return "none"
        return "∞" if value > 0 else "−∞"
    return with_unit(value, unit)


def format_value(value: Any, column: str = "", unit: str | None = None) -> str:
    """Format any cell: numbers by :func:`format_number`, text as is (a ``unit`` column's
    powers as superscripts, :func:`unit_text`), lists joined."""
    if _is_missing(value):
        return MISSING
    if isinstance(value, bool | np.bool_ | numbers.Real):
        return format_number(value, column, unit)
    if isinstance(value, str):
        return unit_text(value) if column == "unit" else value
    if isinstance(value, Mapping):
        return "; ".join(f"{k}: {format_value(v)}" for k, v in value.items())
    if isinstance(value, Sequence):
        return ", ".join(format_value(v) for v in value)
    return str(value)


def count_of(n: int, total: int) -> str:
    """``"3 of 315"`` with thousands separators."""
    return f"{n:,} of {total:,}"


def frame_table(
    frame: pd.DataFrame,
    columns: Sequence[str] | None = None,
    *,
    caption: str = "",
    max_rows: int | None = None,
    row_classes: Sequence[str] = (),
    css_class: str = "",
) -> Table:
    """A :class:`Table` of ``frame[columns]`` (present columns only), cells formatted.

    With ``max_rows``, only the first rows are kept (the caller says so in the caption).
    """
    cols = [c for c in (columns if columns is not None else frame.columns) if c in frame.columns]
    shown = frame if max_rows is None else frame.head(max_rows)
    rows = tuple(
        tuple(format_value(value, col) for col, value in zip(cols, record, strict=True))
        for record in shown[cols].itertuples(index=False, name=None)
    )
    return Table(
        header=tuple(cols),
        rows=rows,
        caption=caption,
        row_classes=tuple(row_classes)[: len(rows)],
        css_class=css_class,
    )
