"""The unit of every column of a simulation's ``metrics.csv``: one documented table.

The column names stay as the claims (``experiments/claims.yaml``) measure them; their units
are stated here instead, from the sources that define them: the metric columns' units from
:data:`rwp.metrics.METRIC_UNITS`, the law parameters' from the law registry (the units
``rwp laws`` prints). The README's table of units is :func:`units_markdown` (a test keeps
the two equal).

The paper gives the input u no unit; quantities in u (``u_bound``, ``peak_abs_u``) say so
(:data:`rwp.metrics.U_UNIT`), and ``b`` and ``c`` are per unit of u.
"""

from __future__ import annotations

from rwp import controllers
from rwp.metrics import METRIC_UNITS, U_UNIT
from rwp.runs.tables import metrics_columns, option_columns, param_columns

#: Units of the columns that are neither metrics nor law parameters.
SETUP_UNITS: dict[str, str] = {
    "run_id": "-",
    "experiment": "-",
    "setup": "-",
    "controller": "-",
    "law": "-",
    "x1_0_rad": "rad",
    "x1_0_deg": "deg",
    "x2_0": "rad/s",
    "u_bound": U_UNIT + "; inf: none",
    "a": "1/s^2",
    "b": "rad/s^2 per unit of u",
    "c": "rad/s^2 per unit of u (wheel)",
    "Ts": "s",
    "n_samples": "samples",
    "band_kind": "-",
    "band_value": "1 (fraction of |x1(0)|, or rad for an absolute band)",
    "holding_limit_deg": "deg",
    "horizon_extended": "-",
    "decided_outcome": "-",
    "decided_settled": "-",
    "decided_settling_time_s": "s",
    "decided_horizon_s": "s",
    "ref_settling_time_s": "s",
    "ref_overshoot_pct": "% of |x1(0)|",
    "ref_max_abs_dx1": "rad",
    "ref_max_abs_dx2": "rad/s",
    "ref_d_settling_time_s": "s",
    "ref_d_overshoot_pct": "percentage points",
}


def column_units() -> dict[str, str]:
    """Column of ``metrics.csv`` (with the reference columns) -> its unit, in file order."""
    params: dict[str, str] = {}
    for name in controllers.names():
        for key, unit in controllers.get(name).units.items():
            params.setdefault(key, unit)
    known = {
        **SETUP_UNITS,
        **{o: "-" for o in option_columns()},
        **{p: params.get(p, "1") for p in param_columns()},
        **METRIC_UNITS,
    }
    return {c: known[c] for c in metrics_columns(with_reference=True)}


def units_markdown() -> str:
    """:func:`column_units` as a Markdown table (the README's)."""
    lines = ["| column | unit |", "|---|---|"]
    bar = "\\|"  # a "|" inside a cell
    lines += [f"| `{c}` | {u.replace('|', bar)} |" for c, u in column_units().items()]
    return "\n".join(lines) + "\n"

