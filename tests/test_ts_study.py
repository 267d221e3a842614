"""rwp.analyses.ts_study: sub-stepped Euler runs, observed order, the study end to end."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from rwp.analyses import AnalysisContext, get
from rwp.analyses.ts_study import TsStudyConfig, observed_order, simulate_substepped
from tests.numpy_sim import simulate

ROOT = Path(__file__).resolve().parents[1]
LYAP = {"label": "Lyapunov", "law": "lyapunov", "options": {"scaling": "ref8"}}


def _config(**over):
    cfg = {
        "horizon_s": 0.2,
        "sample_times": [1e-3, 5e-4, 2.5e-4],
        "substeps": [1, 2, 4],
        "cases": [
            {
                "name": "lyap",
                "controller": LYAP,
                "x1_0": 0.12,
                "unit": "rad",
                "u_bound": None,
                "continuous_law": True,
            }
        ],
    }
    cfg.update(over)
    return TsStudyConfig.model_validate(cfg)


def test_observed_order_of_a_power_law():
    h = np.array([1e-3, 5e-4, 1e-4])
    o = observed_order(h, 3.0 * h**1.7)
    assert o["order_fit"] == pytest.approx(1.7)
    assert o["order_first_pair"] == pytest.approx(1.7)
    assert np.isnan(observed_order(h, [1.0, np.inf, 0.1])["order_fit"])


def test_one_substep_is_the_simulator():
    x0 = [[0.12, 0.0], [0.3, -1.0]]
    a = simulate("ioc", x0, 300, u_bound=10.0)
    b = simulate_substepped("ioc", x0, 300, 1, u_bound=10.0)
    # same arithmetic up to the order of operations (round-off only)
    np.testing.assert_allclose(a.x1, b.x1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(a.u, b.u, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(a.wheel_speed, b.wheel_speed, rtol=1e-10, atol=1e-10)


def test_substeps_match_a_finer_euler_loop():
    # m sub-steps with u held = Euler at Ts/m with the law re-evaluated only every m steps
    Ts, m = 1e-3, 4
    traj = simulate_substepped("lyapunov", [[0.1, 0.0]], 50, m, options={"scaling": "ref8"})
    x1, x2 = 0.1, 0.0
    h = Ts / m
    for k in range(49):
        u = (3500 * x1 + 135 * x2 + 2 * 78.4 * np.sin(x1)) / 1.08
        for _ in range(m):
            x1, x2 = x1 + h * x2, x2 + h * (78.4 * np.sin(x1) - 1.08 * u)
        assert traj.x1[0, k + 1] == pytest.approx(x1, rel=1e-12, abs=1e-15)


def test_euler_error_is_first_order():
    out = get("ts_study").run(_config(), AnalysisContext(ROOT / "results", Path("t.yaml")))
    orders = out.tables["orders"].set_index(["mode", "quantity"])["order_fit"]
    for key in [("law_at_Ts", "dx1"), ("substep", "dx1"), ("law_at_Ts", "dx1_vs_continuous")]:
        assert 0.9 < orders[key] < 1.1, key
    errors = out.tables["errors"]
    a = errors[errors["mode"] == "law_at_Ts"].sort_values("plant_step")
    b = errors[errors["mode"] == "substep"].sort_values("plant_step")
    assert np.all(np.diff(a["max_abs_dx1"]) > 0)
    # m = 1 at the controller's Ts is the same run in both modes
    assert a["max_abs_dx1"].iloc[-1] == pytest.approx(b["max_abs_dx1"].iloc[-1], rel=1e-12)
    assert out.summary["order_x1_lyap_substep"] == pytest.approx(orders[("substep", "dx1")])
    assert set(out.figures) == {"orders_plot"}


def test_config_errors():
    with pytest.raises(ValidationError, match="whole multiple"):
        _config(horizon_s=0.2003)
    with pytest.raises(ValidationError, match="extra"):
        _config(unknown=1)


def test_spec_file_validates():
    spec = yaml.safe_load((ROOT / "experiments" / "ts_study.yaml").read_text())
    assert spec["kind"] == "analysis" and spec["analysis"] == "ts_study"
    cfg = get("ts_study").config_model.model_validate(spec["config"])
    assert sorted(cfg.sample_times) == [1e-4, 5e-4, 1e-3]


def test_log_tick_labels_are_powers_of_ten_in_plain_text():
    from rwp.analyses.ts_study import _power_of_ten

    assert _power_of_ten(1e-3) == "10\u207b\u00b3"
    assert _power_of_ten(1e10) == "10\u00b9\u2070"
    assert _power_of_ten(1.0) == "10\u2070"
    assert _power_of_ten(2e-3) == ""  # minor ticks stay unlabelled
    assert _power_of_ten(0.0) == "" and _power_of_ten(float("nan")) == ""
