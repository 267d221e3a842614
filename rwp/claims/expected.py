"""A claims table against the expected (golden) file: the differences the gate reports.

Kept apart from :mod:`rwp.claims.evaluate` (which makes the table) so that the comparison,
the part the gate's verdict rests on, is one small module of one job.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
import pandas as pd

#: The columns compared as text, exactly (missing in an older file: empty).
MARK_COLUMNS = ("robustness", "flipped_by", "printed_ts_sensitive", "beyond_paper")
#: The columns a row is matched on.
KEY = ("claim_id", "setup", "experiment")


def golden_differences(
    df: pd.DataFrame, golden: pd.DataFrame, rtol: float = 1e-6, atol: float = 1e-9
) -> list[str]:
    """Differences between a claims table and the expected one, one line each.

    Rows are matched on ``(claim_id, setup, experiment)``; verdicts and the marks
    (:data:`MARK_COLUMNS`) must be equal, measured values equal within ``rtol``/``atol``
    (booleans and ``inf`` exactly: "did not settle" is not a time), margins within
    ``atol + rtol max(1, |margin|)`` (a margin is in units of the claim's tolerance).
    """
    return record_differences(keyed_records(df), keyed_records(golden), rtol, atol)


def keyed_records(frame: pd.DataFrame) -> dict[tuple[str, ...], dict[str, Any]]:
    """The rows of a claims table as records by :data:`KEY` (as text; no experiment:
    empty); of rows sharing a key, the last."""
    records = frame.fillna({"experiment": ""}).to_dict("records")
    return {tuple(str(r[k]) for k in KEY): r for r in records}


def record_differences(
    now: dict[tuple[str, ...], dict[str, Any]],
    then: dict[tuple[str, ...], dict[str, Any]],
    rtol: float = 1e-6,
    atol: float = 1e-9,
) -> list[str]:
    """:func:`golden_differences` of the records of two tables (:func:`keyed_records`)."""
    out = [f"{k}: new row, not in the expected file" for k in now if k not in then]
    out += [f"{k}: in the expected file, missing now" for k in then if k not in now]
    for k in now.keys() & then.keys():
        a, b = now[k], then[k]
        if a["verdict"] != b["verdict"]:
            out.append(f"{k}: verdict {a['verdict']!r}, expected {b['verdict']!r}")
        if not _close(a["measured"], b["measured"], rtol, atol):
            out.append(f"{k}: measured {a['measured']!r}, expected {b['measured']!r}")
        ma, mb = a.get("margin", math.nan), b.get("margin", math.nan)
        if not _close(ma, mb, rtol, atol + rtol * max(1.0, _magnitude(mb))):
            out.append(f"{k}: margin {ma!r}, expected {mb!r}")
        for column in MARK_COLUMNS:
            x, y = _mark(a.get(column)), _mark(b.get(column))
            if x != y:
                out.append(f"{k}: {column} {x!r}, expected {y!r}")
    return sorted(out)


def _mark(value: Any) -> str:
    """A text column's value as written (None and NaN: empty)."""
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return ""
    return str(bool(value)) if isinstance(value, bool | np.bool_) else str(value)


def _magnitude(value: Any) -> float:
    try:
        number = abs(float(value))
    except (TypeError, ValueError):
        return 0.0
    return number if math.isfinite(number) else 0.0


def _close(a: Any, b: Any, rtol: float, atol: float) -> bool:
    missing_a = a is None or (isinstance(a, float) and math.isnan(a))
    missing_b = b is None or (isinstance(b, float) and math.isnan(b))
    if missing_a or missing_b:
        return missing_a and missing_b
    if isinstance(a, bool | np.bool_) or isinstance(b, bool | np.bool_):
        return isinstance(a, bool | np.bool_) and isinstance(b, bool | np.bool_) and a == b
    a, b = float(a), float(b)
    if math.isinf(a) or math.isinf(b):
        return a == b
    return abs(a - b) <= atol + rtol * abs(b)
