"""The judge of one claim on one experiment (rwp.claims.evaluate), function by function.

Small tables built here, held in memory (:class:`ResultFiles` frames) or written to a
temporary folder, so that every expected value, verdict and sentence follows from the
rows by hand: which specs a claim selects, which rows a measure reads, the value of a
pair of signals, the premises, the notes of a chattering law and of a longer horizon,
the rows of an analysis claim and the refusals of a misspelt claims file.
"""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from rwp.claims.evaluate import (
    COLUMNS,
    ClaimsError,
    ResultFiles,
    SpecInfo,
    _header,
    _load_rows,
    _read_columns,
    allowed_range,
    chattering_note,
    check,
    discover_specs,
    discriminating,
    evaluate,
    evaluate_claim,
    fallen_reason,
    format_value,
    horizon_note,
    judge,
    margin,
    matching_specs,
    measured_value,
    premise_failure,
    read_claims_csv,
    selected_mask,
    summary_value,
    to_csv_text,
    trajectories_file,
    verdict,
    write_golden,
)
from rwp.claims.reduce import SelectionError, added_slack, edge_slack
from rwp.claims.schema import Claim, ClaimsFile
from rwp.runs.tables import ResultFileError


def claim_of(**fields) -> Claim:
    """A metrics claim (IOC's settling time approx 0.4 s +- 10 %), ``fields`` replaced."""
    base = {
        "id": "c", "where": {"section": "s", "quote": "q"}, "statement": "The bar settles.",
        "source": {"kind": "metrics"}, "tolerance_note": "n", "unit": "s",
        "measure": {"select": {"column": "settling_time_s", "where": {"controller": "IOC"}}},
        "compare": {"op": "approx", "value": 0.4, "rel": 0.1},
    }  # fmt: skip
    base.update(fields)
    return Claim.model_validate(base)


def spec(stem: str, kind: str = "simulation", setup: str | None = "reading",
         figure: str = "none", analysis: str | None = None) -> SpecInfo:  # fmt: skip
    return SpecInfo(stem=stem, kind=kind, setup=setup, figure=figure, analysis=analysis)


FOLDER = Path("/nonexistent-results/exp")


def files_of(folder: Path = FOLDER, **tables: pd.DataFrame) -> ResultFiles:
    """Result files held in memory: ``metrics``, ``trajectories`` or ``<table>`` frames."""
    frames = {}
    for name, frame in tables.items():
        if name == "trajectories":
            frames[trajectories_file(folder)] = frame
        else:
            frames[folder / f"{name}.csv"] = frame
    return ResultFiles(frames)


# ----------------------------------------------------------------------------- specs


def write_yaml(path: Path, data) -> None:
    path.write_text(yaml.safe_dump(data), encoding="utf-8")


def test_discover_specs_reads_kind_setup_figure_and_analysis_and_skips_data_files(tmp_path):
    write_yaml(tmp_path / "b_sim.yaml", {"setup": "reading", "figure": {"kind": "fig3"}})
    write_yaml(tmp_path / "a_ana.yaml", {"kind": "analysis", "analysis": "theory_checks"})
    write_yaml(tmp_path / "c_odd.yaml", {"setup": "as_printed", "figure": "fig2"})
    write_yaml(tmp_path / "claims.yaml", {"claims": []})
    write_yaml(tmp_path / "deviations.yaml", [1, 2])
    (tmp_path / "notes.txt").write_text("not a spec")
    specs = discover_specs(tmp_path)
    assert specs == [
        SpecInfo("a_ana", "analysis", None, "none", "theory_checks"),
        SpecInfo("b_sim", "simulation", "reading", "fig3", None),
        SpecInfo("c_odd", "simulation", "as_printed", "none", None),
    ]


def test_discover_specs_refuses_a_spec_that_is_not_a_mapping(tmp_path):
    write_yaml(tmp_path / "bad.yaml", [1, 2])
    with pytest.raises(ClaimsError, match=r"bad\.yaml: a spec must be a mapping"):
        discover_specs(tmp_path)


def test_discover_specs_refuses_a_spec_that_is_not_yaml(tmp_path):
    (tmp_path / "broken.yaml").write_text("a: [1, 2\n", encoding="utf-8")
    with pytest.raises(ClaimsError, match=r"broken\.yaml: line 2: invalid YAML"):
        discover_specs(tmp_path)


SPECS = [
    spec("fig3_a", figure="fig3"),
    spec("fig3_b", setup="as_printed", figure="fig3"),
    spec("fig2_a", figure="fig2"),
    spec("other"),
    spec("ana_x", kind="analysis", setup=None, analysis="theory_checks"),
    spec("ana_y", kind="analysis", setup=None, analysis="limits"),
]


@pytest.mark.parametrize(("source", "stems"), [
    ({"kind": "metrics"}, ["fig3_a", "fig3_b", "fig2_a", "other"]),
    ({"kind": "metrics", "experiments": ["fig2_*", "oth*"]}, ["fig2_a", "other"]),
    ({"kind": "metrics", "experiments": ["nothing*", "fig3_b"]}, ["fig3_b"]),
    ({"kind": "metrics", "figure": ["fig3"]}, ["fig3_a", "fig3_b"]),
    ({"kind": "metrics", "figure": ["fig2", "none"]}, ["fig2_a", "other"]),
    ({"kind": "summary", "analysis": "limits", "key": "k"}, ["ana_y"]),
    ({"kind": "table", "analysis": "theory_checks", "table": "t"}, ["ana_x"]),
    ({"kind": "table", "analysis": "theory_checks", "table": "t", "experiments": ["ana_y"]}, []),
])  # fmt: skip
def test_matching_specs_select_by_kind_stem_globs_figure_and_analysis(source, stems):
    setups = ["reading"] if source["kind"] in ("table", "summary") else None
    extra = {"setups": setups} if setups else {}
    if source["kind"] == "summary":
        claim = claim_of(source=source, measure=None, **extra)
    else:
        claim = claim_of(source=source, **extra)
    assert [s.stem for s in matching_specs(claim, SPECS)] == stems


# ----------------------------------------------------------------------------- reading rows


METRICS = pd.DataFrame({
    "run_id": [0, 1, 2],
    "controller": ["IOC", "Lyapunov", "IDA-PBC"],
    "settling_time_s": [0.38, 0.5, 0.61],
    "fell": [False, False, False],
    "Ts": [1e-3, 1e-3, 1e-3],
    "n_samples": [1000, 1000, 1000],
})  # fmt: skip


