"""Result tables: the column order of ``metrics.csv`` and deterministic CSV/JSON writing.

CSV: floats as ``"%.10g"``, infinity as ``inf``, missing values (a parameter a law does not
have) as an empty field, booleans as ``True``/``False``, ``\\n`` line ends, columns and rows
in a fixed order. JSON: two-space indent, no NaN or infinity, ``\\n`` at the end.
"""

from __future__ import annotations

import io
import json
import math
from typing import Any

import numpy as np
import pandas as pd

from rwp import controllers
from rwp.metrics import SUMMARY_COLUMNS
from rwp.runs.horizon import HORIZON_COLUMNS

FLOAT_FORMAT = "%.10g"

#: Law parameters first in this order; parameters of other registered laws follow, sorted.
PARAM_ORDER = ("q21", "q22", "q11", "q12", "k1", "k2", "j1", "alpha", "r2", "q1", "q2", "r")
#: Law options first in this order; options of other registered laws follow, sorted.
OPTION_ORDER = ("f_variant", "scaling")

ID_COLUMNS = ("run_id", "experiment", "setup", "controller", "law")
SETUP_COLUMNS = (
    "x1_0_rad",
    "x1_0_deg",
    "x2_0",
    "u_bound",
    "a",
    "b",
    "c",
    "Ts",
    "n_samples",
    "band_kind",
    "band_value",
    "holding_limit_deg",
)
#: Columns of ``rwp.metrics.summarise``, in its order.
METRIC_COLUMNS = SUMMARY_COLUMNS
#: Columns of ``rwp.reference.compare``, present where the reference is on.
REFERENCE_COLUMNS = (
    "ref_settling_time_s",
    "ref_overshoot_pct",
    "ref_max_abs_dx1",
    "ref_max_abs_dx2",
    "ref_d_settling_time_s",
    "ref_d_overshoot_pct",
)
TRAJECTORY_COLUMNS = ("run_id", "k", "t", "x1", "x2", "u", "wheel_speed")
REFERENCE_TRAJECTORY_COLUMNS = ("x1_ref", "x2_ref", "u_ref", "wheel_speed_ref")


def _ordered(preferred: tuple[str, ...], present: set[str]) -> list[str]:
    return [p for p in preferred if p in present] + sorted(present - set(preferred))


def param_columns() -> list[str]:
    """Every parameter of every registered law, in :data:`PARAM_ORDER` first."""
    names = {p for law in controllers.names() for p in controllers.get(law).defaults}
    return _ordered(PARAM_ORDER, names)


def option_columns() -> list[str]:
    """Every option of every registered law, in :data:`OPTION_ORDER` first."""
    names = {o for law in controllers.names() for o in controllers.get(law).options}
    return _ordered(OPTION_ORDER, names)


def metrics_columns(with_reference: bool) -> list[str]:
    """The columns of a simulation's ``metrics.csv``, in order."""
    columns = [
        *ID_COLUMNS, *option_columns(), *param_columns(), *SETUP_COLUMNS, *METRIC_COLUMNS,
        *HORIZON_COLUMNS,
    ]  # fmt: skip
    return columns + list(REFERENCE_COLUMNS) if with_reference else columns


def csv_text(frame: pd.DataFrame) -> str:
    """The frame as deterministic CSV text (see module docs)."""
    buffer = io.StringIO()
    frame.to_csv(buffer, index=False, float_format=FLOAT_FORMAT, lineterminator="\n", na_rep="")
    return buffer.getvalue()


def _plain(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, pd.Timestamp):
        return value.isoformat()
    raise TypeError(f"not JSON-serialisable: {type(value).__name__}")


def _check_finite(value: Any, where: str) -> None:
    if isinstance(value, float) and not math.isfinite(value):
        raise ValueError(f"{where}: {value!r} is not allowed in JSON (use a string or null)")
    if isinstance(value, dict):
        for key, item in value.items():
            _check_finite(item, f"{where}.{key}")
    elif isinstance(value, list | tuple):
        for i, item in enumerate(value):
            _check_finite(item, f"{where}[{i}]")


def json_text(data: Any) -> str:
    """Deterministic JSON text; NaN and infinity refused with the path of the offender."""
    plain = json.loads(json.dumps(data, default=_plain, allow_nan=True))
    _check_finite(plain, "$")
    return json.dumps(plain, indent=2, allow_nan=False, ensure_ascii=False) + "\n"
