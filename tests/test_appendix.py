"""Appendix 1: the package reproduces the MATLAB script sample for sample."""

from __future__ import annotations

import numpy as np
import pytest

from rwp.appendix import APPENDIX_N, appendix_script, appendix_x0, run_appendix
from rwp.controllers.ioc import APPENDIX_Q
from rwp.metrics import fell, summarise
from tests.numpy_sim import simulate


@pytest.fixture(scope="module")
def both():
    return run_appendix(), appendix_script()


def test_initial_state_is_76_degrees():
    assert appendix_x0()[0, 0] == pytest.approx(np.deg2rad(76.0), rel=1e-15)
    assert appendix_x0()[0, 1] == 0.0


def test_states_agree_sample_for_sample(both):
    traj, script = both
    assert traj.x1.shape == (1, APPENDIX_N)
    assert script.x1.shape == (APPENDIX_N,)
    np.testing.assert_allclose(traj.x1[0], script.x1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(traj.x2[0], script.x2, rtol=0, atol=1e-12)


def test_control_agrees_except_matlab_last_sample(both):
    traj, script = both
    np.testing.assert_allclose(traj.u[0, :-1], script.u[:-1], rtol=0, atol=1e-12)
    # MATLAB's loop never assigns u(N); the simulator evaluates the law at the last state.
    assert script.u[-1] == 0.0
    assert np.isfinite(traj.u[0, -1])


def test_saturation_is_active_and_respected(both):
    traj, script = both
    assert np.max(np.abs(script.u)) == 10.0
    assert np.max(np.abs(traj.u)) <= 10.0
    assert np.any(np.abs(traj.u[0]) == 10.0)


def test_the_bar_falls(both):
    traj, _ = both
    assert not traj.diverged[0]
    assert fell(traj.x1)[0]
    assert summarise(traj)["fell"][0]
    # The bar passes horizontal and is still beyond it at the end of the run.
    assert abs(traj.x1[0, -1]) > np.pi / 2
    # Regression pin of the value this code measures (about 108 deg at k = N-1).
    assert np.degrees(traj.x1[0, -1]) == pytest.approx(108.36, abs=0.01)
    assert not summarise(traj)["settled"][0]


def test_script_and_package_agree_from_ref8_initial_state():
    # From ref. [8]'s x1(0) = 0.12 rad (inside the 7.9 deg holding limit) the script's own
    # loop, with the appendix's f and |u| <= 10, keeps the bar up; the package agrees.
    x1_0 = 0.12
    script = appendix_script(x1_0_deg=np.degrees(x1_0))
    (q11, q12), (q21, q22) = APPENDIX_Q
    traj = simulate(
        "ioc_general",
        [[script.x1[0], 0.0]],
        APPENDIX_N,
        params={"q11": q11, "q12": q12, "q21": q21, "q22": q22},
        options={"f_variant": "appendix"},
        u_bound=10.0,
    )
    # Here the appendix's controller chatters: its linearised closed-loop eigenvalue is about
    # 1 - Ts b Tsb (q21 Ts a + q22) / (1 + j) = -1.5, so on every unsaturated sample rounding
    # differences (np.linalg.solve in the package, inv(...)*h in the script) are amplified.
    # Agreement is therefore to ~1e-7 rad here, not 1e-12 as in the saturated 76 deg run.
    np.testing.assert_allclose(traj.x1[0], script.x1, rtol=0, atol=1e-5)
    u = script.u[:-1]
    flips = np.sign(u[1:]) != np.sign(u[:-1])
    assert flips[500:].all()  # u changes sign on every sample of the second half
    assert not fell(traj.x1)[0]
    assert abs(script.x1[-1]) < 0.02 * x1_0
    assert abs(traj.x1[0, -1]) < 0.02 * x1_0
