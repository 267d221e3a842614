"""rwp check (rwp.claims.evaluate): verdicts on results written in the runner's layout.

Results are built here from rwp.simulate + rwp.metrics.summarise (the runner's inputs) and
from hand-made rows, so every expected verdict follows from an independent computation.
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from rwp.claims import COLUMNS, ClaimsError, check, golden_differences, read_claims_csv
from rwp.claims.evaluate import load_claims, margin, write_golden
from rwp.claims.reduce import passes
from rwp.claims.schema import Claim
from rwp.metrics import Band, summarise
from tests.numpy_sim import simulate

REPO = Path(__file__).resolve().parents[1]


def write_spec(exp: Path, stem: str, **fields) -> None:
    exp.mkdir(parents=True, exist_ok=True)
    (exp / f"{stem}.yaml").write_text(yaml.safe_dump(fields))


def write_sim(res: Path, stem: str, runs: list[tuple], x1_0_deg: float, u_bound: float) -> None:
    """metrics.csv and trajectories.csv of runs ``(label, law, params, options)``."""
    rows, trajs = [], []
    for run_id, (label, law, params, options) in enumerate(runs):
        tr = simulate(law, [[np.radians(x1_0_deg), 0.0]], 1000, params=params, options=options,
                      u_bound=u_bound)  # fmt: skip
        row = {"run_id": run_id, "controller": label, "law": law,
               "q21": params.get("q21", np.nan), "u_bound": u_bound, "Ts": 1e-3}  # fmt: skip
        row.update({k: v[0] for k, v in summarise(tr, Band(), Band()).items()})
        rows.append(row)
        trajs.append(pd.DataFrame({"run_id": run_id, "k": np.arange(1000), "x1": tr.x1[0]}))
    folder = res / stem
    folder.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(folder / "metrics.csv", index=False, float_format="%.10g")
    pd.concat(trajs).to_csv(folder / "trajectories.csv", index=False, float_format="%.10g")


FIG3 = [
    ("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {}),
    ("Lyapunov", "lyapunov", {}, {"scaling": "ref8"}),
    ("IDA-PBC", "idapbc", {}, {"scaling": "ref8"}),
]


@pytest.fixture(scope="module")
def fig3_results(tmp_path_factory):
    """fig3 at ref. [8]'s 0.12 rad (settles) and at the printed 76 deg (falls), |u| <= 10."""
    root = tmp_path_factory.mktemp("fig3")
    exp, res = root / "experiments", root / "results"
    (exp).mkdir()
    (exp / "claims.yaml").write_text((REPO / "experiments" / "claims.yaml").read_text())
    write_spec(exp, "fig3_as_printed", setup="as_printed", figure={"kind": "fig3"})
    write_sim(res, "fig3_as_printed", FIG3, 76.0, 10.0)
    write_spec(exp, "fig3_x0_ref8", setup="reading", figure={"kind": "fig3"})
    write_sim(res, "fig3_x0_ref8", FIG3, np.degrees(0.12), 10.0)
    write_spec(exp, "fig3_missing", setup="reconstructed", figure={"kind": "fig3"})
    return exp, res, check(res, exp)


def row(df: pd.DataFrame, claim: str, experiment: str) -> pd.Series:
    sel = df[(df.claim_id == claim) & (df.experiment == experiment)]
    assert len(sel) == 1, (claim, experiment, sel)
    return sel.iloc[0]


def test_columns_and_file_written(fig3_results):
    exp, res, df = fig3_results
    assert list(df.columns) == COLUMNS
    assert set(df.verdict) <= {"reproduced", "not reproduced", "not applicable"}
    on_disk = read_claims_csv(res / "claims.csv")
    assert golden_differences(df, on_disk) == []
    assert not list(res.glob(".claims.csv.*"))  # no temporary file left


def test_settling_claim_matches_independent_metric(fig3_results):
    _, _, df = fig3_results
    tr = simulate("ioc", [[0.12, 0.0]], 1000, params={"q21": 32e6, "q22": 1.2e6}, u_bound=10.0)
    # settling time computed directly: last sample outside 2 % of |x1(0)|, plus one
    outside = np.flatnonzero(np.abs(tr.x1[0]) > 0.02 * 0.12)
    expected = (outside[-1] + 1) * 1e-3
    r = row(df, "fig3_ioc_370ms", "fig3_x0_ref8")
    assert r.measured == pytest.approx(expected)
    inside = abs(expected - 0.37) <= 0.037
    assert r.verdict == ("reproduced" if inside else "not reproduced")