def test_load_rows_names_the_missing_result_file():
    metrics_claim = claim_of()
    with pytest.raises(SelectionError, match=r"the result file .*metrics\.csv is missing"):
        _load_rows(metrics_claim, FOLDER, files_of())
    traj_claim = claim_of(source={"kind": "trajectories"},
                          measure={"select": {"column": "x1", "aggregate": "max"}})  # fmt: skip
    with pytest.raises(SelectionError, match=r"the result file .*metrics\.csv is missing"):
        _load_rows(traj_claim, FOLDER, files_of())
    with pytest.raises(SelectionError, match=r"the result file .*trajectories\.parquet is missing"):
        _load_rows(traj_claim, FOLDER, files_of(metrics=METRICS))
    table_claim = claim_of(
        source={"kind": "table", "analysis": "a", "table": "gains"}, setups=["reading"]
    )
    with pytest.raises(SelectionError, match=r"the result file .*/exp/gains\.csv is missing"):
        _load_rows(table_claim, FOLDER, files_of(metrics=METRICS))
    rows = _load_rows(table_claim, FOLDER, files_of(gains=METRICS))
    assert rows.frame is METRICS
    assert _load_rows(metrics_claim, FOLDER, files_of(metrics=METRICS)).frame is METRICS


def test_trajectory_rows_carry_the_metrics_columns_asked_for():
    traj = pd.DataFrame({"run_id": [0, 0, 1], "k": [0, 1, 0], "x1": [0.1, 0.05, 0.2],
                         "controller": ["from traj"] * 3})  # fmt: skip
    files = files_of(metrics=METRICS, trajectories=traj)
    every = files.trajectory_rows(FOLDER)
    assert list(every.columns) == ["run_id", "k", "x1", "controller", "settling_time_s",
                                   "fell", "Ts", "n_samples"]  # fmt: skip
    assert every["controller"].tolist() == ["from traj"] * 3  # the trajectory's own column
    assert every["settling_time_s"].tolist() == [0.38, 0.38, 0.5]
    some = files.trajectory_rows(FOLDER, frozenset({"fell", "x1"}))
    assert list(some.columns) == ["run_id", "k", "x1", "controller", "fell"]
    assert files.trajectory_rows(FOLDER, frozenset({"fell", "x1"})) is some  # once


def test_read_columns_are_those_of_every_selection_and_the_pair():
    claim = claim_of(
        source={"kind": "trajectories"},
        measure={"pair": {
            "left": {"column": "x1", "where": {"controller": "IOC"}},
            "right": {"expr": "abs(x2) + u", "where": {"law": "lyapunov", "q21": 1.0}},
            "align_on": "t",
        }},
    )  # fmt: skip
    assert _read_columns(claim) == {"run_id", "fell", "t", "x1", "controller", "x2", "u",
                                    "law", "q21"}  # fmt: skip
    diff = claim_of(measure={"select": {"column": "settling_time_s"},
                             "minus": {"column": "overshoot_pct", "where": {"law": "ioc"}}})
    assert _read_columns(diff) == {"run_id", "fell", "settling_time_s", "overshoot_pct", "law"}


def test_header_of_a_csv_and_of_an_unreadable_file(tmp_path):
    (tmp_path / "t.csv").write_text("a,b,c\n1,2,3\n")
    assert _header(tmp_path / "t.csv") == ["a", "b", "c"]
    assert _header(tmp_path / "missing.csv") == []


def test_result_files_read_each_file_once_and_through_the_metrics_reader(tmp_path):
    METRICS.to_csv(tmp_path / "metrics.csv", index=False)
    (tmp_path / "extra.csv").write_text("a,b,c\n1,,nan\n")
    files = ResultFiles()
    assert files.has(tmp_path / "metrics.csv") and not files.has(tmp_path / "none.csv")
    first = files.read(tmp_path / "metrics.csv")
    assert first is files.read(tmp_path / "metrics.csv")
    pd.testing.assert_frame_equal(first, METRICS)
    extra = files.read(tmp_path / "extra.csv")
    assert extra["a"].tolist() == [1] and math.isnan(extra["b"].iloc[0])
    assert math.isnan(extra["c"].iloc[0])  # "nan" in an analysis table is no value
    assert files.table(tmp_path / "metrics.csv") is files.table(tmp_path / "metrics.csv")


def test_result_files_read_parquet_trajectories_and_refuse_an_unreadable_metrics_file(tmp_path):
    assert trajectories_file(tmp_path) == tmp_path / "trajectories.parquet"  # none yet
    traj = pd.DataFrame({"run_id": [0, 0], "k": [0, 1], "x1": [0.1, 0.05]})
    traj.to_csv(tmp_path / "trajectories.csv", index=False)
    assert trajectories_file(tmp_path) == tmp_path / "trajectories.csv"  # written before
    traj.to_parquet(tmp_path / "trajectories.parquet", index=False)
    assert trajectories_file(tmp_path) == tmp_path / "trajectories.parquet"
    pd.testing.assert_frame_equal(ResultFiles().read(tmp_path / "trajectories.parquet"), traj)
    (tmp_path / "metrics.csv").write_text("")
    with pytest.raises(ResultFileError, match=r"metrics\.csv: unreadable CSV"):
        ResultFiles().read(tmp_path / "metrics.csv")


# ----------------------------------------------------------------------------- measured values


def pair_claim(relative: bool = True, left=None, right=None, **fields) -> Claim:
    return claim_of(
        source={"kind": "trajectories"},
        measure={"pair": {
            "left": left or {"column": "x1", "where": {"controller": "Lyapunov"}},
            "right": right or {"column": "x1", "where": {"controller": "IDA-PBC"}},
            "relative": relative,
        }},
        compare={"op": "le", "value": 0.01}, unit="", **fields,
    )  # fmt: skip


def trajectories(**x1_by_run) -> pd.DataFrame:
    """Long-format x1 of runs 0, 1, 2 (``r0=...``), samples in a shuffled order."""
    parts = []
    for name, x1 in x1_by_run.items():
        k = np.arange(len(x1))[::-1]  # written last sample first: the order is k's
        parts.append(pd.DataFrame({"run_id": int(name[1:]), "k": k, "x1": np.asarray(x1)[k]}))
    return pd.concat(parts, ignore_index=True)


