"""rwp.claims.reduce: the size of the edge slack (EDGE_RTOL), booleans and missing values."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rwp.claims.indexed import measure_one
from rwp.claims.reduce import (
    SelectionError,
    as_bool,
    edge_slack,
    is_missing,
    passes,
    reduce_measure,
    reduce_selection,
)
from rwp.claims.schema import Comparison, Measure, Selection


@pytest.mark.parametrize(
    "value, abs_, scale",
    [(0.4, 0.04, 0.4), (0.01, 0.5, 0.5)],  # the larger of |value| and the tolerance
)
def test_the_edge_slack_is_1e_9_of_the_larger_of_value_and_tolerance(value, abs_, scale):
    """Rounding past an edge passes: half the slack beyond it does, one and a half do not."""
    comparison = Comparison(op="le", value=value, abs=abs_)
    assert edge_slack(comparison) == pytest.approx(1e-9 * scale, rel=1e-12)
    edge = value + abs_
    assert passes([edge + 0.5e-9 * scale, edge + 1.5e-9 * scale], comparison).tolist() == [
        True, False,
    ]  # fmt: skip


def test_as_bool_reads_booleans_0_1_numbers_and_their_text_and_nothing_else():
    """True/False, 1/0 and the text "True"/"False" as such; blanks and other text False."""
    assert as_bool(pd.Series([1, 0, 1])).tolist() == [True, False, True]
    mixed = pd.Series([True, False, "True", "False", None, "yes", 1.0, 0.0, np.nan], dtype=object)
    assert as_bool(mixed).tolist() == [True, False, True, False, False, False, True, False, False]
    assert as_bool(mixed).dtype == bool


@pytest.mark.parametrize("value", [None, np.nan, pd.NA, pd.NaT, "", "  ", "nan", " NaN "])
def test_a_value_that_is_not_there_is_missing(value):
    assert is_missing(value) is True


@pytest.mark.parametrize(
    "value", [False, True, np.False_, 0, 0.0, np.inf, "0", "False", "n/a", [1.0], object()]
)
def test_a_boolean_a_number_or_other_text_is_not_missing(value):
    assert is_missing(value) is False


def test_a_measure_of_one_selection_is_that_selection_reduced():
    """Without ``minus`` or ``divide_by`` a measure is its ``select``, grouped the same way."""
    frame = pd.DataFrame({"g": [0, 0, 1], "t": [0.5, 0.25, 1.0], "fell": [False, True, False]})
    picked = Selection(column="t", aggregate="min")
    for by in ((), ("g",)):
        pd.testing.assert_frame_equal(
            reduce_measure(frame, Measure(select=picked), by),
            reduce_selection(frame, picked, by),
        )
    assert reduce_measure(frame, Measure(select=picked)).to_dict("records") == [
        {"value": 0.25, "n": 3, "n_fell": 1}
    ]


def test_only_refuses_a_group_with_more_than_one_run_beside_groups_with_one():
    """Grouped, ``only`` is ambiguous as soon as one group has two runs, not only when all do."""
    frame = pd.DataFrame({"g": [0, 1, 1, 2], "t": [0.1, 0.2, 0.3, 0.4]})
    with pytest.raises(SelectionError, match="expected exactly one run, found 2"):
        reduce_selection(frame, Selection(column="t", aggregate="only"), by=["g"])


@pytest.mark.parametrize("how", ["all", "any"])
def test_all_or_any_with_a_value_is_a_numpy_boolean_as_measure_one_gives(how):
    """Where every group has a value the column stays boolean: the value's type is the one
    measure_one (the claims check's fast path) gives, numpy's bool, not an object."""
    frame = pd.DataFrame({"g": [0, 0, 1], "ok": [True, False, True]})
    picked = Selection(column="ok", aggregate=how)
    value = reduce_selection(frame, picked)["value"].iloc[0]
    fast = measure_one(frame, Measure(select=picked))[0]
    assert type(value) is type(fast) is np.bool_
    assert reduce_selection(frame, picked, by=["g"])["value"].dtype == bool


def test_a_where_that_matches_no_run_of_a_table_with_runs_is_a_misnamed_run():
    """A table with runs, none matching: NoRunMatches (the claims check refuses the claims
    file); an empty table: a plain SelectionError (not applicable), never NoRunMatches."""
    from rwp.claims.reduce import NoRunMatches

    frame = pd.DataFrame({"label": ["IOC", "Lyapunov"], "t": [0.4, 0.5], "fell": [False, False]})
    picked = Selection(column="t", aggregate="min", where={"label": "IDA-PBC"})
    with pytest.raises(NoRunMatches, match="IDA-PBC"):
        reduce_selection(frame, picked)
    with pytest.raises(SelectionError) as err:
        reduce_selection(frame.iloc[:0], picked)
    assert not isinstance(err.value, NoRunMatches)
