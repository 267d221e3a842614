"""What a verdict means: inclusive edges in whole samples, margins of the right size, no
margin or robustness mark where the verdict did not turn on a threshold, diverged runs said
to diverge, premises of the comparator claims, claims beyond the paper counted apart, and
claim constants and filters refused when claims.yaml is read (one line naming the field).

Each test was run once against the code before the change it guards and failed there.
"""

from __future__ import annotations

import ast
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rwp.claims import ClaimsError, load_claims
from rwp.claims.evaluate import ResultFiles, chattering_note, judge, margin, premise_failure
from rwp.claims.marks import robustness_columns
from rwp.claims.reduce import passes, reduce_measure
from rwp.claims.schema import Claim, Comparison, Measure
from rwp.claims.summary import claims_summary

REPO = Path(__file__).resolve().parents[1]
CLAIMS = load_claims(REPO / "experiments" / "claims.yaml")


def _claim(compare: dict, **over) -> Claim:
    data = {
        "id": "t",
        "where": {"section": "s", "quote": "q"},
        "statement": "The IOC settles in about 0.4 s.",
        "source": {"kind": "metrics"},
        "measure": {"select": {"column": "settling_time_s", "where": {"law": "ioc"},
                               "aggregate": "min"}},  # fmt: skip
        "compare": compare,
        "unit": "s",
        "tolerance_note": "n",
    }
    data.update(over)
    return Claim.model_validate(data)


# ---------------------------------------------------------------- edges in whole samples


def test_0360_s_passes_0p4_s_plus_minus_10_percent():
    """|0.36 - 0.4| is 0.040000000000000036 in floating point: the edge is inclusive."""
    c = Comparison(op="approx", value=0.4, rel=0.10)
    assert abs(0.36 - 0.4) > 0.1 * 0.4  # the float edge this guards against
    assert passes(np.array([0.360, 0.440, 0.400]), c).all()
    assert not passes(np.array([0.359, 0.441]), c).any()  # one sample outside
    claim = _claim({"op": "approx", "value": 0.4, "rel": 0.10})
    assert margin(claim, 0.36) == 0.0 and margin(claim, 0.44) == 0.0


def test_every_whole_sample_inside_an_edge_passes():
    """For Ts = 1 ms, every k Ts within 0.37 s +- 10 % passes and its neighbours outside
    fail, with the tolerance computed as the claims file gives it."""
    c = Comparison(op="approx", value=0.37, rel=0.10)
    k = np.arange(300, 450)
    t = k * 1e-3
    inside = (k >= 333) & (k <= 407)  # 0.333 to 0.407 s, both edges samples
    assert (passes(t, c) == inside).all()
    le = Comparison(op="le", value=0.36)
    assert passes(np.array([0.36, 360 * 1e-3]), le).all()
    assert not passes(np.array([0.361]), le).any()
    gt = Comparison(op="gt", value=0.0)  # strict without a tolerance
    assert not passes(np.array([0.0]), gt).any()


# ---------------------------------------------------------------- margins


def test_margin_of_an_approx_claim_has_the_right_size():
    claim = _claim({"op": "approx", "value": 0.4, "rel": 0.10})
    assert margin(claim, 0.38) == pytest.approx(0.5)  # (0.04 - 0.02) / 0.04
    assert margin(claim, 0.46) == pytest.approx(-0.5)
    assert margin(claim, 0.4) == pytest.approx(1.0)
    le = _claim({"op": "le", "value": 1.0, "abs": 0.5})
    assert margin(le, 1.0) == pytest.approx(1.0)  # (1 + 0.5 - 1) / 0.5
    ge = _claim({"op": "ge", "value": 0.5, "rel": 0.10})
    assert margin(ge, 0.4) == pytest.approx(-1.0)  # (0.4 - 0.45) / 0.05
    bare = _claim({"op": "le", "value": 2.0})
    assert margin(bare, 1.0) == pytest.approx(0.5)  # over |value| without tolerance


def _metrics(rows: list[dict]) -> pd.DataFrame:
    base = {"law": "ioc", "controller": "IOC", "fell": False, "diverged": False, "Ts": 1e-3,
            "u_bound": 10.0, "frac_at_bound": 0.0, "u_sign_changes_per_s": 0.0,
            "settling_time_s": 0.38, "n_samples": 1000}  # fmt: skip
    return pd.DataFrame([{**base, "run_id": i, **r} for i, r in enumerate(rows)])


