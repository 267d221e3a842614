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
