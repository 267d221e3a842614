"""One number format for the whole report."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from rwp.report.formatting import MISSING, format_number, format_value, frame_table


@pytest.mark.parametrize(
    ("value", "column", "text"),
    [
        (0.6220000001, "settling_time_s", "622 ms"),
        (math.inf, "settling_time_s", "did not settle"),
        (math.inf, "ref_settling_time_s", "did not settle"),
        (math.inf, "x2_settling_time_s", "did not settle"),
        (math.inf, "ref_d_settling_time_s", "n/a"),
        (math.inf, "u_bound", "none"),
        (10.0, "u_bound", "10"),
        (math.inf, "final_wheel_speed", "∞"),
        (-math.inf, "x", "−∞"),
        (32e6, "q21", "3.2 × 10⁷"),
        (np.int64(5_000_000), "q21", "5 × 10⁶"),
        (np.int64(622), "settling_samples", "622"),
        (7, "run_id", "7"),
        (75.99999, "x1_0_deg", "76°"),
        (54753.2, "peak_rpm", "54,750 rpm"),
        (0.37, "settling_time_s", "370 ms"),
        (1130, "samples", "1,130"),
        (-1.542e7, "x", "−1.54 × 10⁷"),
        (np.True_, "fell", "yes"),
        (False, "diverged", "no"),
        (math.nan, "q21", MISSING),
    ],
)
def test_format_number(value, column, text):
    assert format_number(value, column) == text


def test_format_value_text_lists_and_missing():
    assert format_value("Appendix 1, line 12") == "Appendix 1, line 12"
    assert format_value(None) == MISSING
    assert format_value("") == MISSING
    assert format_value([1.0, "a"]) == "1, a"
    assert format_value({"k": 0.5}) == "k: 0.5"


def test_frame_table_keeps_present_columns_in_order_and_caps_rows():
    frame = pd.DataFrame(
        {"settling_time_s": [0.4, math.inf, 0.5], "fell": [False, True, False], "b": [1, 2, 3]}
    )
    table = frame_table(frame, ["fell", "missing", "settling_time_s"], max_rows=2)
    assert table.header == ("fell", "settling_time_s")
    assert table.rows == (("no", "400 ms"), ("yes", "did not settle"))


def test_fractions_print_as_percentages_with_three_figures():
    assert format_number(0.009524, unit="%") == "0.952 %"
    assert format_number(0.2839, unit="%") == "28.4 %"
    assert format_number(7.917964427747021, unit="") == "7.92"


def test_units_are_shown_with_superscript_powers():
    """Data files write ``rad/s^2``; the report shows ``rad/s²``, in a unit column and after
    a number, and leaves other text alone."""
    from rwp.report.formatting import unit_text, with_unit

    assert unit_text("rad/s^2 per unit of u") == "rad/s² per unit of u"
    assert unit_text("s^-1") == "s⁻¹"
    assert format_value("rad/s^2", "unit") == "rad/s²"
    assert format_value("x^2 of the note", "note") == "x^2 of the note"  # not a unit column
    assert with_unit(97.2, "rad/s^2") == "97.2 rad/s²"