def test_a_pair_is_the_largest_difference_over_the_left_start():
    traj = trajectories(r0=[9.0, 9.0], r1=[0.5, 0.2, 0.1], r2=[0.5, 0.3, 0.15])
    files = files_of(metrics=METRICS, trajectories=traj)
    value, n, n_fell = measured_value(pair_claim(), FOLDER, files)
    assert value == pytest.approx(0.1 / 0.5) and (n, n_fell) == (2, 0)
    absolute, _, _ = measured_value(pair_claim(relative=False), FOLDER, files)
    assert absolute == pytest.approx(0.1)
    swapped = pair_claim(left={"column": "x1", "where": {"controller": "IDA-PBC"}},
                         right={"column": "x1", "where": {"controller": "Lyapunov"}})
    assert measured_value(swapped, FOLDER, files)[0] == pytest.approx(0.1 / 0.5)


def test_a_pair_aligns_on_the_samples_both_signals_have():
    traj = trajectories(r1=[1.0, 0.5, 0.25, 0.0], r2=[2.0, 0.5, 0.5])
    files = files_of(metrics=METRICS, trajectories=traj)
    assert measured_value(pair_claim(), FOLDER, files)[0] == pytest.approx(1.0)


def test_a_pair_counts_the_runs_whose_bar_fell():
    metrics = METRICS.assign(fell=[False, True, True])
    traj = trajectories(r1=[1.0, 0.5], r2=[1.0, 0.25])
    files = files_of(metrics=metrics, trajectories=traj)
    assert measured_value(pair_claim(), FOLDER, files)[1:] == (2, 2)
    one = METRICS.assign(fell=[False, False, True])
    files = files_of(metrics=one, trajectories=traj)
    assert measured_value(pair_claim(), FOLDER, files)[1:] == (2, 1)
    text = METRICS.assign(fell=["False", "True", "False"])
    files = files_of(metrics=text, trajectories=traj)
    assert measured_value(pair_claim(), FOLDER, files)[1:] == (2, 1)


def test_a_pair_side_must_pick_one_run_and_the_sides_must_overlap():
    two = METRICS.assign(controller=["IOC", "Lyapunov", "Lyapunov"])
    traj = trajectories(r1=[1.0, 0.5], r2=[1.0, 0.25])
    files = files_of(metrics=two, trajectories=traj)
    with pytest.raises(SelectionError, match="expected one run, found 2"):
        measured_value(pair_claim(right={"column": "x1", "where": {"law": "x"}}), FOLDER, files)
    files = files_of(metrics=METRICS, trajectories=traj)
    with pytest.raises(SelectionError, match=r"no trajectory matches \{'controller': 'IOC'\}"):
        measured_value(pair_claim(left={"column": "x1", "where": {"controller": "IOC"}}),
                       FOLDER, files)  # fmt: skip
    apart = trajectories(r1=[1.0, 0.5], r2=[1.0, 0.25])
    apart.loc[apart.run_id == 2, "k"] += 10
    files = files_of(metrics=METRICS, trajectories=apart)
    with pytest.raises(SelectionError, match="the two signals share no k"):
        measured_value(pair_claim(), FOLDER, files)


def test_a_pair_side_over_the_whole_table_needs_one_run_id():
    traj = trajectories(r1=[1.0, 0.5], r2=[1.0, 0.25])
    files = files_of(metrics=METRICS, trajectories=traj)
    every = pair_claim(left={"column": "x1", "where": {"k": {"ge": 0}}})
    with pytest.raises(SelectionError, match="expected one run, found 2"):
        measured_value(every, FOLDER, files)


def test_measured_values_are_python_floats_and_booleans():
    files = files_of(metrics=METRICS.assign(settled=[True, True, False]))
    value, n, n_fell = measured_value(claim_of(), FOLDER, files)
    assert type(value) is float and value == 0.38 and (n, n_fell) == (1, 0)
    flag = claim_of(measure={"select": {"column": "settled", "aggregate": "all"}},
                    compare={"op": "eq", "value": True})  # fmt: skip
    value, _, _ = measured_value(flag, FOLDER, files)
    assert value is False
    count = claim_of(measure={"select": {"column": "settled", "aggregate": "count"}},
                     compare={"op": "eq", "value": 3})  # fmt: skip
    value, _, _ = measured_value(count, FOLDER, files)
    assert type(value) is float and value == 3.0


def test_a_summary_claim_has_no_rows_to_reduce():
    claim = claim_of(source={"kind": "summary", "analysis": "a", "key": "k"}, measure=None,
                     setups=["reading"])  # fmt: skip
    files = files_of(metrics=METRICS, trajectories=trajectories(r1=[1.0]))
    with pytest.raises(SelectionError, match="^a summary claim has no rows to reduce$"):
        measured_value(claim, FOLDER, files)


def test_summary_values(tmp_path):
    with pytest.raises(SelectionError, match=r"the result file .*summary\.json is missing"):
        summary_value("a", tmp_path)
    (tmp_path / "summary.json").write_text(json.dumps(
        {"flag": True, "count": 3, "x": 0.5, "text": "yes", "none": None, "list": [1]}
    ))  # fmt: skip
    assert summary_value("flag", tmp_path) is True
    count = summary_value("count", tmp_path)
    assert type(count) is float and count == 3.0
    assert summary_value("x", tmp_path) == 0.5
    for key in ("text", "none", "list"):
        with pytest.raises(SelectionError, match=f"summary.json: {key} is not a number or boolean"):
            summary_value(key, tmp_path)
    with pytest.raises(SelectionError, match=r"key 'gone' missing from .*summary\.json"):
        summary_value("gone", tmp_path)
    (tmp_path / "summary.json").write_text("{not json")
    with pytest.raises(SelectionError, match=r"summary\.json is not readable JSON"):
        summary_value("x", tmp_path)


# ----------------------------------------------------------------------------- words


@pytest.mark.parametrize(("value", "text"), [
    (True, "True"), (np.False_, "False"), (math.inf, "inf"), (-math.inf, "-inf"),
    (0.1234567890123, "0.123456789"), (3, "3"), (None, ""), (math.nan, ""),
    (np.float64(-2.5), "-2.5"),
])  # fmt: skip
def test_format_value(value, text):
    assert format_value(value) == text


