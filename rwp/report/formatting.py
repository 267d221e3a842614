"""One way to print every number of the report.

Rules (the same in Markdown and HTML):

- floats: 4 significant digits (``%.4g``); integers below 1e6 exactly, larger ones like
  floats; booleans ``yes``/``no``;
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
SIGNIFICANT = 4
#: Integers below this magnitude print exactly; larger ones (q21 read back as an integer
#: column, e.g. 5000000) print like floats, so 5e6 and 3.2e7 look alike.
EXACT_INTEGERS_BELOW = 1_000_000


def _is_missing(value: Any) -> bool:
    if value is None:
        return True
    if isinstance(value, float | np.floating) and math.isnan(value):
        return True
    return isinstance(value, str) and value == ""


def format_number(value: float, column: str = "") -> str:
    """Format a real number by the rules of this module, given its column name."""
    if isinstance(value, bool | np.bool_):
        return "yes" if value else "no"
    if isinstance(value, numbers.Integral) and abs(int(value)) < EXACT_INTEGERS_BELOW:
        return str(int(value))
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
        return "inf" if value > 0 else "-inf"
    return f"{value:.{SIGNIFICANT}g}"


def format_value(value: Any, column: str = "") -> str:
    """Format any cell: numbers by :func:`format_number`, text as is, lists joined."""
    if _is_missing(value):
        return MISSING
    if isinstance(value, bool | np.bool_ | numbers.Real):
        return format_number(value, column)
    if isinstance(value, str):
        return value
    if isinstance(value, Mapping):
        return "; ".join(f"{k}: {format_value(v)}" for k, v in value.items())
    if isinstance(value, Sequence):
        return ", ".join(format_value(v) for v in value)
    return str(value)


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
