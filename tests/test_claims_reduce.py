"""rwp.claims.reduce and rwp.claims.schema: filters, aggregates, grouping, comparisons."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from rwp.claims.reduce import (
    SelectionError,
    pair_difference,
    passes,
    reduce_measure,
    reduce_selection,
)
from rwp.claims.schema import Claim, Comparison, Measure, Selection

FRAME = pd.DataFrame(
    {
        "g": [0, 0, 1, 1, 1],
        "law": ["ioc", "lyapunov", "ioc", "ioc", "lyapunov"],
        "q21": [5e6, np.nan, 10e6, 40e6, np.nan],
        "t": [0.4, 0.5, 0.3, np.inf, 0.6],
        "fell": [False, False, False, True, False],
        "ok": [True, True, True, False, True],
    }
)


def test_filters_and_aggregates():
    sel = Selection(column="t", where={"law": "ioc", "q21": {"lt": 30e6}}, aggregate="min")
    out = reduce_selection(FRAME, sel)
    assert out["value"].iloc[0] == 0.3 and out["n"].iloc[0] == 2 and out["n_fell"].iloc[0] == 0
    sel = Selection(column="t", where={"law": {"in": ["ioc"]}}, aggregate="max")
    assert reduce_selection(FRAME, sel)["value"].iloc[0] == np.inf
    assert bool(reduce_selection(FRAME, Selection(column="ok", aggregate="all"))["value"][0]) \
        is False  # fmt: skip
    sel = Selection(expr="t * 2", where={"law": "lyapunov"}, aggregate="mean")
    assert reduce_selection(FRAME, sel)["value"].iloc[0] == pytest.approx(1.1)


def test_grouped_matches_ungrouped():
    sel = Selection(column="t", where={"law": "ioc"}, aggregate="min")
    grouped = reduce_selection(FRAME, sel, by=["g"]).set_index("g")
    for g, part in FRAME.groupby("g"):
        assert grouped.loc[g, "value"] == reduce_selection(part, sel)["value"].iloc[0]
    assert grouped.loc[1, "n_fell"] == 1


def test_difference_broadcasts_over_missing_keys():
    frame = FRAME.assign(q=[0, np.nan, 0, 1, np.nan])
    m = Measure(
        select=Selection(column="t", where={"law": "lyapunov"}, aggregate="only"),
        minus=Selection(column="t", where={"law": "ioc"}, aggregate="min"),
    )
    out = reduce_measure(frame, m, by=["g", "q"]).set_index(["g", "q"]).sort_index()
    # lyapunov rows have no q: their value is broadcast over the q of the ioc rows
    assert out.loc[(0, 0.0), "value"] == pytest.approx(0.5 - 0.4)
    assert out.loc[(1, 0.0), "value"] == pytest.approx(0.6 - 0.3)
    assert out.loc[(1, 1.0), "value"] == -np.inf


def test_selection_errors():
    with pytest.raises(SelectionError, match="no run matches"):
        reduce_selection(FRAME, Selection(column="t", where={"law": "lqr"}))
    with pytest.raises(SelectionError, match="exactly one"):
        reduce_selection(FRAME, Selection(column="t", where={"law": "ioc"}, aggregate="only"))
    with pytest.raises(SelectionError, match="no column"):
        reduce_selection(FRAME, Selection(column="nope"))


def test_pair_difference():
    a = np.array([[1.0, 0.5, 0.0], [2.0, 1.0, np.nan]])
    b = np.array([[1.0, 0.4, 0.1], [2.0, 1.0, 0.0]])
    np.testing.assert_allclose(pair_difference(a, b), [0.1, np.inf])
    np.testing.assert_allclose(pair_difference(a[:1], b[:1], relative=False), [0.1])


@pytest.mark.parametrize(
    ("op", "kw", "values", "expected"),
    [
        ("approx", {"rel": 0.1}, [0.37, 0.335, 0.405, 0.32, np.inf, np.nan], [1, 1, 1, 0, 0, 0]),
        ("le", {}, [0.39, 0.4, 0.41], [1, 1, 0]),
        ("gt", {}, [0.41, 0.4], [1, 0]),
        ("ge", {"rel": 0.1}, [0.36, 0.35], [1, 0]),
    ],
)
def test_passes(op, kw, values, expected):
    c = Comparison(op=op, value=0.4 if op != "approx" else 0.37, **kw)
    if op == "ge":
        c = Comparison(op="ge", value=0.4, **kw)
    assert passes(np.array(values), c).astype(int).tolist() == expected


def test_inf_fails_where_finite_required():
    assert not passes([np.inf], Comparison(op="ge", value=0.5))[0]
    assert passes([np.inf], Comparison(op="ge", value=0.5, require_finite=False))[0]
    assert passes(np.array([True, False], dtype=object), Comparison(op="eq", value=True)).tolist() \
        == [True, False]  # fmt: skip


def test_schema_refuses_bad_claims():
    base = {
        "id": "x", "where": {"section": "s", "quote": "q"}, "statement": "s",
        "source": {"kind": "metrics"}, "tolerance_note": "n",
        "measure": {"select": {"column": "settling_time_s"}},
        "compare": {"op": "le", "value": 1.0},
    }  # fmt: skip
    Claim.model_validate(base)
    for bad in (
        {"extra": 1},
        {"compare": {"op": "approx", "value": 1.0}},  # approx without tolerance
        {"measure": {"select": {"column": "settling_time_s", "where": {"q21": {"lt": "3e6"}}}}},
        {"measure": {"select": {"column": "settling_time_s", "expr": "settling_time_s"}}},
        {"measure": {"select": {"column": "settling_tme_s"}}},  # unknown column
        {"measure": {"select": {"column": "settled", "where": {"lw": "ioc"}}}},
        {"measure": {"select": {"expr": "settled.sum()"}}},  # outside the safe grammar
        {"source": {"kind": "summary", "analysis": "a", "key": "k"}},  # summary + measure
    ):
        with pytest.raises(ValidationError):
            Claim.model_validate({**base, **bad})


# ---------------------------------------------------------------- every operator at its edge

EDGE = pd.DataFrame(
    {
        "x": [1.0, 2.0, 3.0, np.inf, np.nan],
        "s": ["a", "b", "c", "a", "b"],
        "flag": ["True", "False", True, False, "True"],
    }
)


@pytest.mark.parametrize(
    ("column", "cond", "expected"),
    [
        ("x", {"lt": 2.0}, [1, 0, 0, 0, 0]),
        ("x", {"le": 2.0}, [1, 1, 0, 0, 0]),
        ("x", {"gt": 2.0}, [0, 0, 1, 1, 0]),
        ("x", {"ge": 2.0}, [0, 1, 1, 1, 0]),
        ("x", {"finite": True}, [1, 1, 1, 0, 0]),
        ("x", {"finite": False}, [0, 0, 0, 1, 1]),
        ("x", 2.0, [0, 1, 0, 0, 0]),
        ("x", {"eq": 3.0}, [0, 0, 1, 0, 0]),
        ("x", {"ne": 3.0}, [1, 1, 0, 1, 1]),
        ("s", {"in": ["a", "c"]}, [1, 0, 1, 1, 0]),
        ("s", {"not_in": ["a", "c"]}, [0, 1, 0, 0, 1]),
        ("s", "b", [0, 1, 0, 0, 1]),
        ("flag", True, [1, 0, 1, 0, 1]),
        ("flag", False, [0, 1, 0, 1, 0]),
    ],
)  # fmt: skip
def test_every_filter_operator_at_its_edge(column, cond, expected):
    from rwp.claims.reduce import condition_mask, select_rows

    assert condition_mask(EDGE, column, cond).astype(int).tolist() == expected
    assert select_rows(EDGE, {column: cond}).index.tolist() == [
        i for i, e in enumerate(expected) if e
    ]


def test_a_missing_column_is_named():
    from rwp.claims.reduce import MissingColumn, condition_mask

    with pytest.raises(MissingColumn) as info:
        condition_mask(EDGE, "nope", 1.0)
    assert info.value.column == "nope" and "'nope'" in str(info.value)


@pytest.mark.parametrize(
    ("op", "kw", "values", "expected"),
    [
        ("lt", {}, [0.39, 0.4, 0.41], [1, 0, 0]),
        ("lt", {"abs": 0.1}, [0.49, 0.5, 0.51], [1, 1, 0]),
        ("le", {"abs": 0.1}, [0.5, 0.500001], [1, 0]),
        ("gt", {"abs": 0.1}, [0.31, 0.3, 0.29], [1, 1, 0]),
        ("ge", {}, [0.4, 0.39999], [1, 0]),
        ("eq", {}, [0.4, 0.4000001, np.nan], [1, 0, 0]),
        ("eq", {"abs": 0.01}, [0.41, 0.411], [1, 0]),
        ("approx", {"abs": 0.05}, [0.35, 0.45, 0.3499, 0.4501], [1, 1, 0, 0]),
    ],
)  # fmt: skip
def test_every_comparison_at_its_edge(op, kw, values, expected):
    c = Comparison(op=op, value=0.4, **kw)
    assert passes(np.array(values), c).astype(int).tolist() == expected
    assert passes(np.array([np.nan]), c).tolist() == [False]


def test_boolean_comparisons_read_text_numbers_and_numpy_booleans():
    c = Comparison(op="eq", value=True)
    values = np.array([True, np.True_, "True", 1, 1.0, False, "False", 0, "yes", None, 2],
                      dtype=object)  # fmt: skip
    assert passes(values, c).tolist() == [True] * 5 + [False] * 6
    c = Comparison(op="eq", value=False)
    assert passes(values, c).tolist() == [False] * 5 + [True] * 3 + [False] * 3
    assert passes([[True, False]], Comparison(op="eq", value=True)).shape == (1, 2)


def test_edge_slack_is_relative_to_the_larger_of_value_and_tolerance():
    from rwp.claims.reduce import EDGE_RTOL, edge_slack

    assert edge_slack(Comparison(op="approx", value=0.4, rel=0.1)) == pytest.approx(
        EDGE_RTOL * 0.4
    )
    assert edge_slack(Comparison(op="approx", value=0.0, abs=2.0)) == pytest.approx(
        EDGE_RTOL * 2.0
    )
    assert edge_slack(Comparison(op="eq", value=True)) == 0.0
    assert EDGE_RTOL * 1.0 < 1e-5  # far below one sample of the finest Ts (1e-5 s)


def test_describe_where_reads_as_text():
    from rwp.claims.reduce import describe_where

    text = describe_where({"law": "ioc", "q21": {"lt": 3e7}, "x": {"ne": 1}, "s": {"in": [1]},
                           "t": 0.5, "u": {"ge": 2.5}})  # fmt: skip
    assert text == "law=ioc, q21<3e+07, x!=1, s in [1], t=0.5, u>=2.5"
    assert describe_where({}) == "all rows"
    assert describe_where({"a": {"le": 1.25}, "b": {"gt": 2}, "c": {"eq": "k"}}) == (
        "a<=1.25, b>2, c=k"
    )


def test_ratio_and_difference_keep_counts_and_fallen_runs():
    frame = pd.DataFrame({"law": ["a", "b", "b"], "v": [6.0, 3.0, 2.0],
                          "fell": [True, False, False]})  # fmt: skip
    ratio = Measure.model_validate({
        "select": {"column": "v", "where": {"law": "a"}},
        "divide_by": {"column": "v", "where": {"law": "b"}, "aggregate": "max"},
    })  # fmt: skip
    out = reduce_measure(frame, ratio)
    assert out["value"].tolist() == [2.0] and out["n"].tolist() == [3]
    assert out["n_fell"].tolist() == [1]
    minus = Measure.model_validate({
        "select": {"column": "v", "where": {"law": "a"}},
        "minus": {"column": "v", "where": {"law": "b"}, "aggregate": "min"},
    })  # fmt: skip
    assert reduce_measure(frame, minus)["value"].tolist() == [4.0]
    with pytest.raises(ValidationError):
        Measure.model_validate({"select": {"column": "v"}, "minus": {"column": "v"},
                                "divide_by": {"column": "v"}})  # fmt: skip
    with pytest.raises(ValidationError):
        Measure.model_validate({"divide_by": {"column": "v"},
                                "pair": {"left": {"column": "x"}, "right": {"column": "x"}}})
