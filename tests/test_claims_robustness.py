"""rwp.claims.robustness: verdicts re-evaluated under declared perturbations."""

from __future__ import annotations

import shutil
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from rwp.claims import check
from rwp.claims.robustness import (
    Perturbation,
    RobustnessConfig,
    perturbed_verdicts,
    robustness_columns,
)
from rwp.metrics import Band, summarise
from rwp.runs.runner import run_specs
from tests.numpy_sim import simulate

REPO = Path(__file__).resolve().parents[1]
IOC = {"q21": 32e6, "q22": 1.2e6}


def test_robustness_columns():
    base = pd.DataFrame({
        "claim_id": ["a", "a", "b"], "setup": ["reading"] * 3, "experiment": ["e1", "e2", "e1"],
        "verdict": ["reproduced", "not reproduced", "not applicable"],
    })  # fmt: skip
    perturbed = pd.DataFrame({
        "claim_id": ["a"] * 4, "setup": ["reading"] * 4, "experiment": ["e1", "e1", "e2", "e2"],
        "perturbation": ["p2", "p1", "p1", "p2"],
        "verdict": ["not applicable", "not reproduced", "not reproduced", "not reproduced"],
    })  # fmt: skip
    out = robustness_columns(base, perturbed, ["p1", "p2"])
    assert out["robustness"].tolist() == ["fragile", "robust", ""]
    assert out["flipped_by"].tolist() == ["p1;p2", "", ""]


@pytest.mark.parametrize(
    "bad",
    [
        {"name": "x", "kind": "band_scale", "description": "d"},  # factor missing
        {"name": "x", "kind": "reference", "description": "d", "factor": 2.0},
        {"name": "x", "kind": "band_kind", "description": "d", "values": {"relative": 0.02}},
        {"name": "X", "kind": "reference", "description": "d"},
        {"name": "x", "kind": "reference", "description": "d", "extra": 1},
    ],
)
def test_perturbation_validation(bad):
    with pytest.raises(ValidationError):
        Perturbation.model_validate(bad)


@pytest.fixture(scope="module")
def fig3_ref8(tmp_path_factory):
    """The committed fig3_x0_ref8 spec and claims, run into a temporary folder."""
    root = tmp_path_factory.mktemp("robust")
    exp, out = root / "experiments", root / "results"
    exp.mkdir()
    for name in ("fig3_x0_ref8.yaml", "fig3_as_printed.yaml", "claims.yaml"):  # and its base
        shutil.copy(REPO / "experiments" / name, exp / name)
    run_specs([exp / "fig3_x0_ref8.yaml"], out)
    return exp, out


def _cfg(*perturbations: dict) -> RobustnessConfig:
    return RobustnessConfig.model_validate(
        {"experiments": ["fig3_*"], "perturbations": list(perturbations)}
    )


def _value(table: pd.DataFrame, claim: str, perturbation: str) -> float:
    sel = table[(table.claim_id == claim) & (table.perturbation == perturbation)]
    assert len(sel) == 1
    return float(sel.measured.iloc[0])


def test_identity_perturbations_reproduce_the_check(fig3_ref8):
    """A band scaled by 1 and N scaled by 1 change nothing: every verdict and measured value
    equals ``rwp check``'s, so the perturbed path evaluates exactly as the check does."""
    exp, out = fig3_ref8
    cfg = _cfg(
        {"name": "same_band", "kind": "band_scale", "factor": 1.0, "description": "d"},
        {"name": "same_n", "kind": "n_scale", "factor": 1.0, "description": "d"},
    )
    table = perturbed_verdicts(cfg, exp, out)
    base = check(out, exp)
    base = base[base.experiment == "fig3_x0_ref8"].set_index("claim_id")
    for name in ("same_band", "same_n"):
        got = table[table.perturbation == name].set_index("claim_id")
        assert sorted(got.index) == sorted(base.index)
        for claim_id, row in got.iterrows():
            assert row.verdict == base.loc[claim_id, "verdict"], (name, claim_id)
            a, b = row.measured, base.loc[claim_id, "measured"]
            if isinstance(b, float) and np.isfinite(b):
                assert float(a) == pytest.approx(b, rel=1e-9, abs=1e-12), (name, claim_id)