@pytest.mark.parametrize(("compare", "unit", "text"), [
    ({"op": "approx", "value": 0.37, "rel": 0.1}, "s", "0.333 to 0.407 s"),
    ({"op": "eq", "value": 2.0}, "", "exactly 2"),
    ({"op": "eq", "value": 2.0, "abs": 0.5}, "s", "1.5 to 2.5 s"),
    ({"op": "le", "value": 1.0, "abs": 0.25}, "%", "at most 1.25 %"),
    ({"op": "lt", "value": 1.0, "abs": 0.25}, "", "below 1.25"),
    ({"op": "ge", "value": 1.0, "abs": 0.25}, "s", "at least 0.75 s"),
    ({"op": "gt", "value": 1.0, "rel": 0.5}, "", "above 0.5"),
    ({"op": "eq", "value": True}, "s", "True"),
])  # fmt: skip
def test_allowed_range_in_words(compare, unit, text):
    assert allowed_range(claim_of(compare=compare, unit=unit)) == text


def test_margins_of_each_comparison():
    le = claim_of(compare={"op": "le", "value": 2.0, "abs": 0.5})
    assert margin(le, 2.0) == pytest.approx(1.0) and margin(le, 3.5) == pytest.approx(-2.0)
    gt = claim_of(compare={"op": "gt", "value": 2.0, "abs": 0.5})
    assert margin(gt, 2.5) == pytest.approx(2.0) and margin(gt, 1.0) == pytest.approx(-1.0)
    bare = claim_of(compare={"op": "ge", "value": -4.0})  # no tolerance: over |value|
    assert margin(bare, -3.0) == pytest.approx(0.25) and margin(bare, -5.0) == pytest.approx(-0.25)
    approx = claim_of(compare={"op": "approx", "value": 1.0, "abs": 0.2})
    assert margin(approx, 1.1) == pytest.approx(0.5) and margin(approx, 0.7) == pytest.approx(-0.5)
    for undefined in (math.inf, -math.inf, math.nan, None, "x", True, np.True_):
        assert math.isnan(margin(approx, undefined))
    assert math.isnan(margin(claim_of(compare={"op": "eq", "value": 2.0}), 2.0))
    assert math.isnan(margin(claim_of(compare={"op": "eq", "value": True}), 1.0))
    zero = claim_of(compare={"op": "le", "value": 0.0})  # no scale at all
    assert math.isnan(margin(zero, -1.0))


def test_a_value_within_the_slack_of_the_printed_edge_has_margin_zero():
    le = claim_of(compare={"op": "le", "value": 2.0, "abs": 0.5})
    slackened = 2.0 + (0.5 + added_slack(le.compare))
    assert verdict(le, slackened)[0] == "reproduced" and margin(le, slackened) == 0.0
    beyond = float(np.nextafter(slackened, math.inf))
    assert verdict(le, beyond)[0] == "not reproduced" and margin(le, beyond) < 0
    # approx 1e6 +- 1e-3: the slack (1e-9 of 1e6) is the whole tolerance, so the centre lies
    # exactly the slack inside either printed edge: on the edge, inclusive (margin 0)
    narrow = claim_of(compare={"op": "approx", "value": 1e6, "abs": 1e-3})
    assert edge_slack(narrow.compare) == 1e-3 and verdict(narrow, 1e6)[0] == "reproduced"
    assert margin(narrow, 1e6) == 0.0
    ge = claim_of(compare={"op": "ge", "value": 2.0, "abs": 0.5})
    below = float(np.nextafter(2.0 - (0.5 + added_slack(ge.compare)), -math.inf))
    assert verdict(ge, below)[0] == "not reproduced" and margin(ge, below) < 0
    assert margin(le, 2.5) == 0.0
    assert margin(le, 2.5 + 1e-12) == 0.0
    assert margin(le, 2.5 - 1e-3) == pytest.approx(2e-3)


@pytest.mark.parametrize(("n", "n_fell", "n_diverged", "text"), [
    (1, 1, 0, "The bar fell (passed horizontal) in the selected run, so there is no "
              "regulated response to compare with the claim."),
    (3, 2, 0, "The bar fell (passed horizontal) in 2 of the 3 selected runs, so there is no "
              "regulated response to compare with the claim."),
    (3, 2, 1, "The bar fell (passed horizontal) in 2 of the 3 selected runs (1 of them "
              "diverged), so there is no regulated response to compare with the claim."),
    (3, 2, 2, "The state diverged (grew without bound) in 2 of the 3 selected runs, so there "
              "is no regulated response to compare with the claim."),
    (1, 1, 1, "The state diverged (grew without bound) in the selected run, so there is no "
              "regulated response to compare with the claim."),
])  # fmt: skip
def test_fallen_reasons(n, n_fell, n_diverged, text):
    assert fallen_reason(n, n_fell, n_diverged) == text


def test_verdicts_and_their_sentences():
    claim = claim_of(compare={"op": "approx", "value": 0.37, "rel": 0.1})
    assert verdict(claim, 0.38) == (
        "reproduced", "Measured 0.38 s, inside what the claim allows (0.333 to 0.407 s)."
    )
    assert verdict(claim, 0.123456) == (
        "not reproduced", "Measured 0.1235 s, outside what the claim allows (0.333 to 0.407 s)."
    )
    assert verdict(claim, math.inf, n_samples=1000) == ("not reproduced", (
        "Did not settle within its 1000 samples: x1 was still outside the settling band at the "
        "last sample (this is a measured time of 'more than the run', not instability)."
    ))  # fmt: skip
    assert verdict(claim, math.inf)[1].startswith("Did not settle within the run:")
    assert verdict(claim, 0.38, n=2, n_fell=1) == ("not reproduced", fallen_reason(2, 1))
    assert verdict(claim, 0.38, n_fell=1)[1].startswith("The bar fell (passed horizontal) in the "
                                                        "selected run,")  # fmt: skip
    for missing in (None, math.nan):
        assert verdict(claim, missing) == (
            "not applicable", "There is no measured value: every selected value is missing."
        )  # fmt: skip
    ignoring = claim_of(fallen_runs="ignore", compare={"op": "approx", "value": 0.37, "rel": 0.1})
    assert verdict(ignoring, 0.38, n=2, n_fell=1)[0] == "reproduced"
    unitless = claim_of(unit="", compare={"op": "le", "value": 1.0})
    assert verdict(unitless, 2.0)[1] == "Measured 2, outside what the claim allows (at most 1)."
    flag = claim_of(statement="The law is stable.", compare={"op": "eq", "value": True})
    assert verdict(flag, True) == ("reproduced", "Holds here: The law is stable.")
    assert verdict(flag, np.False_) == (
        "not reproduced", "Does not hold here: The law is stable (measured False; the claim "
        "needs True)."
    )  # fmt: skip