def test_fallen_bar_is_a_recorded_outcome(fig3_results):
    _, _, df = fig3_results
    r = row(df, "fig3_ioc_370ms", "fig3_as_printed")
    assert r.verdict == "not reproduced"
    assert "the bar fell" in r.reason.lower()
    assert r.margin != r.margin  # NaN: the verdict did not turn on the threshold
    assert r.measured == np.inf


def test_difference_and_pair_measures(fig3_results):
    _, res, df = fig3_results
    m = pd.read_csv(res / "fig3_x0_ref8" / "metrics.csv").set_index("law")
    expected = min(m.loc["lyapunov", "settling_time_s"], m.loc["idapbc", "settling_time_s"])
    expected -= m.loc["ioc", "settling_time_s"]
    assert row(df, "fig3_ioc_faster", "fig3_x0_ref8").measured == pytest.approx(expected)
    t = pd.read_csv(res / "fig3_x0_ref8" / "trajectories.csv")
    x1 = {rid: g.sort_values("k").x1.to_numpy() for rid, g in t.groupby("run_id")}
    overlap = np.max(np.abs(x1[1] - x1[2])) / 0.12
    r = row(df, "fig3_comparators_overlap", "fig3_x0_ref8")
    assert r.measured == pytest.approx(overlap, rel=1e-6)
    assert r.verdict == ("reproduced" if overlap <= 0.01 else "not reproduced")


def test_missing_results_not_applicable(fig3_results):
    _, _, df = fig3_results
    r = row(df, "fig3_ioc_370ms", "fig3_missing")
    assert r.verdict == "not applicable"
    assert "metrics.csv is missing" in r.reason
    theory = df[df.claim_id == "q_printed_symmetric"].iloc[0]
    assert theory.verdict == "not applicable" and "theory_checks" in theory.reason
    fig2 = df[df.claim_id == "fig2_fastest_settling"]
    assert set(fig2.verdict) == {"not applicable"}


def _analysis_case(tmp_path: Path, summary: dict, claim: dict) -> pd.DataFrame:
    exp, res = tmp_path / "experiments", tmp_path / "results"
    write_spec(exp, "theory", kind="analysis", analysis="theory_checks", title="t")
    (res / "theory").mkdir(parents=True)
    (res / "theory" / "summary.json").write_text(json.dumps(summary))
    (exp / "claims.yaml").write_text(yaml.safe_dump({"claims": [claim]}))
    return check(res, exp)


def _claim(**over) -> dict:
    base = {
        "id": "c", "where": {"section": "s", "quote": "q"}, "statement": "st",
        "source": {"kind": "summary", "analysis": "theory_checks", "key": "k"},
        "compare": {"op": "eq", "value": True}, "tolerance_note": "n",
        "setups": ["as_printed"],
    }  # fmt: skip
    base.update(over)
    return base


@pytest.mark.parametrize(
    ("value", "compare", "verdict"),
    [
        (True, {"op": "eq", "value": True}, "reproduced"),
        (False, {"op": "eq", "value": True}, "not reproduced"),
        (0.95, {"op": "approx", "value": 1.0, "rel": 0.1}, "reproduced"),
        (0.85, {"op": "approx", "value": 1.0, "rel": 0.1}, "not reproduced"),
        (-1.0, {"op": "gt", "value": 0.0}, "not reproduced"),
        (0.46, {"op": "ge", "value": 0.5, "rel": 0.1}, "reproduced"),
    ],
)
def test_summary_comparisons(tmp_path, value, compare, verdict):
    df = _analysis_case(tmp_path, {"k": value}, _claim(compare=compare))
    assert df.verdict.tolist() == [verdict]


def test_summary_key_missing_and_keys_per_setup(tmp_path):
    claim = _claim(
        source={"kind": "summary", "analysis": "theory_checks",
                "keys": [{"setup": "as_printed", "key": "a", "label": "p"},
                         {"setup": "reading", "key": "b", "label": "r"}]},
        setups=["as_printed", "reading"], compare={"op": "eq", "value": 0.0},
    )  # fmt: skip
    df = _analysis_case(tmp_path, {"a": 0.0}, claim)
    assert df.experiment.tolist() == ["theory:p", "theory:r"]
    assert df.verdict.tolist() == ["reproduced", "not applicable"]
    assert "'b' missing" in df.reason.iloc[1]