def _judge(claim: Claim, metrics: pd.DataFrame):
    folder = Path("/nonexistent/exp")
    return judge(claim, folder, ResultFiles({folder / "metrics.csv": metrics}))


def test_a_fallen_bar_row_keeps_no_margin():
    """The smallest settling time is finite (one run settles), another run fell: the bar
    decides the verdict, so there is no margin to a threshold."""
    claim = _claim({"op": "approx", "value": 0.4, "rel": 0.10})
    metrics = _metrics([{"settling_time_s": 0.38}, {"settling_time_s": math.inf, "fell": True}])
    value, verdict, reason, m = _judge(claim, metrics)
    assert value == pytest.approx(0.38)
    assert verdict == "not reproduced" and "fell" in reason
    assert math.isnan(m)
    ok = _metrics([{"settling_time_s": 0.38}])
    assert _judge(claim, ok)[3] == pytest.approx(0.5)


def test_not_applicable_rows_get_no_robustness_mark():
    base = pd.DataFrame([
        {"claim_id": "a", "setup": "reading", "experiment": "e", "verdict": "not applicable"},
        {"claim_id": "b", "setup": "reading", "experiment": "e", "verdict": "reproduced"},
    ])  # fmt: skip
    perturbed = pd.DataFrame([
        {"claim_id": c, "setup": "reading", "experiment": "e", "perturbation": p,
         "family": fam, "verdict": "not reproduced"}
        for c in ("a", "b") for p, fam in (("band_halved", "arbitrary"), ("ts_tenth", "printed"))
    ])  # fmt: skip
    marks = robustness_columns(base, perturbed, ["band_halved", "ts_tenth"])
    assert marks.loc[0].tolist() == ["", "", ""]
    assert marks.loc[1].tolist() == ["fragile", "band_halved", "True"]


def test_printed_family_is_kept_apart_from_the_arbitrary_choices():
    base = pd.DataFrame([
        {"claim_id": "a", "setup": "reading", "experiment": "e", "verdict": "reproduced"},
    ])  # fmt: skip
    rows = [("band_halved", "arbitrary", "reproduced"), ("ts_halved", "printed", "reproduced"),
            ("ts_tenth", "printed", "not reproduced")]  # fmt: skip
    perturbed = pd.DataFrame([
        {"claim_id": "a", "setup": "reading", "experiment": "e", "perturbation": p,
         "family": fam, "verdict": v} for p, fam, v in rows
    ])  # fmt: skip
    marks = robustness_columns(base, perturbed, [r[0] for r in rows])
    assert marks.loc[0].tolist() == ["robust", "", "True"]
    calm = perturbed.assign(verdict="reproduced")
    assert robustness_columns(base, calm, [])["printed_ts_sensitive"].tolist() == ["False"]
    old = perturbed.drop(columns="family")  # a table without families: all arbitrary
    marks = robustness_columns(base, old, [r[0] for r in rows])
    assert marks.loc[0].tolist() == ["fragile", "ts_tenth", ""]


def test_committed_spec_puts_the_printed_parameters_in_their_own_family():
    from rwp.claims.robustness import RobustnessConfig
    from rwp.spec.load import load_spec

    cfg = RobustnessConfig.model_validate(
        load_spec(REPO / "experiments" / "verdict_robustness.yaml").config
    )
    printed = {p.name: p for p in cfg.perturbations if p.family == "printed"}
    assert {p.kind for p in printed.values()} == {"ts_scale"}  # printed parameters only
    readings = [p for p in cfg.perturbations if p.family == "reading"]
    assert {p.kind for p in readings} == {"scaling"}  # the 1/b swap is a reading
    assert sorted(p.factor for p in printed.values() if p.kind == "ts_scale") == [0.1, 0.5]
    arbitrary = [p for p in cfg.perturbations if p.family == "arbitrary"]
    assert arbitrary and all(p.kind not in ("ts_scale", "scaling") for p in arbitrary)


# ---------------------------------------------------------------- fallen, diverged, premises