# ----------------------------------------------------------------------------- premises, notes


def test_premises_all_rows_any_row_and_an_empty_table():
    rows = METRICS.assign(u_bound=[10.0, 10.0, 5.0])
    every = claim_of(applies_when=[{"where": {"u_bound": 10.0}, "otherwise": "Not all."}])
    some = claim_of(applies_when=[{"where": {"u_bound": 10.0}, "rows": "any",
                                   "otherwise": "None."}])  # fmt: skip
    none = claim_of(applies_when=[{"where": {"u_bound": 1.0}, "rows": "any",
                                   "otherwise": "None."}])  # fmt: skip
    assert premise_failure(every, rows) == "Not all."
    assert premise_failure(some, rows) is None
    assert premise_failure(none, rows) == "None."
    assert premise_failure(every, rows.iloc[:2]) is None
    assert premise_failure(every, rows.iloc[:1]) is None
    assert premise_failure(every, rows.iloc[:0]) == "Not all."
    assert premise_failure(claim_of(), rows) is None
    two = claim_of(applies_when=[
        {"where": {"u_bound": 10.0}, "rows": "any", "otherwise": "First."},
        {"where": {"Ts": 1.0}, "otherwise": "Second."},
    ])  # fmt: skip
    assert premise_failure(two, rows) == "Second."


def test_selected_rows_leave_out_conditions_on_k_and_missing_columns():
    claim = claim_of(source={"kind": "trajectories"}, measure={
        "select": {"column": "x1", "where": {"controller": "IOC", "k": 3}},
        "minus": {"column": "x1", "where": {"controller": "IDA-PBC"}},
    })  # fmt: skip
    assert selected_mask(claim, METRICS).tolist() == [True, False, True]
    missing = claim_of(measure={
        "select": {"column": "settling_time_s", "where": {"law": "ioc"}},
        "minus": {"column": "settling_time_s", "where": {"controller": "Lyapunov"}},
    })  # fmt: skip
    assert selected_mask(missing, METRICS).tolist() == [False, True, False]


CHATTER = METRICS.assign(
    u_sign_changes_per_s=[150.0, 100.0, 99.9], frac_at_bound=[0.5, 0.251, 0.9]
)


def chatter_claim(**fields) -> Claim:
    return claim_of(note_chattering=True, measure={"select": {
        "column": "settling_time_s", "aggregate": "max",
        "where": {"controller": {"in": ["IOC", "Lyapunov", "IDA-PBC"]}},
    }}, **fields)  # fmt: skip


def test_a_law_switching_at_least_once_in_ten_samples_is_named_as_chattering():
    note = chattering_note(chatter_claim(), CHATTER)
    assert note == (
        " IOC chatters (150 sign changes of u per second, 50 % of samples at the bound); "
        "Lyapunov chatters (100 sign changes of u per second, 25 % of samples at the bound)"
        ": a relay, not a smooth response, is judged here."
    )
    assert chattering_note(claim_of(), CHATTER) == ""  # not asked
    bare = CHATTER[["controller", "u_sign_changes_per_s", "frac_at_bound", "Ts"]]
    assert chattering_note(chatter_claim(), bare) == note  # the columns it needs, no more
    assert chattering_note(chatter_claim(), CHATTER.drop(columns="Ts")) == ""
    quiet = CHATTER.assign(u_sign_changes_per_s=[1.0, 2.0, 99.0])
    assert chattering_note(chatter_claim(), quiet) == ""
    diverged = CHATTER.assign(diverged=[True, "True", False])
    assert chattering_note(chatter_claim(), diverged) == ""
    one = CHATTER.assign(diverged=[True, False, False])
    assert chattering_note(chatter_claim(), one).startswith(" Lyapunov chatters (100 ")
    picked = np.array([False, False, True])
    assert chattering_note(chatter_claim(), CHATTER, picked) == ""
    fine = CHATTER.assign(Ts=[1e-4, 1e-3, 1e-3])  # 150 < 0.1 / 1e-4 s: not at this Ts
    assert chattering_note(chatter_claim(), fine).startswith(" Lyapunov chatters")


HORIZON = METRICS.assign(
    horizon_extended=[True, "True", False],
    q21=[32e6, math.nan, 1.0],
    decided_outcome=["settled", "fell", "settled"],
    decided_horizon_s=[4.0, 8.5, 1.0],
    decided_settling_time_s=[0.4, math.inf, 0.3],
)


def decided_claim() -> Claim:
    return claim_of(measure={"select": {"column": "decided_settling_time_s",
                                        "aggregate": "max"}})  # fmt: skip


def test_the_runs_judged_on_a_longer_horizon_are_named():
    assert horizon_note(decided_claim(), HORIZON) == (
        " 2 of the 3 selected runs did not decide within their N samples and were judged on a "
        "longer horizon: IOC q21 = 3.2e+07 (settled on 4 s), Lyapunov (fell on 8.5 s)."
    )
    assert horizon_note(decided_claim(), HORIZON, np.array([False, False, True])) == (
        " Every selected run decided within its N samples."
    )
    no_q21 = HORIZON.drop(columns="q21")
    assert horizon_note(decided_claim(), no_q21, np.array([True, False, False])) == (
        " 1 of the 1 selected runs did not decide within their N samples and were judged on a "
        "longer horizon: IOC (settled on 4 s)."
    )
    assert horizon_note(claim_of(), HORIZON) == ""  # not a decided_* column
    one_of_two = claim_of(measure={"select": {"column": "settling_time_s", "aggregate": "max"},
                                   "minus": {"column": "decided_settling_time_s",
                                             "aggregate": "max"}})  # fmt: skip
    assert horizon_note(one_of_two, HORIZON) == horizon_note(decided_claim(), HORIZON)
    assert horizon_note(decided_claim(), HORIZON.drop(columns="horizon_extended")) == ""


# ----------------------------------------------------------------------------- judge


