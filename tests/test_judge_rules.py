"""The judging rules of one measured value: missing values, the edge of a tolerance, the
margin's sign and the allowed range a reason states (rwp.claims.reduce, rwp.claims.evaluate).

The properties are stated on the functions' contracts and checked with hypothesis on values
built to sit on, just inside and just outside each edge, where floating point decides.
"""

from __future__ import annotations

import math
import re

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rwp.claims.evaluate import allowed_range, format_value, margin, verdict
from rwp.claims.reduce import added_slack, edge_distance, edge_slack, passes
from rwp.claims.schema import Claim, Comparison


def claim_of(op: str, value: float | bool, unit: str = "s", **tolerance: float) -> Claim:
    return Claim.model_validate({
        "id": "c", "where": {"section": "s", "quote": "q"}, "statement": "The bar settles.",
        "source": {"kind": "metrics"}, "tolerance_note": "n", "unit": unit,
        "measure": {"select": {"column": "settling_time_s"}},
        "compare": {"op": op, "value": value, **tolerance},
    })  # fmt: skip


# ----------------------------------------------------------------------------- missing values


@pytest.mark.parametrize("missing", [None, math.nan, np.float64("nan"), pd.NA, "", " ", "nan"])
@pytest.mark.parametrize("compare", [("approx", 0.4, {"rel": 0.1}), ("le", 1.0, {}),
                                     ("eq", True, {})])  # fmt: skip
def test_a_missing_measured_value_is_not_applicable(missing, compare):
    """An entirely missing value (however a table spells it) is not judged: ``not
    applicable``, with a reason that says so, never ``Measured , outside ...``."""
    op, value, tol = compare
    claim = claim_of(op, value, **tol)
    outcome, reason = verdict(claim, missing)
    assert outcome == "not applicable"
    assert reason == "There is no measured value: every selected value is missing."
    assert format_value(missing) == ""
    assert math.isnan(margin(claim, missing))


def test_a_fallen_run_decides_before_a_missing_value():
    claim = claim_of("approx", 0.4, rel=0.1)
    outcome, reason = verdict(claim, None, n=3, n_fell=1)
    assert outcome == "not reproduced" and reason.startswith("The bar fell")


# ----------------------------------------------------------------------------- the edge


def test_a_value_on_the_slackened_edge_is_reproduced_with_margin_zero():
    """``at most 0 + 1``: 1 + 1e-9 is on the edge up to the slack; it passes, and its
    margin is 0, not -1e-9 (the sign of a margin must agree with the verdict)."""
    claim = claim_of("le", 0.0, abs=1.0)
    edge = 0.0 + (1.0 + added_slack(claim.compare))
    assert verdict(claim, edge)[0] == "reproduced"
    assert margin(claim, edge) == 0.0
    beyond = np.nextafter(edge, math.inf)
    assert verdict(claim, beyond)[0] == "not reproduced"
    assert margin(claim, beyond) < 0


def test_the_margin_is_the_distance_to_the_printed_edge_over_the_tolerance():
    claim = claim_of("approx", 0.4, rel=0.1)  # 0.36 to 0.44
    assert margin(claim, 0.4) == pytest.approx(1.0)
    assert margin(claim, 0.38) == pytest.approx(0.5)
    assert margin(claim, 0.46) == pytest.approx(-0.5)
    assert margin(claim, 0.36) == 0.0  # |0.36 - 0.4| is 0.040000000000000036
    le = claim_of("le", 2.0, abs=0.5)  # at most 2.5
    assert margin(le, 2.0) == pytest.approx(1.0)
    assert margin(le, 3.0) == pytest.approx(-1.0)
    ge = claim_of("ge", 2.0, abs=0.5)  # at least 1.5
    assert margin(ge, 2.0) == pytest.approx(1.0)
    assert margin(ge, 1.0) == pytest.approx(-1.0)
    bare = claim_of("lt", 4.0)  # below 4, no tolerance: over |value|
    assert margin(bare, 3.0) == pytest.approx(0.25)
    assert margin(bare, 5.0) == pytest.approx(-0.25)


