"""Every column of metrics.csv has a stated unit (documented, the columns the claims measure
not renamed); the README's table is the code's."""

from __future__ import annotations

from pathlib import Path

from rwp.metrics import METRIC_UNITS, SUMMARY_COLUMNS, U_UNIT
from rwp.runs.tables import metrics_columns
from rwp.runs.units import column_units, units_markdown

ROOT = Path(__file__).resolve().parents[1]


def test_every_metrics_column_has_a_unit():
    units = column_units()
    assert list(units) == metrics_columns(with_reference=True)
    assert all(u.strip() for u in units.values())
    assert set(METRIC_UNITS) == set(SUMMARY_COLUMNS)


def test_the_wheel_speed_and_u_units_are_stated():
    units = column_units()
    assert units["final_wheel_speed"] == units["peak_abs_wheel_speed"] == "rad/s"
    assert units["peak_abs_u"] == U_UNIT and "paper gives none" in U_UNIT
    assert units["u_bound"].startswith(U_UNIT)


def test_the_readme_table_is_the_codes():
    text = (ROOT / "README.md").read_text()
    start = text.index("<!-- units table: rwp.runs.units.units_markdown() -->\n")
    end = text.index("<!-- end of units table -->")
    table = text[start:end].split("\n", 1)[1]
    assert table == units_markdown()