def test_judge_a_metrics_claim_with_its_margin():
    files = files_of(metrics=METRICS)
    claim = claim_of(measure={"select": {"column": "settling_time_s",
                                         "where": {"controller": "IOC"}}})  # fmt: skip
    value, outcome, reason, m = judge(claim, FOLDER, files)
    assert (value, outcome) == (0.38, "reproduced")
    assert reason == "Measured 0.38 s, inside what the claim allows (0.36 to 0.44 s)."
    assert m == pytest.approx(0.5)


def test_judge_says_a_missing_file_in_a_sentence():
    value, outcome, reason, m = judge(claim_of(), FOLDER, files_of())
    assert (value, outcome) == (None, "not applicable") and math.isnan(m)
    assert reason == f"The result file {FOLDER / 'metrics.csv'} is missing (not run yet?)."


def test_judge_a_premise_that_fails_first():
    claim = claim_of(applies_when=[{"where": {"Ts": 1.0}, "otherwise": "Ts is not 1 s."}])
    assert judge(claim, FOLDER, files_of(metrics=METRICS))[1:3] == (
        "not applicable", "Ts is not 1 s."
    )


def test_judge_refuses_a_run_the_experiment_does_not_have():
    claim = claim_of(measure={"select": {"column": "settling_time_s",
                                         "where": {"controller": "PID"}}})  # fmt: skip
    with pytest.raises(ClaimsError, match=r"claim 'c': no run matches .* in /nonexistent"):
        judge(claim, FOLDER, files_of(metrics=METRICS))


def test_judge_a_fallen_run_without_margin_and_counting_the_diverged():
    metrics = METRICS.assign(fell=[True, True, False], diverged=[True, False, False])
    claim = claim_of(measure={"select": {"column": "settling_time_s", "aggregate": "max"}})
    value, outcome, reason, m = judge(claim, FOLDER, files_of(metrics=metrics))
    assert value == 0.61 and outcome == "not reproduced" and math.isnan(m)
    assert reason == fallen_reason(3, 2, 1)
    ignoring = claim_of(fallen_runs="ignore",
                        measure={"select": {"column": "settling_time_s", "aggregate": "max"}})
    value, outcome, reason, m = judge(ignoring, FOLDER, files_of(metrics=metrics))
    assert outcome == "not reproduced" and m == pytest.approx(-(0.61 - 0.4 - 0.04) / 0.04)


def test_judge_a_fallen_pair_has_no_measured_value():
    metrics = METRICS.assign(fell=[False, True, False])
    traj = trajectories(r1=[1.0, 0.5], r2=[1.0, 0.25])
    files = files_of(metrics=metrics, trajectories=traj)
    value, outcome, reason, m = judge(pair_claim(), FOLDER, files)
    assert value is None and outcome == "not reproduced" and math.isnan(m)
    assert reason == fallen_reason(2, 1, 0)
    files = files_of(metrics=METRICS, trajectories=traj)
    value, outcome, reason, m = judge(pair_claim(), FOLDER, files)
    assert value == pytest.approx(0.25) and outcome == "not reproduced"
    assert m == pytest.approx((0.01 - 0.25) / 0.01)


def test_judge_says_a_settling_time_outside_the_run_in_samples():
    metrics = METRICS.assign(settling_time_s=[math.inf, 0.5, 0.6], n_samples=[800, 1200, "x"])
    claim = claim_of(measure={"select": {"column": "settling_time_s",
                                         "where": {"controller": "IOC"}}})  # fmt: skip
    _, outcome, reason, m = judge(claim, FOLDER, files_of(metrics=metrics))
    assert outcome == "not reproduced" and math.isnan(m)
    assert reason.startswith("Did not settle within its 1200 samples:")
    _, _, reason, _ = judge(claim, FOLDER, files_of(metrics=metrics.drop(columns="n_samples")))
    assert reason.startswith("Did not settle within the run:")


def test_judge_adds_the_chattering_and_horizon_notes_to_judged_rows_only():
    rows = CHATTER.assign(horizon_extended=[False, False, False])
    _, outcome, reason, _ = judge(chatter_claim(), FOLDER, files_of(metrics=rows))
    assert outcome == "not reproduced"
    assert reason == (
        "Measured 0.61 s, outside what the claim allows (0.36 to 0.44 s)."
        + chattering_note(chatter_claim(), rows)
    )
    fallen = rows.assign(fell=[True, False, False])
    _, _, reason, _ = judge(chatter_claim(), FOLDER, files_of(metrics=fallen))
    assert reason == fallen_reason(3, 1) + chattering_note(chatter_claim(), rows)
    premise = chatter_claim(applies_when=[{"where": {"Ts": 1.0}, "otherwise": "No."}])
    assert judge(premise, FOLDER, files_of(metrics=rows))[2] == "No."
    decided = HORIZON.assign(fell=[False, False, True])
    _, _, reason, _ = judge(decided_claim(), FOLDER, files_of(metrics=decided))
    assert reason.endswith(horizon_note(decided_claim(), HORIZON)) and "horizon" in reason


# ----------------------------------------------------------------------------- the table


def test_evaluate_claim_one_row_per_setup_and_experiment_and_a_row_for_none():
    claim = claim_of(source={"kind": "metrics", "figure": ["fig3"]},
                     setups=["reading", "as_printed", "reconstructed"])  # fmt: skip
    specs = [spec("fig3_a", figure="fig3"), spec("fig3_c", figure="fig3"),
             spec("fig3_b", setup="as_printed", figure="fig3")]  # fmt: skip
    root = FOLDER.parent
    files = ResultFiles({root / s / "metrics.csv": METRICS for s in ("fig3_a", "fig3_b")})
    rows = list(evaluate_claim(claim, specs, root, files))
    assert [(r["setup"], r["experiment"], r["verdict"]) for r in rows] == [
        ("reading", "fig3_a", "reproduced"),
        ("reading", "fig3_c", "not applicable"),
        ("as_printed", "fig3_b", "reproduced"),
        ("reconstructed", "", "not applicable"),
    ]
    assert rows[3]["reason"] == "No reconstructed experiment matches figure fig3."
    assert rows[0]["measured"] == 0.38 and rows[0]["published"] == "≈ 0.4 s ± 10%"
    anywhere = claim_of(setups=["reconstructed"])
    only = list(evaluate_claim(anywhere, specs, root, files))
    assert only[0]["reason"] == "No reconstructed experiment matches it."
    assert math.isnan(only[0]["margin"]) and only[0]["measured"] is None