def test_strict_comparisons_without_tolerance_stay_strict():
    for op, inside in (("lt", 0.999), ("gt", 1.001)):
        comparison = Comparison(op=op, value=1.0)
        assert added_slack(comparison) == 0.0
        assert passes([1.0, inside], comparison).tolist() == [False, True]
    with_tol = Comparison(op="lt", value=1.0, abs=0.5)
    assert added_slack(with_tol) == edge_slack(with_tol) > 0


OPS = ["approx", "le", "lt", "ge", "gt"]


@st.composite
def on_an_edge(draw):
    """A comparison and a value at one of its edges (the printed or the slackened one),
    moved by a few ulps either way, or anywhere."""
    op = draw(st.sampled_from(OPS))
    value = draw(st.floats(-1e3, 1e3, allow_nan=False, allow_subnormal=False))
    tol_abs = draw(st.sampled_from([0.0, 1e-3, 0.25, 1.0, 7.5]))
    tol_rel = draw(st.sampled_from([0.0, 0.01, 0.1, 0.5]))
    if op == "approx" and tol_abs == 0 and tol_rel == 0:
        tol_abs = 0.1
    comparison = Comparison(op=op, value=value, abs=tol_abs, rel=tol_rel)
    tol = comparison.tolerance
    slack = added_slack(comparison)
    edges = []
    if op in ("approx", "le", "lt"):
        edges += [value + tol, value + (tol + slack)]
    if op in ("approx", "ge", "gt"):
        edges += [value - tol, value - (tol + slack)]
    measured = draw(st.sampled_from(edges))
    for _ in range(draw(st.integers(0, 3))):
        measured = np.nextafter(measured, draw(st.sampled_from([-math.inf, math.inf])))
    if draw(st.booleans()):
        measured = draw(st.floats(-2e3, 2e3, allow_nan=False))
    return comparison, float(measured)


def _claim_of(comparison: Comparison) -> Claim:
    return claim_of(comparison.op, comparison.value, abs=comparison.abs, rel=comparison.rel)


@settings(max_examples=600, deadline=None)
@given(on_an_edge())
def test_the_margin_never_contradicts_the_verdict(case):
    """Reproduced: margin >= 0; not reproduced: margin <= 0 (no threshold, no rounding
    allowance: the two read one edge, :func:`edge_distance`)."""
    comparison, measured = case
    claim = _claim_of(comparison)
    outcome, _ = verdict(claim, measured)
    m = margin(claim, measured)
    if math.isnan(m):
        assert comparison.tolerance == 0 and comparison.value == 0
        return
    assert outcome in ("reproduced", "not reproduced")
    if outcome == "reproduced":
        assert m >= 0, (comparison, measured, m)
    else:
        assert m <= 0, (comparison, measured, m)


@settings(max_examples=300, deadline=None)
@given(on_an_edge())
def test_passes_is_the_sign_of_the_edge_distance(case):
    comparison, measured = case
    d = float(edge_distance([measured], comparison)[0])
    ok = bool(passes([measured], comparison)[0])
    assert ok == (d >= 0 if comparison.op in ("approx", "le", "ge") else d > 0)


# ----------------------------------------------------------------------------- reasons


def _stated_range(text: str) -> tuple[float, float]:
    """The interval an ``allowed_range`` text states (numbers as printed, 4 digits)."""
    numbers = [float(x) for x in re.findall(r"-?\d+(?:\.\d+)?(?:e[-+]?\d+)?", text)]
    if " to " in text:
        return numbers[0], numbers[1]
    if text.startswith(("at most", "below")):
        return -math.inf, numbers[0]
    return numbers[0], math.inf


def _printed_slack(x: float) -> float:
    """Half a unit of the 4th significant digit of ``x`` (how far ``%.4g`` may move it)."""
    if x == 0 or not math.isfinite(x):
        return 0.0
    return 0.5 * 10 ** (math.floor(math.log10(abs(x))) - 3)


