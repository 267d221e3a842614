"""rwp.analyses.theory_checks on a small grid and short runs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from rwp.analyses import AnalysisContext, get
from rwp.analyses.theory_checks import TheoryConfig

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def out():
    cfg = TheoryConfig.model_validate(
        {
            "setups": [
                {"name": "sat", "x1_0": 0.12, "unit": "rad", "u_bound": 10.0, "n_samples": 400},
                {"name": "unsat", "x1_0": 0.12, "unit": "rad", "u_bound": None, "n_samples": 400},
            ],
            "grid": {"n": 61, "n_radii": 5, "n_angles": 180},
            "lemma3": {
                "n_samples": 800,
                "kappa": {"start": 0.5, "stop": 1.0, "step": 0.25},
                "q11": {"n": 5},
            },
        }
    )
    return get("theory_checks").run(cfg, AnalysisContext(ROOT / "results", Path("t.yaml")))


def test_summary_is_strict_json_with_documented_keys(out):
    text = json.dumps(out.summary, allow_nan=False)
    s = json.loads(text)
    for key in [
        "q_printed_symmetric",
        "q_printed_sym_min_eig",
        "q_sym_equivalent",
        "ineq12_violation_fraction_printed",
        "ineq12_violation_reaches_origin_qsym",
        "lemma2_frac_dV_nonneg_unsat_qsym",
        "lemma3_cost_over_V0_sat_printed",
        "final_wheel_speed_sat",
    ]:
        assert key in s, key
    assert set(out.tables) == {
        "q_matrices", "lemma_checks", "ineq12_grid", "ineq12_rings", "cost_decomposition",
        "kappa_curve", "kappa_minimum", "q11_dependence", "q11_interval", "lemma2_law",
    }  # fmt: skip


def test_printed_q_fails_and_symmetric_equivalent_holds(out):
    s = out.summary
    assert s["q_printed_symmetric"] is False and s["q_printed_sym_min_eig"] < 0
    assert s["q_sym_positive_definite"] and s["q_sym_q11"] > s["q_sym_q11_pd_bound"]
    assert s["same_law_max_abs_du"] == 0.0
    assert s["ineq12_violation_reaches_origin_printed"] is True
    assert s["ineq12_violation_fraction_printed"] > 0
    assert s["ineq12_violation_fraction_qsym"] == 0.0
    assert s["lemma2_frac_dV_nonneg_unsat_qsym"] == 0.0


def test_lemma_rows_are_consistent(out):
    t = out.tables["lemma_checks"].set_index(["setup", "Q"])
    assert len(t) == 4
    np.testing.assert_allclose(t["cost"], t["sum_l"] + t["sum_beta_sq"], rtol=1e-12)
    np.testing.assert_allclose(t["cost_over_V0"], t["cost"] / t["V0"], rtol=1e-12)
    # unsaturated: the applied input is beta, so sum l = V0 - V(x_N) ~ V0 once settled
    row = t.loc[("unsat", "qsym")]
    assert row["sum_l"] == pytest.approx(row["V0"], rel=1e-6)
    # the wheel speed integrates c u: same in both Q rows of a setup, non-zero at the end
    assert (
        t.loc[("sat", "printed"), "final_wheel_speed"]
        == t.loc[("sat", "qsym"), "final_wheel_speed"]
    )
    assert abs(t.loc[("sat", "printed"), "final_wheel_speed"]) > 1.0


def test_config_refuses_unknown_keys_and_duplicates():
    base = {"setups": [{"name": "a", "x1_0": 0.1, "unit": "rad"}]}
    with pytest.raises(ValidationError):
        TheoryConfig.model_validate({**base, "extra": 1})
    with pytest.raises(ValidationError, match="unique"):
        TheoryConfig.model_validate({"setups": base["setups"] * 2})


def test_spec_file_validates():
    spec = yaml.safe_load((ROOT / "experiments" / "theory.yaml").read_text())
    cfg = get("theory_checks").config_model.model_validate(spec["config"])
    assert [s.name for s in cfg.setups][0] == "printed"
