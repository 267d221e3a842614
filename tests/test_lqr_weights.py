"""LQR weights by Bryson's rule (rwp.analyses.lqr_weights)."""

from __future__ import annotations

import numpy as np
import pytest
import yaml
from pydantic import ValidationError
from test_roa import ROOT

from rwp.analyses.lqr_weights import BrysonWeights, check_lqr_weights, lqr_summary
from rwp.analyses.roa import RoaConfig
from rwp.analyses.robustness import RobustnessConfig
from rwp.controllers.lqr import lqr_gain
from rwp.spec.schema import ControllerSpec


def test_committed_weights_are_brysons_rule():
    w = BrysonWeights(x1_max_rad=0.1, x2_max_rad_s=1.0, u_max=10.0).weights()
    # 1/x1_max^2, 1/x2_max^2, 1/u_max^2, scaled by u_max^2 so that r = 1
    assert w == pytest.approx({"q1": 1e4, "q2": 1e2, "r": 1.0})
    for name in ("roa", "robustness"):
        spec = yaml.safe_load((ROOT / "experiments" / f"{name}.yaml").read_text())
        lqr = [c for c in spec["config"]["controllers"] if c["law"] == "lqr"]
        assert lqr and all(c["params"] == {"q1": 1e4, "q2": 1e2, "r": 1.0} for c in lqr)
        assert spec["config"]["lqr_weights"] == {"x1_max_rad": 0.1, "x2_max_rad_s": 1.0,
                                                 "u_max": 10.0}  # fmt: skip


def test_scaling_all_weights_leaves_the_gain_unchanged():
    """Why r = 1 is no loss: Bryson's unscaled weights give the same LQR gain."""
    raw = lqr_gain(78.4, 1.08, 1e-3, 1 / 0.1**2, 1 / 1.0**2, 1 / 10.0**2)
    scaled = lqr_gain(78.4, 1.08, 1e-3, 1e4, 1e2, 1.0)
    np.testing.assert_allclose(raw, scaled, rtol=1e-8)


def test_weights_off_the_rule_are_refused():
    bad = ControllerSpec.model_validate({"label": "LQR", "law": "lqr", "params": {"q1": 2e4}})
    with pytest.raises(ValueError, match="Bryson"):
        check_lqr_weights([bad], BrysonWeights())
    with pytest.raises(ValidationError, match="Bryson"):
        RoaConfig.model_validate({"controllers": [bad.model_dump()], "u_bounds": [10.0]})
    with pytest.raises(ValidationError, match="Bryson"):
        RobustnessConfig.model_validate({"controllers": [bad.model_dump()],
                                         "initial_state": {"x1": 0.1, "unit": "rad"}})  # fmt: skip
    ok = ControllerSpec.model_validate({"label": "LQR", "law": "lqr"})  # the law's defaults
    check_lqr_weights([ok], BrysonWeights())
    s = lqr_summary([ok], BrysonWeights())
    assert s["controllers"] == ["LQR"] and "Bryson" in s["statement"]