@settings(max_examples=400, deadline=None)
@given(on_an_edge(), st.floats(0, 1))
def test_the_stated_range_holds_every_value_that_passes(case, where):
    """A reason's ``(0.36 to 0.44 s)``, ``(at most 2.5 s)`` ...: every value that passes lies
    in it (up to its 4 printed digits) and a value past it fails; a swapped edge (``at most
    value - tol``) or a dropped tolerance is caught."""
    comparison, measured = case
    claim = _claim_of(comparison)
    lo, hi = _stated_range(allowed_range(claim))
    tol = comparison.tolerance
    v = float(comparison.value)
    for x in (measured, v, v - tol + 2 * where * tol):
        if bool(passes([x], comparison)[0]):
            assert lo - _printed_slack(lo) - edge_slack(comparison) <= x, (allowed_range(claim), x)
            assert x <= hi + _printed_slack(hi) + edge_slack(comparison), (allowed_range(claim), x)
    past = 2 * max(_printed_slack(lo), _printed_slack(hi)) + 2 * edge_slack(comparison) + 1e-6
    for x in (lo - past, hi + past):
        if math.isfinite(x) and tol > 0:
            assert not bool(passes([x], comparison)[0]), (allowed_range(claim), x)


def test_the_reason_states_the_allowed_range_and_the_measured_value():
    claim = claim_of("approx", 0.4, rel=0.1)
    assert verdict(claim, 0.373)[1] == (
        "Measured 0.373 s, inside what the claim allows (0.36 to 0.44 s)."
    )
    assert verdict(claim, 0.116)[1] == (
        "Measured 0.116 s, outside what the claim allows (0.36 to 0.44 s)."
    )
    assert allowed_range(claim_of("le", 2.0, abs=0.5)) == "at most 2.5 s"
    assert allowed_range(claim_of("lt", 2.0, abs=0.5)) == "below 2.5 s"
    assert allowed_range(claim_of("ge", 2.0, abs=0.5)) == "at least 1.5 s"
    assert allowed_range(claim_of("gt", 2.0, abs=0.5)) == "above 1.5 s"
    assert allowed_range(claim_of("eq", 3.0, unit="")) == "exactly 3"
    assert allowed_range(claim_of("eq", True)) == "True"


# ----------------------------------------------------------------------------- all / any


@pytest.mark.parametrize("how", ["all", "any"])
def test_all_or_any_of_only_blanks_has_no_value(how):
    """A blank counts as False beside real values, but a selection of blanks only has no
    measured value: not applicable, not a fabricated ``False`` (both reduction paths)."""
    from rwp.claims.indexed import measure_one
    from rwp.claims.reduce import reduce_selection
    from rwp.claims.schema import Measure, Selection

    frame = pd.DataFrame({"law": ["ioc", "ioc", "lqr"], "settled": [np.nan, " ", "True"]},
                         dtype=object)  # fmt: skip
    picked = Selection(column="settled", where={"law": "ioc"}, aggregate=how)
    value = reduce_selection(frame, picked)["value"][0]
    assert value != value  # NaN
    fast, n, _ = measure_one(frame, Measure(select=picked))
    assert fast != fast and n == 2
    claim = claim_of("eq", True)
    assert verdict(claim, fast)[0] == "not applicable"
    mixed = Selection(column="settled", aggregate=how)
    expected = how == "any"  # one True beside the blanks: all False, any True
    assert bool(reduce_selection(frame, mixed)["value"][0]) is expected
    assert bool(measure_one(frame, Measure(select=mixed))[0]) is expected
    grouped = reduce_selection(frame, Selection(column="settled", aggregate=how), by=["law"])
    by_law = dict(zip(grouped["law"], grouped["value"], strict=True))
    assert by_law["ioc"] != by_law["ioc"] and bool(by_law["lqr"]) is True


# ----------------------------------------------------------------------------- premises, summaries


def _with_premise(rows: str) -> Claim:
    data = claim_of("approx", 0.4, rel=0.1).model_dump(mode="json", exclude_none=True)
    data["applies_when"] = [{"where": {"u_bound": {"le": 10.0}}, "rows": rows,
                             "otherwise": "Only with |u| <= 10."}]  # fmt: skip
    return Claim.model_validate(data)