def table_claim(column: str = "gain", name: str = "k1") -> Claim:
    return claim_of(
        source={"kind": "table", "analysis": "limits", "table": "gains"}, setups=["reading"],
        measure={"select": {"column": column, "where": {"name": name}}},
        compare={"op": "gt", "value": 1.0}, unit="",
    )  # fmt: skip


GAINS = pd.DataFrame({"name": ["k1", "k2"], "gain": [3.0, 0.5], "run_id": [0, 1]})
ANALYSES = [spec("ana", kind="analysis", setup=None, analysis="limits")]


def test_an_analysis_table_claim():
    root = FOLDER.parent
    files = ResultFiles({root / "ana" / "gains.csv": GAINS})
    (row,) = evaluate_claim(table_claim(), ANALYSES, root, files)
    assert (row["setup"], row["experiment"], row["measured"], row["verdict"]) == (
        "reading", "ana", 3.0, "reproduced"
    )
    assert row["margin"] == pytest.approx(2.0)
    (none,) = evaluate_claim(table_claim(), [], root, files)
    assert none["reason"] == "No experiment runs the analysis 'limits'."
    (missing,) = evaluate_claim(table_claim(), ANALYSES, root, ResultFiles())
    assert missing["verdict"] == "not applicable" and math.isnan(missing["margin"])
    gains = root / "ana" / "gains.csv"
    assert missing["reason"] == f"The result file {gains} is missing (not run yet?)."


def test_an_analysis_table_claim_refuses_a_misspelt_column_or_run(tmp_path):
    (tmp_path / "ana").mkdir()
    GAINS.to_csv(tmp_path / "ana" / "gains.csv", index=False)
    misspelt = table_claim(column="gian")
    with pytest.raises(ClaimsError, match=(
        r"^claim 'c': unknown column 'gian'; did you mean 'gain'\? in .*ana/gains\.csv$"
    )):  # fmt: skip
        list(evaluate_claim(misspelt, ANALYSES, tmp_path))
    unknown = table_claim(name="k9")
    with pytest.raises(ClaimsError, match=r"^claim 'c': no run matches .* in .*ana/gains\.csv;"):
        list(evaluate_claim(unknown, ANALYSES, tmp_path))


def test_summary_claims_with_one_key_and_with_keys_per_setup(tmp_path):
    (tmp_path / "ana").mkdir()
    (tmp_path / "ana" / "summary.json").write_text(json.dumps({"a": 0.5, "b": 2.0}))
    one = claim_of(source={"kind": "summary", "analysis": "limits", "key": "a"},
                   measure=None, setups=["as_printed"], compare={"op": "le", "value": 1.0})
    (row,) = evaluate_claim(one, ANALYSES, tmp_path)
    assert (row["setup"], row["experiment"], row["measured"], row["verdict"]) == (
        "as_printed", "ana", 0.5, "reproduced"
    )
    assert row["margin"] == pytest.approx(0.5)
    keyed = claim_of(source={"kind": "summary", "analysis": "limits", "keys": [
        {"setup": "reading", "key": "a", "label": "first"},
        {"setup": "reconstructed", "key": "b"},
        {"setup": "as_printed", "key": "gone", "label": "x"},
    ]}, measure=None, compare={"op": "le", "value": 1.0})  # fmt: skip
    rows = list(evaluate_claim(keyed, ANALYSES, tmp_path))
    assert [(r["setup"], r["experiment"], r["verdict"]) for r in rows] == [
        ("reading", "ana:first", "reproduced"),
        ("reconstructed", "ana", "not reproduced"),
        ("as_printed", "ana:x", "not applicable"),
    ]
    assert rows[1]["margin"] == pytest.approx(-1.0)
    assert rows[2]["reason"].startswith("Key 'gone' missing from ")
    assert math.isnan(rows[2]["margin"])


def test_discriminating_compares_the_applicable_verdicts_of_each_claim():
    df = pd.DataFrame({
        "claim_id": ["a", "a", "a", "b", "b", "c"],
        "verdict": ["reproduced", "not reproduced", "not applicable",
                    "reproduced", "not applicable", "not applicable"],
    })  # fmt: skip
    assert discriminating(df).tolist() == [True, True, True, False, False, False]


def test_evaluate_a_claims_file_in_order_with_robustness_marks(tmp_path):
    (tmp_path / "fig3_a").mkdir()
    METRICS.to_csv(tmp_path / "fig3_a" / "metrics.csv", index=False)
    claims = ClaimsFile(claims=[
        claim_of(id="second", setups=["reading"]),
        claim_of(id="first", setups=["reading"], compare={"op": "le", "value": 0.1}),
    ])  # fmt: skip
    specs = [spec("fig3_a"), spec("rob", kind="analysis", setup=None,
                                  analysis="verdict_robustness")]  # fmt: skip
    df = evaluate(claims, specs, tmp_path)
    assert list(df.columns) == COLUMNS
    assert df["claim_id"].tolist() == ["second", "first"]
    assert df["verdict"].tolist() == ["reproduced", "not reproduced"]
    assert df["discriminating"].tolist() == [False, False]
    assert df["robustness"].tolist() == ["", ""]  # no robustness analysis ran
    (tmp_path / "rob").mkdir()
    pd.DataFrame({
        "claim_id": ["second", "first", "second"], "setup": ["reading"] * 3,
        "experiment": ["fig3_a"] * 3, "perturbation": ["Ts halved", "Ts halved", "N doubled"],
        "verdict": ["not reproduced", "not reproduced", "reproduced"],
    }).to_csv(tmp_path / "rob" / "verdicts.csv", index=False)  # fmt: skip
    marked = evaluate(claims, specs, tmp_path)
    assert marked["robustness"].tolist() == ["fragile", "robust"]
    assert marked["flipped_by"].tolist() == ["Ts halved", ""]
    (tmp_path / "rob" / "verdicts.csv").write_text(  # read as text: "None" is a name here
        "claim_id,setup,experiment,perturbation,verdict\n"
        "second,reading,fig3_a,None,not reproduced\n"
        "first,reading,fig3_a,NA,not reproduced\n"
    )
    named = evaluate(claims, specs, tmp_path)
    assert named["flipped_by"].tolist() == ["None", ""]
    assert named["robustness"].tolist() == ["fragile", "robust"]
    empty = evaluate(ClaimsFile(claims=[claim_of(setups=["reading"])]), [], tmp_path)
    assert empty["verdict"].tolist() == ["not applicable"]


