"""rwp.theory: Lemma 1-3 quantities against closed forms of linear cases."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov

from rwp import theory
from rwp.controllers.ioc import APPENDIX_Q, ioc_closed_law
from tests.numpy_sim import simulate

MODEL = {"a": 78.4, "b": 1.08, "Ts": 1e-3}
A = np.array([[0.95, 0.05], [-0.02, 0.9]])
B = np.array([0.1, -0.05])
Q = np.array([[40.0, 3.0], [3.0, 20.0]])


def _linear_gain(Q: np.ndarray) -> np.ndarray:
    # beta = -(1 + 1/2 B^T Q B)^-1 B^T Q A x, written out independently of rwp.theory
    return -(B @ Q @ A) / (1.0 + 0.5 * B @ Q @ B)


def test_beta_and_ineq12_on_a_linear_system(rng):
    x = rng.normal(size=(50, 2))
    f, g = x @ A.T, np.broadcast_to(B, x.shape)
    K = _linear_gain(Q)
    np.testing.assert_allclose(theory.beta(f, g, Q), x @ K, rtol=1e-12)
    Acl = A + np.outer(B, K)
    M = Acl.T @ Q @ Acl - Q
    expected = np.einsum("ni,ij,nj->n", x, M, x)
    np.testing.assert_allclose(theory.ineq12_margin(x, f, g, Q), expected, rtol=1e-9, atol=1e-12)


def test_cost_of_a_linear_loop_equals_stein_solution():
    # x_{k+1} = Acl x_k; sum_k L(x_k) = x0^T P x0 with P = Acl^T P Acl + W,
    # W = 1/2 (Q - Acl^T Q Acl) + K^T K (eqs. (24)-(26)); Lemma 3's V(x0) is the K = 0 part.
    K = _linear_gain(Q)
    Acl = A + np.outer(B, K)
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1
    W = 0.5 * (Q - Acl.T @ Q @ Acl) + np.outer(K, K)
    P = solve_discrete_lyapunov(Acl.T, W)
    x0 = np.array([0.3, -0.2])
    xs = [x0]
    for _ in range(3000):
        xs.append(Acl @ xs[-1])
    xs = np.array(xs)
    L = theory.lagrangian(xs, xs @ A.T, np.broadcast_to(B, xs.shape), Q)
    assert L.sum() == pytest.approx(x0 @ P @ x0, rel=1e-9)
    V0 = theory.lyapunov_value(x0, Q)
    assert V0 == pytest.approx(0.5 * x0 @ Q @ x0)
    assert L.sum() > V0  # the beta^2 term makes F exceed V(x0)


def test_rwp_beta_is_eq33_for_the_printed_q(rng):
    x = rng.normal(scale=[0.5, 3.0], size=(200, 2))
    f, g = theory.rwp_fg(x, MODEL)
    p = {"q21": APPENDIX_Q[1][0], "q22": APPENDIX_Q[1][1]}
    u33 = ioc_closed_law(x[:, 0], x[:, 1], p, MODEL, "paper")
    np.testing.assert_allclose(theory.beta(f, g, APPENDIX_Q), u33, rtol=1e-12)
    Qsym = theory.symmetric_equivalent(1e9, p["q21"], p["q22"])
    np.testing.assert_allclose(theory.beta(f, g, Qsym), u33, rtol=1e-12)


def test_printed_q_is_not_symmetric_and_indefinite():
    Qp = np.array(APPENDIX_Q)
    assert not theory.is_symmetric(Qp)
    s = 0.5 * (Qp + Qp.T)
    half_tr, det = 0.5 * np.trace(s), np.linalg.det(s)
    expected = half_tr + np.array([-1, 1]) * np.sqrt(half_tr**2 - det)
    np.testing.assert_allclose(theory.symmetric_eigenvalues(Qp), expected, rtol=1e-9)
    assert theory.symmetric_eigenvalues(Qp)[0] < 0


def test_pd_bound_of_symmetric_equivalent():
    q21, q22 = 32e6, 1.2e6
    bound = theory.pd_q11_bound(q21, q22)
    assert bound == pytest.approx(q21**2 / q22)
    assert theory.symmetric_eigenvalues(theory.symmetric_equivalent(bound * 1.001, q21, q22))[0] > 0
    assert theory.symmetric_eigenvalues(theory.symmetric_equivalent(bound * 0.999, q21, q22))[0] < 0


def test_q11_interval_ends_are_where_m_changes_sign():
    q21, q22 = 32e6, 1.2e6
    iv = theory.q11_decrease_interval(q21, q22, MODEL)
    assert iv["pd_bound"] <= iv["lo"] < iv["best"] < iv["hi"]

    def top(q11):
        Qs = theory.symmetric_equivalent(q11, q21, q22)
        return np.linalg.eigvalsh(
            theory.decrease_matrix(theory.rwp_linear_closed_loop(Qs, MODEL), Qs)
        ).max()

    assert top(iv["best"]) < 0
    assert top(iv["lo"] * 0.9999) > 0 > top(iv["lo"] * 1.0001)
    assert top(iv["hi"] * 0.9999) < 0 < top(iv["hi"] * 1.0001)


def test_linear_closed_loop_matches_the_nonlinear_map_near_zero(rng):
    x = rng.normal(scale=1e-5, size=(20, 2))
    f, g = theory.rwp_fg(x, MODEL)
    Acl = theory.rwp_linear_closed_loop(APPENDIX_Q, MODEL)
    np.testing.assert_allclose(theory.closed_loop(f, g, APPENDIX_Q), x @ Acl.T, rtol=1e-8)


def test_delta_v_and_telescoping_cost_on_an_unsaturated_run():
    traj = simulate("ioc", [[0.12, 0.0]], 400, u_bound=np.inf)
    Qsym = theory.symmetric_equivalent(1e9, 32e6, 1.2e6)
    dv = theory.delta_v(traj.x1, traj.x2, Qsym)
    x = np.stack([traj.x1, traj.x2], axis=-1)
    v = 0.5 * np.einsum("rki,ij,rkj->rk", x, Qsym, x)
    np.testing.assert_allclose(dv, np.diff(v, axis=1), rtol=1e-7, atol=1e-9 * v.max())
    assert np.all(dv < 0)
    # unsaturated, x_{k+1} = f~(x_k): sum of l telescopes to V(x_0) - V(x_N)
    cost = theory.rwp_cost(traj.x1, traj.x2, Qsym, MODEL)
    f, g = theory.rwp_fg(x[0, -1], MODEL)
    vn = theory.lyapunov_value(theory.closed_loop(f, g, Qsym), Qsym)
    assert cost["sum_l"][0] == pytest.approx(cost["V0"][0] - vn, rel=1e-9)
    assert cost["cost"][0] == pytest.approx(cost["sum_l"][0] + cost["sum_beta_sq"][0])


def test_violating_cone_of_printed_q_reaches_origin():
    radii = np.logspace(-8, -1, 8)
    r_min, frac = theory.smallest_violating_radius(APPENDIX_Q, MODEL, radii, n_angles=720)
    assert r_min == radii[0]
    # near 0 the violating fraction is that of the linearised cone x^T M x > 0
    M = theory.decrease_matrix(theory.rwp_linear_closed_loop(APPENDIX_Q, MODEL), APPENDIX_Q)
    th = np.linspace(0, 2 * np.pi, 720, endpoint=False)
    d = np.stack([np.cos(th), np.sin(th)], -1)
    cone = np.mean(np.einsum("ni,ij,nj->n", d, M, d) > 0)
    assert frac[0] == pytest.approx(cone, abs=2 / 720)
    Qsym = theory.symmetric_equivalent(1e9, 32e6, 1.2e6)
    assert theory.smallest_violating_radius(Qsym, MODEL, radii)[0] == np.inf