@pytest.mark.parametrize("rows", ["all", "any"])
def test_a_premise_on_one_run_and_on_none(rows):
    from rwp.claims.evaluate import premise_failure

    claim = _with_premise(rows)
    one = pd.DataFrame({"u_bound": [10.0]})
    assert premise_failure(claim, one) is None
    assert premise_failure(claim, pd.DataFrame({"u_bound": [85.0]})) == "Only with |u| <= 10."
    assert premise_failure(claim, pd.DataFrame({"u_bound": []}, dtype=float)) is not None
    mixed = pd.DataFrame({"u_bound": [10.0, 85.0]})
    assert (premise_failure(claim, mixed) is None) is (rows == "any")


def test_a_summary_value_is_a_number_or_a_boolean_and_says_what_is_missing(tmp_path):
    import json

    from rwp.claims.evaluate import summary_value
    from rwp.claims.reduce import SelectionError

    (tmp_path / "summary.json").write_text(json.dumps(
        {"n": 3, "ok": True, "x": 0.25, "text": "a", "none": None}
    ))  # fmt: skip
    assert summary_value("n", tmp_path) == 3.0 and isinstance(summary_value("n", tmp_path), float)
    assert summary_value("ok", tmp_path) is True
    assert summary_value("x", tmp_path) == 0.25
    for key, message in (("text", "not a number"), ("none", "not a number"),
                         ("gone", "key 'gone' missing")):  # fmt: skip
        with pytest.raises(SelectionError, match=message):
            summary_value(key, tmp_path)
    with pytest.raises(SelectionError, match="missing"):
        summary_value("n", tmp_path / "elsewhere")
    (tmp_path / "summary.json").write_text("{not json")
    with pytest.raises(SelectionError, match="not readable JSON"):
        summary_value("n", tmp_path)


def test_format_value_of_every_kind():
    assert format_value(math.inf) == "inf" and format_value(-math.inf) == "-inf"
    assert format_value(np.bool_(True)) == "True" and format_value(False) == "False"
    assert format_value(0.1 + 0.2) == "0.3" and format_value(1234567.891234) == "1234567.891"
    assert format_value(np.float32(0.5)) == "0.5" and format_value(3) == "3"


def test_describe_where_of_each_condition():
    from rwp.claims.reduce import describe_where

    assert describe_where({}) == "all rows"
    assert describe_where({"law": "ioc", "q21": {"ge": 3e7}, "Ts": 0.001}) == (
        "law=ioc, q21>=3e+07, Ts=0.001"
    )
    assert describe_where({"law": {"in": ["ioc", "lqr"]}}) == "law in ['ioc', 'lqr']"


def test_the_claims_check_reads_no_metrics_table_through_a_link(tmp_path):
    """metrics.csv is read as a regular file (rwp.runs.tables): a link is refused."""
    from rwp.claims.evaluate import ResultFiles
    from rwp.runs.tables import ResultFileError

    real = tmp_path / "real.csv"
    real.write_text("run_id,settling_time_s\n0,0.4\n")
    folder = tmp_path / "exp"
    folder.mkdir()
    (folder / "metrics.csv").symlink_to(real)
    with pytest.raises(ResultFileError, match="symbolic link"):
        ResultFiles().read(folder / "metrics.csv")
    (folder / "metrics.csv").unlink()
    (folder / "metrics.csv").write_text(real.read_text())
    assert ResultFiles().read(folder / "metrics.csv")["settling_time_s"].tolist() == [0.4]


def test_a_time_that_did_not_settle_names_the_runs_samples(tmp_path):
    from rwp.claims.evaluate import judge

    pd.DataFrame({"run_id": [0, 1], "controller": ["IOC", "IOC"], "n_samples": [1000, 2000],
                  "settling_time_s": [math.inf, math.inf], "fell": [False, False]}).to_csv(
        tmp_path / "metrics.csv", index=False)  # fmt: skip
    data = claim_of("approx", 0.4, rel=0.1).model_dump(mode="json", exclude_none=True)
    data["measure"] = {"select": {"column": "settling_time_s", "aggregate": "min"}}
    claim = Claim.model_validate(data)
    value, outcome, reason, m = judge(claim, tmp_path)
    assert value == math.inf and outcome == "not reproduced" and math.isnan(m)
    assert reason.startswith("Did not settle within its 2000 samples:")
    assert verdict(claim, math.inf)[1].startswith("Did not settle within the run:")