def test_bad_claims_file_one_line(tmp_path):
    path = tmp_path / "claims.yaml"
    path.write_text(yaml.safe_dump({"claims": [_claim(unknown=1)]}))
    with pytest.raises(ClaimsError) as err:
        load_claims(path)
    assert "claims.0.unknown" in str(err.value) and "\n" not in str(err.value)
    path.write_text("claims: [\n")
    with pytest.raises(ClaimsError, match="invalid YAML"):
        load_claims(path)


def test_committed_claims_file_is_valid():
    claims = load_claims(REPO / "experiments" / "claims.yaml")
    ids = {c.id for c in claims.claims}
    for needed in (
        "fig2_fastest_settling",
        "fig3_ioc_370ms",
        "fig3_ioc_360ms_conclusion",
        "fig3_ioc_110_samples_faster",
        "q_printed_symmetric",
        "wheel_speed_to_zero",
    ):
        assert needed in ids
    assert all(c.tolerance_note for c in claims.claims)


def test_golden_roundtrip_and_differences(tmp_path, fig3_results):
    _, _, df = fig3_results
    path = tmp_path / "golden.csv"
    write_golden(df, path)
    golden = read_claims_csv(path)
    assert golden_differences(df, golden) == []
    changed = df.copy()
    i = changed.index[changed.verdict == "reproduced"][0]
    changed.loc[i, "verdict"] = "not reproduced"
    diffs = golden_differences(changed, golden)
    assert len(diffs) == 1 and "verdict" in diffs[0]
    shifted = df.copy()
    j = next(k for k in df.index if isinstance(df.loc[k, "measured"], float)
             and np.isfinite(df.loc[k, "measured"]) and df.loc[k, "measured"] != 0)  # fmt: skip
    shifted.loc[j, "measured"] = df.loc[j, "measured"] * 1.01
    assert any("measured" in d for d in golden_differences(shifted, golden))


def test_lqr_baseline_leaves_every_claim_unchanged(tmp_path):
    """An extra LQR run (the baseline of the Fig. 3 specs) changes no row of the claims table.

    Every claim selects the paper's laws explicitly; the wheel-speed claim is the one whose
    value the LQR run would move (its final wheel speed is a larger fraction of its peak).
    """
    lqr = ("LQR", "lqr", {}, {})
    tables = []
    for name, runs in (("paper", FIG3), ("with_lqr", [*FIG3, lqr])):
        exp, res = tmp_path / name / "experiments", tmp_path / name / "results"
        exp.mkdir(parents=True)
        (exp / "claims.yaml").write_text((REPO / "experiments" / "claims.yaml").read_text())
        write_spec(exp, "fig3_x0_ref8", setup="reading", figure={"kind": "fig3"})
        write_sim(res, "fig3_x0_ref8", runs, np.degrees(0.12), 10.0)
        tables.append(check(res, exp))
    pd.testing.assert_frame_equal(tables[0], tables[1])
    m = pd.read_csv(tmp_path / "with_lqr" / "results" / "fig3_x0_ref8" / "metrics.csv")
    ratio = (m.final_wheel_speed.abs() / m.peak_abs_wheel_speed).set_axis(m.law)
    assert m.set_index("law").loc["lqr", "settled"]
    assert ratio["lqr"] > ratio.drop("lqr").max()


# ----------------------------------------------------------------------------- semantics


def _fig2_case(tmp_path: Path, u_bound: float, claim_id: str) -> pd.DataFrame:
    exp, res = tmp_path / "experiments", tmp_path / "results"
    exp.mkdir(parents=True)
    whole = yaml.safe_load((REPO / "experiments" / "claims.yaml").read_text())
    whole["claims"] = [c for c in whole["claims"] if c["id"] == claim_id]
    (exp / "claims.yaml").write_text(yaml.safe_dump(whole))
    write_spec(exp, "fig2_x", setup="reading", figure={"kind": "fig2"})
    runs = [("IOC", "ioc", {"q21": q, "q22": 1.2e6}, {}) for q in (10e6, 32e6)]
    write_sim(res, "fig2_x", runs, np.degrees(0.12), u_bound)
    return check(res, exp)


def test_premise_that_fails_gives_not_applicable_with_its_sentence(tmp_path):
    """'u reaches its bound' where u has no bound is not applicable, not 'not reproduced'."""
    df = _fig2_case(tmp_path / "none", np.inf, "fig2_u_saturates")
    r = df[df.experiment == "fig2_x"].iloc[0]
    assert r.verdict == "not applicable"
    assert "no bound" in r.reason and r.reason.endswith(".")
    bounded = _fig2_case(tmp_path / "ten", 10.0, "fig2_u_saturates")
    assert bounded[bounded.experiment == "fig2_x"].verdict.tolist() == ["reproduced"]