def test_check_writes_the_table_and_the_register_and_reads_back(tmp_path):
    exp, res = tmp_path / "experiments", tmp_path / "results"
    exp.mkdir()
    (res / "fig3_a").mkdir(parents=True)
    METRICS.to_csv(res / "fig3_a" / "metrics.csv", index=False)
    write_yaml(exp / "fig3_a.yaml", {"setup": "reading", "figure": {"kind": "fig3"}})
    write_yaml(exp / "claims.yaml", {"claims": [
        {"id": "c", "where": {"section": "s", "quote": "q"}, "statement": "It settles.",
         "source": {"kind": "metrics"}, "tolerance_note": "n", "unit": "s",
         "setups": ["reading", "as_printed"],
         "measure": {"select": {"column": "settling_time_s", "aggregate": "max"}},
         "compare": {"op": "le", "value": 1.0}},
    ]})  # fmt: skip
    df = check(res, exp)
    text = (res / "claims.csv").read_text()
    assert text == to_csv_text(df)
    assert text.splitlines()[1] == (
        'c,reading,fig3_a,≤ 1 s,0.61,reproduced,"Measured 0.61 s, inside what the claim allows '
        '(at most 1 s).",0.39,,,,False,False'
    )
    back = read_claims_csv(res / "claims.csv")
    assert back["measured"].tolist()[0] == 0.61 and pd.isna(back["measured"][1])
    assert back["margin"].tolist()[0] == pytest.approx(0.39) and math.isnan(back["margin"][1])
    write_golden(df, tmp_path / "golden.csv")
    assert (tmp_path / "golden.csv").read_text() == text
    assert not (res / "deviations_measured.csv").exists()  # no register, no table


def test_check_writes_the_registers_measured_values(tmp_path):
    exp, res = tmp_path / "experiments", tmp_path / "results"
    exp.mkdir()
    (res / "fig3_a").mkdir(parents=True)
    METRICS.to_csv(res / "fig3_a" / "metrics.csv", index=False)
    write_yaml(exp / "fig3_a.yaml", {"setup": "reading"})
    write_yaml(exp / "claims.yaml", {"claims": [
        {"id": "c", "where": {"section": "s", "quote": "q"}, "statement": "It settles.",
         "source": {"kind": "metrics"}, "tolerance_note": "n", "setups": ["reading"],
         "measure": {"select": {"column": "settling_time_s", "aggregate": "max"}},
         "compare": {"op": "le", "value": 1.0}},
    ]})  # fmt: skip
    write_yaml(exp / "deviations.yaml", {"deviations": [
        {"id": "d", "where": "w", "paper_says": "p", "other_says": "o", "effect": "e",
         "experiment": "fig3_a", "measured": [
             {"label": "IOC", "experiment": "fig3_a", "column": "settling_time_s",
              "where": {"controller": "IOC"}},
             {"label": "gone", "experiment": "fig3_x", "column": "settling_time_s"},
         ]},
    ]})  # fmt: skip
    check(res, exp)
    assert (res / "deviations_measured.csv").read_text().splitlines() == [
        "deviation_id,label,experiment,column,where,value",
        "d,IOC,fig3_a,settling_time_s,controller=IOC,0.38",
        "d,gone,fig3_x,settling_time_s,all rows,",
    ]


def test_read_claims_csv_refuses_a_table_without_its_base_columns(tmp_path):
    (tmp_path / "t.csv").write_text("claim_id,setup\nc,reading\n")
    with pytest.raises(ClaimsError, match=r"t\.csv: missing column\(s\) \['experiment'"):
        read_claims_csv(tmp_path / "t.csv")
    (tmp_path / "u.csv").write_text(
        "claim_id,setup,experiment,published,measured,verdict,reason\n"
        "c,reading,e,p,True,reproduced,r\nd,reading,e,p,False,reproduced,r\n"
    )
    back = read_claims_csv(tmp_path / "u.csv")
    assert list(back.columns) == COLUMNS
    assert back["measured"].tolist() == [True, False]
    assert back["robustness"].tolist() == ["", ""]


def test_judge_adds_no_note_to_a_row_without_a_measured_value():
    rows = CHATTER.assign(settling_time_s=[math.nan] * 3)
    value, outcome, reason, m = judge(chatter_claim(), FOLDER, files_of(metrics=rows))
    assert outcome == "not applicable" and math.isnan(m)
    assert reason == "There is no measured value: every selected value is missing."


def test_evaluate_reads_the_result_files_it_is_given():
    root = FOLDER.parent
    files = ResultFiles({root / "fig3_a" / "metrics.csv": METRICS})
    claims = ClaimsFile(claims=[claim_of(setups=["reading"])])
    df = evaluate(claims, [spec("fig3_a")], root, files)
    assert df["verdict"].tolist() == ["reproduced"] and df["measured"].tolist() == [0.38]


def test_check_reads_another_claims_file_when_asked(tmp_path):
    exp, res = tmp_path / "experiments", tmp_path / "results"
    exp.mkdir()
    (res / "fig3_a").mkdir(parents=True)
    METRICS.to_csv(res / "fig3_a" / "metrics.csv", index=False)
    write_yaml(exp / "fig3_a.yaml", {"setup": "reading"})
    claim = {"id": "other", "where": {"section": "s", "quote": "q"}, "statement": "It settles.",
             "source": {"kind": "metrics"}, "tolerance_note": "n", "setups": ["reading"],
             "measure": {"select": {"column": "settling_time_s", "aggregate": "min"}},
             "compare": {"op": "le", "value": 1.0}}  # fmt: skip
    write_yaml(tmp_path / "elsewhere.yaml", {"claims": [claim]})
    write_yaml(exp / "claims.yaml", {"claims": [{**claim, "id": "default"}]})
    assert check(res, exp, tmp_path / "elsewhere.yaml")["claim_id"].tolist() == ["other"]
    assert check(res, exp)["claim_id"].tolist() == ["default"]
    back = read_claims_csv(res / "claims.csv")
    assert back["robustness"].tolist() == [""] and back["flipped_by"].tolist() == [""]
