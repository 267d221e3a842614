"""rwp.sim.reference: the continuous reference against exact solutions of linear cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import expm

from rwp.jit import HAVE_NUMBA
from rwp.metrics import Band, overshoot_pct, settling_time
from rwp.sim.reference import compare, simulate_continuous_law, simulate_reference, zoh_interval
from tests.numpy_sim import simulate

K1, K2 = 3500.0, 135.0
INTEGRATORS = ["scipy", *(["compiled"] if HAVE_NUMBA else [])]


def _zoh_matrices(A: np.ndarray, B: np.ndarray, Ts: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact ZOH discretisation via the augmented matrix exponential."""
    n = A.shape[0]
    M = np.zeros((n + 1, n + 1))
    M[:n, :n], M[:n, n:] = A, B
    E = expm(M * Ts)
    return E[:n, :n], E[:n, n:]


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_double_integrator_zoh_is_exact_with_saturation(integrator):
    # a = 0: x1' = x2, x2' = -b u; with u held, x2 and x1 are polynomials in t (exact).
    b, c, Ts, U = 1.08, 198.0, 1e-3, 10.0
    x0 = np.array([[0.3, -0.5], [0.01, 0.2]])
    n = 300
    ref = simulate_reference(
        "lyapunov",
        x0,
        n,
        options={"scaling": "ref8"},
        plant={"a": 0.0, "b": b, "c": c, "Ts": Ts},
        u_bound=U,
        integrator=integrator,
    )
    x = x0.copy()
    w = np.zeros(2)
    for k in range(n):
        u = np.clip((K1 * x[:, 0] + K2 * x[:, 1]) / b, -U, U)
        np.testing.assert_allclose(ref.x1[:, k], x[:, 0], rtol=0, atol=1e-11)
        np.testing.assert_allclose(ref.x2[:, k], x[:, 1], rtol=0, atol=1e-10)
        np.testing.assert_allclose(ref.u[:, k], u, rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(ref.wheel_speed[:, k], w, rtol=1e-12, atol=1e-9)
        x = np.column_stack([x[:, 0] + Ts * x[:, 1] - 0.5 * b * u * Ts**2, x[:, 1] - b * u * Ts])
        w = w + c * u * Ts
    assert np.any(np.abs(ref.u) >= U)  # saturation was active


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_small_angle_matches_exact_linear_zoh(integrator):
    # |x1| ~ 1e-6: sin x1 = x1 to relative 1e-13, so the plant is linear and the ZOH exact.
    a, b, Ts = 78.4, 1.08, 1e-3
    x0 = np.array([[1e-6, 0.0], [-2e-6, 1e-5]])
    n = 400
    ref = simulate_reference(
        "lyapunov", x0, n, options={"scaling": "ref8"}, integrator=integrator, u_bound=np.inf
    )
    A = np.array([[0.0, 1.0], [a, 0.0]])
    B = np.array([[0.0], [-b]])
    Phi, Gam = _zoh_matrices(A, B, Ts)
    K = np.array([K1 + 2 * a, K2]) / b
    x = x0.T.copy()
    expected = np.empty((2, 2, n))
    for k in range(n):
        expected[:, :, k] = x
        x = Phi @ x + Gam @ (K @ x)[None, :]
    scale = np.abs(x0).max()
    np.testing.assert_allclose(ref.x1, expected[0], rtol=0, atol=1e-9 * scale)
    np.testing.assert_allclose(ref.x2, expected[1], rtol=0, atol=1e-8 * scale)


def test_continuous_law_matches_matrix_exponential():
    a, Ts = 78.4, 1e-3
    x0 = np.array([[1e-6, 0.0]])
    n = 300
    traj = simulate_continuous_law("lyapunov", x0, n, u_bound=np.inf)  # scaling defaults to ref8
    Acl = np.array([[0.0, 1.0], [a - (K1 + 2 * a), -K2]])
    for k in (0, 10, 57, 299):
        expected = expm(Acl * k * Ts) @ x0[0]
        np.testing.assert_allclose(traj.x1[0, k], expected[0], rtol=0, atol=1e-14)
        np.testing.assert_allclose(traj.x2[0, k], expected[1], rtol=0, atol=1e-13)


def test_continuous_law_saturated_double_integrator():
    # a = 0 and u saturated at +U throughout a short horizon: x2 = -b U t, x1 = x1(0) - b U t^2/2.
    b, c, Ts, U = 1.08, 198.0, 1e-3, 10.0
    traj = simulate_continuous_law(
        "lyapunov", [[1.0, 0.0]], 50, plant={"a": 0.0, "b": b, "c": c, "Ts": Ts}, u_bound=U
    )
    t = np.arange(50) * Ts
    assert np.all(traj.u[0] == U)
    np.testing.assert_allclose(traj.x2[0], -b * U * t, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(traj.x1[0], 1.0 - 0.5 * b * U * t**2, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(traj.wheel_speed[0], c * U * t, rtol=1e-10, atol=1e-9)


def test_reference_close_to_euler_run_and_flags_divergence():
    x0 = [[0.12, 0.0]]
    disc = simulate("ioc", x0, 600, u_bound=10.0)
    ref = simulate_reference("ioc", x0, 600, u_bound=10.0)
    assert not ref.diverged[0]
    gap = np.max(np.abs(disc.x1 - ref.x1))
    assert 1e-6 < gap < 1e-2  # the Euler model's error: present, and of order Ts
    bad = simulate_reference("lyapunov", x0, 200, options={"scaling": "printed"}, u_bound=np.inf)
    assert bad.diverged[0] and bad.diverged_at[0] > 0
    assert np.all(np.isnan(bad.x1[0, bad.diverged_at[0] :]))
    assert np.all(np.isfinite(bad.x1[0, : bad.diverged_at[0]]))


def test_per_run_plant_and_sample_time():
    x0 = np.array([[0.1, 0.0], [0.1, 0.0]])
    both = simulate_reference("ioc", x0, 100, plant={"Ts": [1e-3, 5e-4]}, u_bound=10.0)
    one = simulate_reference("ioc", x0[1:], 100, plant={"Ts": 5e-4}, u_bound=10.0)
    np.testing.assert_allclose(both.x1[1], one.x1[0], rtol=0, atol=1e-11)
    assert both.Ts.tolist() == [1e-3, 5e-4]


def test_compare_columns():
    x0 = [[0.12, 0.0], [0.05, 0.0]]
    disc = simulate("ioc", x0, 800, u_bound=10.0)
    ref = simulate_reference("ioc", x0, 800, u_bound=10.0)
    band = Band("relative", 0.02)
    out = compare(disc, ref, band)
    assert set(out) == {
        "ref_settling_time_s",
        "ref_overshoot_pct",
        "ref_max_abs_dx1",
        "ref_max_abs_dx2",
        "ref_d_settling_time_s",
        "ref_d_overshoot_pct",
    }
    np.testing.assert_allclose(out["ref_settling_time_s"], settling_time(ref.x1, ref.Ts, band))
    np.testing.assert_allclose(
        out["ref_d_overshoot_pct"], overshoot_pct(disc.x1) - overshoot_pct(ref.x1)
    )
    np.testing.assert_allclose(out["ref_max_abs_dx2"], np.max(np.abs(disc.x2 - ref.x2), axis=1))
    same = compare(ref, ref, band)
    assert np.all(same["ref_max_abs_dx1"] == 0) and np.all(same["ref_d_settling_time_s"] == 0)


def test_compare_with_one_diverged_run_is_inf():
    x0 = [[0.12, 0.0]]
    stable = simulate_reference("lyapunov", x0, 200, options={"scaling": "ref8"}, u_bound=np.inf)
    bad = simulate_reference("lyapunov", x0, 200, options={"scaling": "printed"}, u_bound=np.inf)
    out = compare(bad, stable)
    assert out["ref_max_abs_dx1"][0] == np.inf
    assert np.isnan(compare(bad, bad)["ref_d_settling_time_s"][0])


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("Ts", [1e-3, 5e-2, 0.3])
def test_compiled_interval_equals_scipy_to_rounding(Ts):
    """Large angles and rates (nonlinear), and long intervals that take several steps
    with rejections: the compiled DOP853 follows scipy's steps, so the two agree to
    rounding, far inside the tolerance."""
    rng = np.random.default_rng(7)
    m = 6
    x1, x2 = rng.uniform(-1.5, 1.5, m), rng.uniform(-5.0, 5.0, m)
    u, a, b = rng.uniform(-10, 10, m), np.full(m, 78.4), np.full(m, 1.08)
    T = np.full(m, Ts)
    s1, s2, ok_s = zoh_interval(x1, x2, u, a, b, T, integrator="scipy")
    c1, c2, ok_c = zoh_interval(x1, x2, u, a, b, T, integrator="compiled")
    assert ok_s.all() and ok_c.all()
    np.testing.assert_allclose(c1, s1, rtol=1e-13, atol=1e-15)
    np.testing.assert_allclose(c2, s2, rtol=1e-13, atol=1e-15)
    # and both are the flow to the stated tolerance: a much tighter scipy run agrees
    t1, t2, _ = zoh_interval(x1, x2, u, a, b, T, rtol=1e-13, atol=1e-15, integrator="scipy")
    np.testing.assert_allclose(c1, t1, rtol=1e-10, atol=1e-12)
    np.testing.assert_allclose(c2, t2, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("integrator", INTEGRATORS)
def test_a_failing_run_fails_alone(integrator):
    # run 1: Ts b u overflows to inf, so no step size passes the error test
    ones = np.ones(3)
    u, b, Ts = np.array([1.0, 1e308, 1.0]), np.array([1.08, 10.0, 1.08]), np.array([1e-3, 1, 1e-3])
    n1, n2, ok = zoh_interval(
        np.array([0.1, 0.1, -0.2]), np.zeros(3), u, 78.4 * ones, b, Ts, integrator=integrator
    )
    np.testing.assert_array_equal(ok, [True, False, True])
    assert np.isfinite(n1[[0, 2]]).all() and np.isfinite(n2[[0, 2]]).all()


def test_bad_arguments():
    with pytest.raises(ValueError, match="integrator"):
        simulate_reference("ioc", [[0.1, 0.0]], 5, integrator="euler")
    with pytest.raises(ValueError, match="n_samples"):
        simulate_reference("ioc", [[0.1, 0.0]], 0)
    with pytest.raises(ValueError, match="u_bound"):
        simulate_reference("ioc", [[0.1, 0.0]], 5, u_bound=-1.0)
    with pytest.raises(ValueError, match="x0"):
        simulate_reference("ioc", [[0.1, 0.0, 0.0]], 5)


def test_compare_fallen_run_has_no_overshoot_on_either_side():
    """A run that falls (76 deg, |u| <= 10) has no overshoot and no settling time, in the
    discrete run and in its reference alike; the difference is therefore not defined."""
    x0 = [[np.deg2rad(76.0), 0.0], [0.05, 0.0]]
    disc = simulate("ioc", x0, 600, u_bound=10.0)
    ref = simulate_reference("ioc", x0, 600, u_bound=10.0)
    out = compare(disc, ref)
    assert np.isnan(out["ref_overshoot_pct"][0]) and np.isnan(out["ref_d_overshoot_pct"][0])
    assert np.isinf(out["ref_settling_time_s"][0])
    assert np.isfinite(out["ref_overshoot_pct"][1])


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
def test_compiled_interval_with_underflowing_error_estimate_matches_scipy():
    """A state near 1e-164 (a run regulated for about 100 s): the squared error estimate of
    the 5th-order solution underflows to 0 while the 3rd-order one does not, so scipy's norm
    is 0 / 0 = NaN (a rejected step); the compiled solver does the same instead of raising
    ZeroDivisionError, and ends where scipy ends."""
    one = np.ones(1)
    x1, x2, u = 1.52945698e-164 * one, -4.09849648e-163 * one, -8.939187e-162 * one
    got = zoh_interval(x1, x2, u, 78.4 * one, 1.08 * one, 1e-3 * one, integrator="compiled")
    ref = zoh_interval(x1, x2, u, 78.4 * one, 1.08 * one, 1e-3 * one, integrator="scipy")
    assert got[2].all() and ref[2].all()
    np.testing.assert_allclose(got[0], ref[0], rtol=1e-12)
    np.testing.assert_allclose(got[1], ref[1], rtol=1e-12)