def test_perturbed_values_match_independent_simulations(fig3_ref8):
    exp, out = fig3_ref8
    cfg = _cfg(
        {"name": "band_halved", "kind": "band_scale", "factor": 0.5, "description": "d"},
        {"name": "ts_halved", "kind": "ts_scale", "factor": 0.5, "description": "d"},
        {"name": "abs_band", "kind": "band_kind", "values": {"relative": 0.02, "absolute": 0.01},
         "description": "d"},
        {"name": "continuous_reference", "kind": "reference", "description": "d"},
        {"name": "angle_up", "kind": "x1_0_shift", "shift_deg": 0.5, "description": "d"},
        {"name": "only_elsewhere", "kind": "n_scale", "factor": 2.0, "description": "d",
         "experiments": ["fig2_*"]},
    )  # fmt: skip
    table = perturbed_verdicts(cfg, exp, out)
    x0 = [[0.12, 0.0]]
    euler = simulate("ioc", x0, 1000, params=IOC, u_bound=10.0)
    want = summarise(euler, Band("relative", 0.01))["settling_time_s"][0]
    assert _value(table, "fig3_ioc_370ms", "band_halved") == pytest.approx(want)
    want = summarise(euler, Band("absolute", 0.01))["settling_time_s"][0]
    assert _value(table, "fig3_ioc_370ms", "abs_band") == pytest.approx(want)
    fine = simulate("ioc", x0, 2000, params=IOC, plant={"Ts": 5e-4}, u_bound=10.0)
    want = summarise(fine)["settling_time_s"][0]
    assert _value(table, "fig3_ioc_370ms", "ts_halved") == pytest.approx(want)
    assert want != pytest.approx(summarise(euler)["settling_time_s"][0])  # it did change
    shifted = simulate("ioc", [[np.radians(np.degrees(0.12) + 0.5), 0.0]], 1000, params=IOC,
                       u_bound=10.0)  # fmt: skip
    want = summarise(shifted)["settling_time_s"][0]
    assert _value(table, "fig3_ioc_370ms", "angle_up") == pytest.approx(want)
    assert "only_elsewhere" not in set(table.perturbation)  # limited to other experiments
    metrics = pd.read_csv(out / "fig3_x0_ref8" / "metrics.csv").set_index("law")
    want = metrics.loc["ioc", "ref_settling_time_s"]
    assert _value(table, "fig3_ioc_370ms", "continuous_reference") == pytest.approx(want)


def test_check_marks_fragile_rows_from_the_table(fig3_ref8, tmp_path):
    """``rwp check`` reads the analysis table into robustness and flipped_by."""
    exp, out = fig3_ref8
    shutil.copytree(exp, tmp_path / "experiments")
    shutil.copytree(out, tmp_path / "results")
    exp, out = tmp_path / "experiments", tmp_path / "results"
    (exp / "verdict_robustness.yaml").write_text(
        "kind: analysis\nanalysis: verdict_robustness\ntitle: t\ndepends_on: [fig3_x0_ref8]\n"
        "config:\n  experiments: ['fig3_*']\n  perturbations:\n"
        "    - {name: band_doubled, kind: band_scale, factor: 2.0, description: d}\n"
    )
    run_specs([exp / "verdict_robustness.yaml"], out)
    df = check(out, exp)
    table = pd.read_csv(out / "verdict_robustness" / "verdicts.csv", keep_default_na=False)
    for row in df[df.experiment == "fig3_x0_ref8"].itertuples():
        other = table[(table.claim_id == row.claim_id)].verdict.tolist()
        if row.verdict == "not applicable":
            assert row.robustness == ""
        elif other and other[0] != row.verdict:
            assert row.robustness == "fragile" and row.flipped_by == "band_doubled"
        else:
            assert row.robustness == "robust" and row.flipped_by == ""
    assert set(df.robustness[df.experiment == "fig3_x0_ref8"]) >= {"robust"}