def test_reasons_are_sentences(fig3_results):
    _, _, df = fig3_results
    for reason in df.reason:
        assert reason[:1].isupper() and reason.endswith("."), reason
        assert " = True" not in reason and " = False" not in reason, reason


def test_discriminating_marks_claims_with_one_verdict(fig3_results):
    _, _, df = fig3_results
    for claim_id, group in df.groupby("claim_id"):
        verdicts = set(group.verdict) - {"not applicable"}
        assert set(group.discriminating) == {len(verdicts) > 1}, claim_id


@settings(max_examples=400, deadline=None)
@given(
    op=st.sampled_from(["approx", "le", "lt", "ge", "gt"]),
    value=st.floats(-5, 5, allow_nan=False),
    tol_abs=st.floats(0, 2, allow_nan=False),
    tol_rel=st.floats(0, 0.5, allow_nan=False),
    measured=st.floats(-20, 20, allow_nan=False),
)
def test_margin_sign_agrees_with_the_verdict(op, value, tol_abs, tol_rel, measured):
    """Positive margin: the comparison passes; negative: it fails (the documented sign)."""
    if op == "approx" and tol_abs == 0 and tol_rel == 0:
        tol_abs = 0.1
    claim = Claim.model_validate({
        "id": "c", "where": {"section": "s", "quote": "q"}, "statement": "s",
        "source": {"kind": "metrics"}, "tolerance_note": "n",
        "measure": {"select": {"column": "settling_time_s"}},
        "compare": {"op": op, "value": value, "abs": tol_abs, "rel": tol_rel},
    })  # fmt: skip
    m = margin(claim, measured)
    ok = bool(passes(np.array([measured]), claim.compare)[0])
    if m != m:  # not defined: no tolerance and a zero threshold
        assert claim.compare.tolerance == 0 and value == 0
        return
    if m > 1e-12:
        assert ok
    elif m < -1e-12:
        assert not ok


def test_chattering_comparators_are_named_in_the_reason(tmp_path):
    """With the printed 1/(Ts b) scaling at 0.12 rad the comparators are relays: the reason of
    the 470 ms and overlap claims says so, with the measured switching rate."""
    exp, res = tmp_path / "experiments", tmp_path / "results"
    exp.mkdir()
    (exp / "claims.yaml").write_text((REPO / "experiments" / "claims.yaml").read_text())
    write_spec(exp, "fig3_p", setup="reading", figure={"kind": "fig3"})
    printed = [
        ("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {}),
        ("Lyapunov", "lyapunov", {}, {"scaling": "printed"}),
        ("IDA-PBC", "idapbc", {}, {"scaling": "printed"}),
    ]
    write_sim(res, "fig3_p", printed, np.degrees(0.12), 10.0)
    df = check(res, exp)
    rate = pd.read_csv(res / "fig3_p" / "metrics.csv").set_index("law").u_sign_changes_per_s
    assert rate["lyapunov"] >= 100 and rate["ioc"] < 100  # relay vs smooth (0.1 per sample)
    for claim in ("fig3_lyapunov_470ms", "fig3_comparators_overlap"):
        reason = row(df, claim, "fig3_p").reason
        assert "Lyapunov chatters" in reason and f"{rate['lyapunov']:.0f} sign changes" in reason
    assert "chatters" not in row(df, "fig3_ioc_370ms", "fig3_p").reason  # not asked there


def test_discovered_specs_leave_out_the_data_files_and_the_replication_manifest():
    from rwp.claims.evaluate import discover_specs

    experiments = Path(__file__).resolve().parents[1] / "experiments"
    stems = {s.stem for s in discover_specs(experiments)}
    assert not stems & {"claims", "deviations", "replication"}
    assert {"appendix", "fig3_as_printed", "verdict_robustness"} <= stems


def test_fallen_comparators_have_no_measured_overlap(fig3_results):
    """At 76 deg and |u| <= 10 both comparators fall: their curves are not 'overlapping'
    (0 would pass '<= 0.01'); the measured field is empty, the verdict is the bar's."""
    _, res, df = fig3_results
    r = row(df, "fig3_comparators_overlap", "fig3_as_printed")
    assert r.verdict == "not reproduced" and "fell" in r.reason
    assert r.measured is None or r.measured != r.measured
    assert r.margin != r.margin
    text = (res / "claims.csv").read_text().splitlines()
    line = next(x for x in text if x.startswith("fig3_comparators_overlap,as_printed,"))
    assert ",,not reproduced," in line  # empty measured field in the file