def test_diverged_runs_are_said_to_diverge_not_to_fall_nor_to_chatter_as_a_relay():
    claim = CLAIMS.get("fig3_lyapunov_470ms")
    metrics = _metrics([
        {"law": "lyapunov", "controller": "Lyapunov", "fell": True, "diverged": True,
         "settling_time_s": math.inf, "u_sign_changes_per_s": 667.0, "u_bound": math.inf},
    ])  # fmt: skip
    _, verdict, reason, _ = _judge(claim, metrics)
    assert verdict == "not reproduced"
    assert "diverged" in reason and "fell" not in reason and "relay" not in reason
    assert chattering_note(claim, metrics) == ""
    bounded = metrics.assign(diverged=False, u_bound=10.0, frac_at_bound=1.0)
    assert "relay" in chattering_note(claim, bounded)


def test_ioc_faster_claims_need_comparators_that_regulate():
    comparators_diverge = _metrics([
        {"law": "ioc", "settling_time_s": 0.146},
        {"law": "lyapunov", "fell": True, "diverged": True, "settling_time_s": math.inf},
        {"law": "idapbc", "fell": True, "diverged": True, "settling_time_s": math.inf},
    ])  # fmt: skip
    regulate = comparators_diverge.assign(fell=False, diverged=False)
    for claim_id in ("fig3_ioc_faster", "fig3_ioc_110_samples_faster"):
        claim = CLAIMS.get(claim_id)
        failed = premise_failure(claim, comparators_diverge)
        assert failed is not None and "premise fails" in failed.lower()
        assert premise_failure(claim, regulate) is None
        assert _judge(claim, comparators_diverge)[1] == "not applicable"


def test_a_ratio_measure_divides_the_two_selections():
    frame = pd.DataFrame({"what": ["ioc", "possible"], "fraction": [3 / 315, 285 / 315]})
    measure = Measure.model_validate({
        "select": {"column": "fraction", "where": {"what": "ioc"}},
        "divide_by": {"column": "fraction", "where": {"what": "possible"}},
    })  # fmt: skip
    assert reduce_measure(frame, measure)["value"].iloc[0] == pytest.approx(3 / 285)
    zero = frame.assign(fraction=[0.1, 0.0])
    assert math.isnan(reduce_measure(zero, measure)["value"].iloc[0])


# ---------------------------------------------------------------- beyond the paper


def test_claims_beyond_the_paper_are_marked_and_counted_apart():
    beyond = [c.id for c in CLAIMS.claims if c.beyond_paper]
    assert beyond == ["printed_setup_upright_possible"]
    table = pd.DataFrame({
        "setup": ["as_printed", "as_printed", "reading"],
        "verdict": ["reproduced", "not reproduced", "reproduced"],
        "beyond_paper": [True, False, False],
    })  # fmt: skip
    text = claims_summary(table)
    assert "as_printed: 1 not reproduced\n" in text + "\n"
    assert "total: 1 not reproduced, 1 reproduced" in text
    assert "beyond the paper (counted apart): 1 reproduced" in text


def test_verdict_box_rows_measure_the_lemmas_themselves():
    keys = {c.id: c.source.key for c in CLAIMS.claims}
    assert keys["lemma3_gap_unsaturated"] == "lemma3_sum_beta_sq_over_V0_printed_unsat_qsym"
    assert keys["lemma2_unsaturated_symmetric_q"] == "lemma2_frac_dV_nonneg_printed_unsat_qsym"
    assert keys["lemma2_unsaturated_printed_q"] == "lemma2_frac_dV_nonneg_printed_unsat_printed"
    share = CLAIMS.get("stability_basin_share")
    assert share.source.analysis == "limits" and share.measure.divide_by is not None


# ---------------------------------------------------------------- validated on load

BAD = [
    ("compare: {op: approx, value: 0.4, rel: 0.10}", "compare: {op: approx, value: .nan, rel: 0.1}",
     "compare"),
    ("compare: {op: approx, value: 0.4, rel: 0.10}", "compare: {op: le, value: .inf}", "compare"),
    ("where: {law: ioc}, aggregate: min}", "where: {law: {in: []}}, aggregate: min}",
     "where.law.in"),
    ("where: {law: ioc}, aggregate: min}", "where: {law: [ioc]}, aggregate: min}", "where.law"),
    ("where: {law: ioc}, aggregate: min}", "where: {law: ioc, q21: {lt: .nan}}, aggregate: min}",
     "where.q21.lt"),
    ("where: {law: ioc}, aggregate: min}",
     "where: {law: ioc, x1_0_rad: {finite: 1}}, aggregate: min}", "where.x1_0_rad.finite"),
    ("where: {law: ioc}, aggregate: min}", "where: {law: {in: [ioc, {a: 1}]}}, aggregate: min}",
     "where.law.in"),
]  # fmt: skip


