"""The claims gate at its edges: empty and single-row selections, aggregates against numpy,
columns read back as text, tolerance limits, one-line errors naming the field, and the fresh
tolerances of the gate (rwp.claims.reduce, schema, types, marks, tolerances)."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from rwp.claims.marks import robustness_columns
from rwp.claims.reduce import (
    MissingColumn,
    SelectionError,
    condition_mask,
    pair_difference,
    passes,
    reduce_measure,
    reduce_selection,
    select_rows,
    selection_values,
)
from rwp.claims.schema import (
    Claim,
    Comparison,
    Measure,
    Selection,
    check_condition,
    known_columns,
    unknown_column,
)
from rwp.claims.tolerances import (
    CHAOTIC_RTOL,
    FRESH_ATOL,
    FRESH_RTOL,
    fresh_differences,
    rtol_for,
)
from rwp.claims.types import ClaimsError, load_model

RNG = np.random.default_rng(7)
GROUPS = pd.DataFrame(
    {
        "g": [2, 0, 1, 0, 2, 1, 2],  # not in order
        "t": RNG.uniform(0.1, 1.0, 7),
        "fell": [False, True, False, True, False, False, True],
    },
    index=[10, 11, 12, 13, 14, 15, 16],  # not 0..n-1
)


# --- reduce_selection / _aggregate ------------------------------------------------------


@pytest.mark.parametrize("how", ["min", "max", "mean"])
def test_grouped_aggregates_match_numpy(how):
    out = reduce_selection(GROUPS, Selection(column="t", aggregate=how), by=["g"])
    assert out.columns.tolist() == ["g", "value", "n", "n_fell"]
    assert out["g"].tolist() == [0, 1, 2]  # groups in ascending order
    for _, row in out.iterrows():
        part = GROUPS[GROUPS["g"] == row["g"]]
        assert row["value"] == pytest.approx(getattr(np, how)(part["t"].to_numpy()))
        assert row["n"] == len(part)
        assert row["n_fell"] == part["fell"].sum()


def test_expression_values_stay_on_their_rows_when_grouped():
    sel = Selection(expr="t * 10", where={"g": {"ge": 1}}, aggregate="max")
    out = reduce_selection(GROUPS, sel, by=["g"]).set_index("g")
    for g in (1, 2):
        assert out.loc[g, "value"] == pytest.approx(10 * GROUPS.loc[GROUPS["g"] == g, "t"].max())
    values = selection_values(GROUPS, Selection(expr="t + 1"))
    assert values.index.tolist() == GROUPS.index.tolist()
    np.testing.assert_allclose(values.to_numpy(), GROUPS["t"].to_numpy() + 1)


def test_a_single_row_selection_and_a_frame_without_fell():
    frame = pd.DataFrame({"law": ["ioc", "lqr"], "t": [0.25, 0.5]})
    out = reduce_selection(frame, Selection(column="t", where={"law": "lqr"}, aggregate="only"))
    assert out.to_dict("records") == [{"value": 0.5, "n": 1, "n_fell": 0}]
    out = reduce_selection(frame.assign(g=[0, 1]), Selection(column="t"), by=["g"])
    assert out["n_fell"].tolist() == [0, 0] and out["n"].tolist() == [1, 1]


def test_count_counts_rows_including_undefined_values():
    frame = pd.DataFrame({"t": [0.1, np.nan, np.inf]})
    assert reduce_selection(frame, Selection(column="t", aggregate="count"))["value"][0] == 3


def test_only_names_how_many_runs_it_found():
    frame = pd.DataFrame({"t": [0.1, 0.2]})
    with pytest.raises(SelectionError, match="expected exactly one run, found 2"):
        reduce_selection(frame, Selection(column="t", aggregate="only"))


def test_boolean_aggregates_read_text_booleans_and_blanks_as_written():
    # a column read back from CSV: "True"/"False" text, blanks (NaN) count as False
    frame = pd.DataFrame({"ok": ["True", "True", "False"], "fell": ["False", np.nan, "True"]})
    for how, expected in (("all", False), ("any", True)):
        value = reduce_selection(frame, Selection(column="ok", aggregate=how))["value"][0]
        # a boolean, so that claims.csv says True/False and the expected-file check
        # compares it exactly (a 1.0 would be a number there)
        assert isinstance(value, bool | np.bool_) and bool(value) is expected
    top = Selection(column="ok", where={"ok": True}, aggregate="all")
    out = reduce_selection(frame, top)
    assert out["n"][0] == 2 and out["n_fell"][0] == 0 and bool(out["value"][0]) is True
    assert reduce_selection(frame, Selection(column="ok", aggregate="all"))["n_fell"][0] == 1


def test_numeric_aggregates_skip_text_that_is_not_a_number():
    frame = pd.DataFrame({"t": [0.3, "", 0.2, "n/a"]}, dtype=object)
    assert reduce_selection(frame, Selection(column="t", aggregate="min"))["value"][0] == 0.2
    assert reduce_selection(frame, Selection(expr="t * 2", aggregate="max"))["value"][0] == 0.6
    assert condition_mask(frame, "t", {"finite": True}).tolist() == [True, False, True, False]
    assert condition_mask(frame, "t", {"le": 0.25}).tolist() == [False, False, True, False]


def test_every_condition_of_a_where_applies():
    frame = pd.DataFrame({"law": ["ioc", "ioc", "lqr"], "g": [0, 1, 1]})
    assert select_rows(frame, {"law": "ioc", "g": 1}).index.tolist() == [1]
    assert select_rows(frame, {"g": 1, "law": "ioc"}).index.tolist() == [1]


def test_a_missing_expression_column_is_named():
    frame = pd.DataFrame({"t": [0.1]})
    with pytest.raises(MissingColumn, match="'q21'") as info:
        selection_values(frame, Selection(expr="t + q21"))
    assert info.value.column == "q21"


# --- reduce_measure ---------------------------------------------------------------------


def test_difference_and_ratio_columns_and_counts():
    frame = GROUPS.assign(law=["ioc", "lqr", "ioc", "ioc", "lqr", "lqr", "ioc"])
    left = Selection(column="t", where={"law": "ioc"}, aggregate="max")
    right = Selection(column="t", where={"law": "lqr"}, aggregate="min")
    for kind in ("minus", "divide_by"):
        out = reduce_measure(frame, Measure(select=left, **{kind: right}), by=["g"])
        assert out.columns.tolist() == ["g", "value", "n", "n_fell"]
        assert out.index.tolist() == list(range(len(out)))
        for _, row in out.iterrows():
            part = frame[frame["g"] == row["g"]]
            a = part.loc[part["law"] == "ioc", "t"].max()
            b = part.loc[part["law"] == "lqr", "t"].min()
            assert row["value"] == pytest.approx(a - b if kind == "minus" else a / b)
            assert row["n"] == len(part)
            assert row["n_fell"] == part["fell"].sum()


def test_a_ratio_over_zero_has_no_value_and_over_one_is_the_numerator():
    frame = pd.DataFrame({"k": ["a", "b", "c"], "v": [3.0, 0.0, 1.0]})
    top = Selection(column="v", where={"k": "a"}, aggregate="only")
    for k, expected in (("b", np.nan), ("c", 3.0)):
        m = Measure(select=top, divide_by=Selection(column="v", where={"k": k}, aggregate="only"))
        np.testing.assert_equal(reduce_measure(frame, m)["value"].to_numpy(), [expected])


# --- pair_difference --------------------------------------------------------------------


def test_pair_difference_is_relative_to_left_x1_0_by_default():
    a = np.array([[2.0, 1.0, 0.5], [4.0, 2.0, 1.0]])
    b = np.array([[2.0, 0.5, 0.5], [4.0, 2.0, 0.0]])
    np.testing.assert_allclose(pair_difference(a, b), [0.5 / 2.0, 1.0 / 4.0])
    np.testing.assert_allclose(pair_difference(a, b, relative=False), [0.5, 1.0])


def test_pair_difference_of_runs_starting_at_zero():
    a = np.array([[0.0, 0.5], [0.0, 0.5], [0.0, 0.5]])
    b = np.array([[0.0, 0.5], [0.0, 0.25], [0.0, -1.5]])
    # the same curve overlaps (0); any difference over a zero scale is unbounded
    np.testing.assert_equal(pair_difference(a, b), [0.0, np.inf, np.inf])


# --- passes -----------------------------------------------------------------------------


@pytest.mark.parametrize("op", ["eq", "le", "ge"])
def test_a_value_exactly_on_a_zero_tolerance_edge_passes(op):
    comparison = Comparison(op=op, value=0.0)
    assert passes([0.0], comparison).tolist() == [True]
    outside = 1e-12 if op == "le" else -1e-12
    assert passes([outside], comparison).tolist() == [False]  # no slack around a zero edge


@pytest.mark.parametrize("op", ["le", "ge", "eq", "approx"])
def test_the_edge_slack_admits_rounding_without_a_tolerance(op):
    value = 0.3
    kw = {"abs": 1e-12} if op == "approx" else {}
    rounded = 0.1 + 0.2  # 0.30000000000000004
    if op == "ge":
        rounded = 0.7 - 0.4  # 0.29999999999999993
    assert passes([rounded], Comparison(op=op, value=value, **kw)).tolist() == [True]


def test_boolean_comparison_of_mixed_values():
    values = [True, "True", 1.0, "False", 0, None, "yes"]
    assert passes(values, Comparison(op="eq", value=True)).tolist() == [
        True, True, True, False, False, False, False,
    ]  # fmt: skip
    empty = passes([], Comparison(op="eq", value=True))
    assert empty.shape == (0,) and empty.dtype == bool


# --- schema -----------------------------------------------------------------------------


@pytest.mark.parametrize(
    ("cond", "message"),
    [
        ({"lt": 1.0, "gt": 0.0}, "where.x: expected {op: value} with op in ['eq'"),
        ({"near": 1.0}, "where.x: expected {op: value}"),
        ({"not_in": []}, "where.x.not_in: expected a non-empty list"),
        ({"not_in": [[1]]}, "where.x.not_in"),
        ({"le": "1"}, "where.x.le: expected a finite number, got '1'"),
        ({"gt": float("inf")}, "where.x.gt: expected a finite number"),
        ({"ge": None}, "where.x.ge: expected a finite number"),
        ({"finite": 1}, "where.x.finite: expected true or false, got 1"),
        ({"ne": [1]}, "where.x.ne"),
        ({"eq": None}, "where.x.eq"),
    ],
)
def test_a_bad_condition_is_one_line_naming_column_and_op(cond, message):
    with pytest.raises(ValueError) as info:
        check_condition("x", cond)
    text = str(info.value)
    assert message in text and "\n" not in text


@pytest.mark.parametrize(
    "cond", ["ioc", 1.5, True, {"not_in": ["a", 1]}, {"le": 2}, {"finite": False}, {"ne": "a"}]
)
def test_good_conditions_pass(cond):
    check_condition("x", cond)


BASE_CLAIM = {
    "id": "c", "where": {"section": "s", "quote": "q"}, "statement": "s",
    "source": {"kind": "metrics"}, "tolerance_note": "n",
    "compare": {"op": "le", "value": 1.0},
}  # fmt: skip


def test_selections_are_named_by_their_place():
    sel = {"column": "settling_time_s"}
    claim = Claim.model_validate({**BASE_CLAIM, "measure": {"select": sel, "minus": sel}})
    assert [p for p, _ in claim.selections()] == ["measure.select", "measure.minus"]
    claim = Claim.model_validate({**BASE_CLAIM, "measure": {"select": sel, "divide_by": sel}})
    assert [p for p, _ in claim.selections()] == ["measure.select", "measure.divide_by"]
    pair = {"pair": {"left": {"column": "x1"}, "right": {"column": "x1"}}}
    claim = Claim.model_validate(
        {**BASE_CLAIM, "source": {"kind": "trajectories"}, "measure": pair}
    )
    assert [p for p, _ in claim.selections()] == ["measure.pair.left", "measure.pair.right"]


@pytest.mark.parametrize(
    ("measure", "kind", "place", "name"),
    [
        ({"select": {"expr": "settling_time_s + q2l"}}, "metrics", "measure.select.expr", "q2l"),
        (
            {"select": {"expr": "tau + settling_time_s"}, "minus": {"column": "settled"}},
            "metrics", "measure.select.expr", "tau",
        ),
        (
            {"select": {"column": "settled"}, "minus": {"column": "setled"}},
            "metrics", "measure.minus.column", "setled",
        ),
        (
            {"pair": {"left": {"column": "x1"}, "right": {"column": "x1"}, "align_on": "tme"}},
            "trajectories", "measure.pair.align_on", "tme",
        ),
        (
            {"pair": {"left": {"column": "x1", "where": {"lw": "ioc"}}, "right": {"column": "x1"}}},
            "trajectories", "measure.pair.left.where", "lw",
        ),
    ],
)  # fmt: skip
def test_an_unknown_column_names_its_place(measure, kind, place, name):
    with pytest.raises(ValueError) as info:
        Claim.model_validate({**BASE_CLAIM, "source": {"kind": kind}, "measure": measure})
    assert f"claim 'c': {place}: unknown column {name!r}" in str(info.value)


def test_trajectory_columns_are_known_only_to_trajectory_sources():
    metrics, trajectories = known_columns("metrics"), known_columns("trajectories")
    assert known_columns("table") is None and known_columns("summary") is None
    assert "settling_time_s" in metrics and "settling_time_s" in trajectories
    assert {"x1", "t"} <= trajectories and "x1" not in metrics
    assert metrics < trajectories
    pair = {"pair": {"left": {"column": "x1"}, "right": {"column": "x1"}}}
    with pytest.raises(ValueError, match="unknown column 'x1'"):
        Claim.model_validate({**BASE_CLAIM, "measure": {"select": {"column": "x1"}}})
    Claim.model_validate({**BASE_CLAIM, "source": {"kind": "trajectories"}, "measure": pair})


def test_unknown_column_suggests_the_three_closest_names():
    known = {"settling_time_s", "settling_samples", "settled", "x2_settling_time_s", "fell"}
    text = unknown_column("settling_tim_s", known)
    assert text.startswith("unknown column 'settling_tim_s'; did you mean 'settling_time_s', ")
    assert text.count("'") == 2 * 4 and text.endswith("?")
    assert unknown_column("zzz", known) == "unknown column 'zzz'"


# --- types.load_model -------------------------------------------------------------------


def test_load_model_errors_are_one_line_naming_the_file(tmp_path):
    from rwp.claims.schema import ClaimsFile

    broken = tmp_path / "claims.yaml"
    broken.write_text("claims:\n  - id: a\n\tstatement: x\n")  # a tab on line 3
    with pytest.raises(ClaimsError) as info:
        load_model(broken, ClaimsFile)
    assert str(info.value).startswith(f"{broken}: line 3: invalid YAML")
    assert "\n" not in str(info.value)
    with pytest.raises(ClaimsError, match=r"missing.yaml: file not found"):
        load_model(tmp_path / "missing.yaml", ClaimsFile)
    (tmp_path / "bad.yaml").write_text("claims: []\n")
    with pytest.raises(ClaimsError, match=r"bad.yaml: claims: "):
        load_model(tmp_path / "bad.yaml", ClaimsFile)


# --- marks.robustness_columns -----------------------------------------------------------


def test_robustness_marks_keep_the_base_index_and_put_undeclared_names_last():
    base = pd.DataFrame(
        [{"claim_id": "a", "setup": "s", "experiment": "e", "verdict": "reproduced"}], index=[5]
    )
    perturbed = pd.DataFrame([
        {"claim_id": "a", "setup": "s", "experiment": "e", "perturbation": p,
         "family": "arbitrary", "verdict": "not reproduced"} for p in ("zz_new", "ts_tenth")
    ])  # fmt: skip
    marks = robustness_columns(base, perturbed, ["ts_tenth"])
    assert marks.index.tolist() == [5]
    assert marks.loc[5, "robustness"] == "fragile"
    assert marks.loc[5, "flipped_by"] == "ts_tenth;zz_new"
    assert marks.loc[5, "printed_ts_sensitive"] == ""


# --- tolerances -------------------------------------------------------------------------


def test_rtol_for_chaotic_and_smooth_claims():
    for claim_id, rtol in CHAOTIC_RTOL.items():
        assert rtol_for(claim_id) == rtol > FRESH_RTOL
    assert rtol_for("fig2_settling_time") == FRESH_RTOL


def _table(rows):
    return pd.DataFrame(
        [{"claim_id": c, "setup": "s", "experiment": "e", "measured": m, "verdict": "reproduced"}
         for c, m in rows]
    )  # fmt: skip


def test_fresh_differences_use_each_claims_tolerance():
    chaotic = next(iter(CHAOTIC_RTOL))
    golden = _table([("smooth", 1.0), (chaotic, 1.0), ("zero", 0.0)])
    # inside: 1e-7 relative on a smooth claim, 1 % on a chaotic one, 1e-10 on a zero
    assert fresh_differences(_table([("smooth", 1 + 1e-7), (chaotic, 1.01), ("zero", 1e-10)]),
                             golden) == []  # fmt: skip
    moved = _table([("smooth", 1 + 1e-5), (chaotic, 1.0 + 2 * CHAOTIC_RTOL[chaotic]),
                    ("zero", 10 * FRESH_ATOL)])  # fmt: skip
    out = fresh_differences(moved, golden)
    assert out == sorted(out) and len(out) == 3
    assert all("measured" in line for line in out)
    assert {line.split("'")[1] for line in out} == {"smooth", chaotic, "zero"}
    # a smooth claim moved by the chaotic tolerance's share is still caught
    assert len(fresh_differences(_table([("smooth", 1.01), (chaotic, 1.01), ("zero", 0.0)]),
                                 golden)) == 1  # fmt: skip
    # rows only on one side are reported whichever tolerance they have
    assert len(fresh_differences(golden.iloc[:2], golden)) == 1


# --- more one-line errors ---------------------------------------------------------------


def test_a_pair_measure_error_says_what_it_needs():
    m = Measure.model_validate({"pair": {"left": {"column": "x1"}, "right": {"column": "x1"}}})
    with pytest.raises(SelectionError, match=r"^a pair measure needs trajectories \("):
        reduce_measure(pd.DataFrame({"x1": [0.0]}), m)


def test_boolean_comparison_of_numbers_beside_text():
    # numbers beside text stay numbers (1.0 is True), not the text "1.0"
    assert passes([1.0, "False", 0], Comparison(op="eq", value=True)).tolist() == [
        True, False, False,
    ]  # fmt: skip


def test_a_premise_does_not_hide_an_unknown_column_of_the_measure():
    premise = {"where": {"law": "ioc"}, "otherwise": "only the IOC law"}
    bad = {"select": {"column": "setling_time_s"}}
    with pytest.raises(ValueError, match=r"measure.select.column: unknown column 'setling"):
        Claim.model_validate({**BASE_CLAIM, "measure": bad, "applies_when": [premise, premise]})
    first_bad = [{"where": {"lw": "ioc"}, "otherwise": "x"}, premise]
    good = {"select": {"column": "settling_time_s"}}
    with pytest.raises(ValueError, match=r"applies_when.0.where: unknown column 'lw'"):
        Claim.model_validate({**BASE_CLAIM, "measure": good, "applies_when": first_bad})


def test_reference_metric_columns_are_known():
    for kind in ("metrics", "trajectories"):
        assert {"ref_settling_time_s", "ref_overshoot_pct"} <= known_columns(kind)
    sel = {"select": {"column": "ref_settling_time_s"}}
    Claim.model_validate({**BASE_CLAIM, "measure": sel})


def test_unknown_column_suggests_at_most_three_names():
    known = {f"settling_time_{c}" for c in "swxyz"}
    text = unknown_column("settling_time", known)
    assert text.count("'") == 2 * (1 + 3)


def test_claims_file_get_names_the_unknown_id_and_the_known_ones():
    from rwp.claims.schema import ClaimsFile

    sel = {"select": {"column": "settling_time_s"}}
    claims = ClaimsFile.model_validate({"claims": [{**BASE_CLAIM, "measure": sel}]})
    assert claims.get("c").id == "c"
    with pytest.raises(KeyError, match=r"unknown claim 'nope'; known: \['c'\]"):
        claims.get("nope")


def test_a_summary_of_beyond_paper_claims_only_says_none_for_the_paper():
    from rwp.claims.summary import claims_summary

    table = pd.DataFrame(
        {"setup": ["reading"], "verdict": ["reproduced"], "beyond_paper": ["True"]}
    )
    lines = claims_summary(table).splitlines()
    assert lines[1] == "  total: none"
    assert lines[2] == "  beyond the paper (counted apart): 1 reproduced"


def test_a_file_that_is_not_a_mapping_is_refused_at_the_top_level(tmp_path):
    from rwp.claims.schema import ClaimsFile

    path = tmp_path / "claims.yaml"
    path.write_text("- a\n- b\n")
    with pytest.raises(ClaimsError, match=r"claims.yaml: \(top level\): "):
        load_model(path, ClaimsFile)


def test_an_approx_value_exactly_on_its_slackened_edge_passes_and_the_next_float_fails():
    from rwp.claims.reduce import edge_slack

    comparison = Comparison(op="approx", value=0.0, abs=0.25)
    edge = comparison.tolerance + edge_slack(comparison)
    assert passes([edge, -edge], comparison).tolist() == [True, True]
    beyond = np.nextafter(edge, np.inf)
    assert passes([beyond, -beyond], comparison).tolist() == [False, False]