def test_a_pair_side_that_matches_no_trajectory_says_so(tmp_path):
    from rwp.claims.evaluate import judge

    pd.DataFrame({"run_id": [0, 1], "law": ["lyapunov", "idapbc"], "fell": [False, False]}).to_csv(
        tmp_path / "metrics.csv", index=False
    )
    k = np.arange(4)
    pd.DataFrame({"run_id": np.repeat([0, 1], 4), "k": np.tile(k, 2),
                  "x1": [0.2, 0.1, 0.05, 0.0, 0.2, 0.12, 0.05, 0.01]}).to_csv(
        tmp_path / "trajectories.csv", index=False)  # fmt: skip
    data = claim_of("le", 0.01, unit="").model_dump(mode="json", exclude_none=True)
    data["source"] = {"kind": "trajectories"}
    data["measure"] = {"pair": {"left": {"column": "x1", "where": {"law": "lyapunov"}},
                                "right": {"column": "x1", "where": {"law": "idapbc"}}}}  # fmt: skip
    value, outcome, _, _ = judge(Claim.model_validate(data), tmp_path)
    assert value == pytest.approx(0.02 / 0.2) and outcome == "not reproduced"
    data["measure"]["pair"]["right"]["where"] = {"law": "ida"}
    value, outcome, reason, _ = judge(Claim.model_validate(data), tmp_path)
    assert value is None and outcome == "not applicable"
    assert reason == "No trajectory matches {'law': 'ida'}."


def test_a_fallen_reason_counts_the_diverged_runs():
    from rwp.claims.evaluate import fallen_reason

    assert "(1 of them diverged)" in fallen_reason(3, 2, 1)
    assert "diverged" not in fallen_reason(3, 2, 0)
    assert fallen_reason(3, 2, 2).startswith("The state diverged")
    assert "in the selected run," in fallen_reason(1, 1)


def _chatter_table(tmp_path, switches: float, settling: float) -> None:
    pd.DataFrame({"run_id": [0], "controller": ["Lyapunov"], "law": ["lyapunov"], "Ts": [1e-3],
                  "u_sign_changes_per_s": [switches], "frac_at_bound": [0.9],
                  "settling_time_s": [settling], "fell": [False]}).to_csv(
        tmp_path / "metrics.csv", index=False)  # fmt: skip


def test_a_law_switching_exactly_at_the_limit_chatters_and_only_judged_rows_say_so(tmp_path):
    from rwp.claims.evaluate import CHATTER_SWITCHES_PER_SAMPLE, judge

    data = claim_of("approx", 0.4, rel=0.1).model_dump(mode="json", exclude_none=True)
    data["note_chattering"] = True
    claim = Claim.model_validate(data)
    _chatter_table(tmp_path, CHATTER_SWITCHES_PER_SAMPLE / 1e-3, 0.41)
    _, outcome, reason, _ = judge(claim, tmp_path)
    assert outcome == "reproduced" and "Lyapunov chatters (100 sign changes" in reason
    _chatter_table(tmp_path, 99.0, 0.41)
    assert "chatters" not in judge(claim, tmp_path)[2]
    _chatter_table(tmp_path, 500.0, math.nan)
    value, outcome, reason, _ = judge(claim, tmp_path)
    assert outcome == "not applicable" and "chatters" not in reason


def test_a_group_column_not_set_on_every_selected_row_does_not_group():
    from rwp.claims.reduce import reduce_selection
    from rwp.claims.schema import Selection

    frame = pd.DataFrame({"q21": [1.0, np.nan, 2.0], "settling_time_s": [0.3, 0.5, 0.4]})
    out = reduce_selection(frame, Selection(column="settling_time_s", aggregate="min"),
                           by=["q21"])  # fmt: skip
    assert list(out.columns) == ["value", "n", "n_fell"]
    assert out["value"].tolist() == [0.3] and out["n"].tolist() == [3]