@pytest.mark.parametrize(("old", "new", "field"), BAD)
def test_bad_claim_constants_and_filters_are_one_line_naming_file_and_field(
    tmp_path, old, new, field
):
    text = (REPO / "experiments" / "claims.yaml").read_text(encoding="utf-8")
    assert old in text
    path = tmp_path / "claims.yaml"
    path.write_text(text.replace(old, new, 1), encoding="utf-8")
    with pytest.raises(ClaimsError) as info:
        load_claims(path)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "claims.0" in message
    assert field in message


# ---------------------------------------------------------------- no import circle


def _imports(path: Path, package: str) -> set[str]:
    """The rwp.claims modules a module imports, at the top or inside functions."""
    found = set()
    for node in ast.walk(ast.parse(path.read_text(encoding="utf-8"))):
        if isinstance(node, ast.ImportFrom) and node.module:
            names = [node.module] + [f"{node.module}.{a.name}" for a in node.names]
        elif isinstance(node, ast.Import):
            names = [a.name for a in node.names]
        else:
            continue
        found |= {n for n in names if n.startswith(package + ".") and n.count(".") == 2}
    return found


def test_claims_modules_import_no_circle():
    folder = REPO / "rwp" / "claims"
    graph = {
        f"rwp.claims.{p.stem}": _imports(p, "rwp.claims")
        for p in folder.glob("*.py")
        if p.stem != "__init__"
    }
    assert all("rwp.claims" not in deps for deps in graph.values())  # not the package itself
    state: dict[str, int] = {}

    def visit(node: str, path: list[str]) -> None:
        state[node] = 1
        for dep in graph.get(node, ()):
            if state.get(dep) == 1:
                raise AssertionError(" -> ".join([*path, node, dep]))
            if dep not in state:
                visit(dep, [*path, node])
        state[node] = 2

    for module in graph:
        if module not in state:
            visit(module, [])
    assert not _imports(folder / "types.py", "rwp.claims")  # the shared module imports none


def test_flipped_by_follows_the_declaration_order_and_counts_not_applicable():
    base = pd.DataFrame([
        {"claim_id": "a", "setup": "reading", "experiment": "e", "verdict": "reproduced"},
        {"claim_id": "a", "setup": "reading", "experiment": "f", "verdict": "reproduced"},
    ])  # fmt: skip
    flips = [("zeta", "not reproduced"), ("alpha", "not applicable"), ("mid", "reproduced")]
    perturbed = pd.DataFrame([
        {"claim_id": "a", "setup": "reading", "experiment": "e", "perturbation": p,
         "family": "arbitrary", "verdict": v} for p, v in flips
    ])  # fmt: skip
    marks = robustness_columns(base, perturbed, ["zeta", "mid", "alpha"])
    assert marks.loc[0].tolist() == ["fragile", "zeta;alpha", ""]
    assert marks.loc[1].tolist() == ["", "", ""]  # not assessed
    marks = robustness_columns(base, perturbed, ["alpha", "zeta"])
    assert marks.loc[0, "flipped_by"] == "alpha;zeta"
    assert marks.index.tolist() == base.index.tolist()


def test_summary_reads_beyond_paper_as_written_in_the_file():
    table = pd.DataFrame({
        "setup": ["as_printed", "reading", "reading"],
        "verdict": ["reproduced", "reproduced", "not applicable"],
        "beyond_paper": ["True", "False", "False"],
    })  # fmt: skip
    text = claims_summary(table)
    assert text.splitlines()[0] == "claims summary (verdicts per setup):"
    assert "  reading: 1 not applicable, 1 reproduced" in text.splitlines()
    assert "  total: 1 reproduced, 1 not applicable" in text.splitlines()
    assert text.splitlines()[-1] == "  beyond the paper (counted apart): 1 reproduced"
    plain = claims_summary(table.drop(columns="beyond_paper"))
    assert "beyond the paper" not in plain and "total: 2 reproduced, 1 not applicable" in plain
