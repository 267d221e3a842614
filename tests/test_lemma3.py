"""rwp.analyses.lemma3 against independent computations."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy.linalg import solve_discrete_lyapunov
from scipy.optimize import minimize_scalar

from rwp import theory
from rwp.analyses.lemma3 import (
    Lemma3Config,
    beta_law,
    cost_terms,
    iterate,
    kappa_law,
    lemma2_law,
    linear_gain,
    refine_minimum,
    run_lemma3,
)
from rwp.analyses.theory_checks import SetupConfig
from tests.numpy_sim import simulate

MODEL = {"a": 78.4, "b": 1.08, "Ts": 1e-3}
QP = np.array([[12e3, 2e4], [32e6, 12e5]])


def _qsym(q11: float = 1e9) -> np.ndarray:
    return theory.symmetric_equivalent(q11, 32e6, 12e5)


@pytest.mark.parametrize("bound", [10.0, math.inf])
def test_iterate_beta_matches_the_registered_ioc_simulation(bound):
    x0 = np.array([[0.12, 0.0], [math.radians(76.0), 0.0]])
    xs, us = iterate(x0, 999, MODEL, beta_law(QP), bound)
    tr = simulate("ioc", x0, 1000, params={"q21": 32e6, "q22": 12e5},
                  options={"f_variant": "paper"},
                  plant={"a": 78.4, "b": 1.08, "c": 198.0, "Ts": 1e-3}, u_bound=bound)  # fmt: skip
    np.testing.assert_allclose(xs[..., 0], tr.x1, rtol=1e-9, atol=1e-12)
    np.testing.assert_allclose(xs[..., 1], tr.x2, rtol=1e-9, atol=1e-9)


@pytest.mark.parametrize("variant", ["paper", "appendix"])
@pytest.mark.parametrize("bound", [10.0, math.inf])
def test_iterate_is_the_plain_loop_bit_for_bit(bound, variant):
    """``iterate`` takes ``g``, ``f``'s coefficients and the bound's check once: the states
    and inputs are those of the loop over :func:`rwp.theory.rwp_fg` and ``saturate``."""
    from rwp.controllers.saturation import saturate

    x0 = np.array([[0.12, 0.0], [math.radians(76.0), 0.0], [3.0, -40.0]])
    law = kappa_law(np.array([1.0, 0.5, 1.2]), QP)
    xs, us = iterate(x0, 600, MODEL, law, bound, variant)
    x = x0.copy()
    for k in range(600):
        f, g = theory.rwp_fg(x, MODEL, variant)
        u = saturate(law(f, g), bound)
        with np.errstate(over="ignore", invalid="ignore"):
            x = f + g * u[..., None]
            x = np.where(np.isfinite(x).all(axis=-1, keepdims=True), x, np.nan)
        assert np.array_equal(us[..., k], u, equal_nan=True)
        assert np.array_equal(xs[..., k + 1, :], x, equal_nan=True)


def _direct_cost(x0, n, Q):
    """Eq. (24)-(26) by a plain scalar loop with the closed form eq. (33)."""
    a, b, Ts = MODEL["a"], MODEL["b"], MODEL["Ts"]
    q21, q22 = Q[1, 0], Q[1, 1]
    Qs = 0.5 * (Q + Q.T)
    x = np.array(x0, dtype=float)
    F = sb = 0.0
    V0 = 0.5 * x @ Qs @ x
    for _ in range(n):
        f = np.array([Ts * x[1] + x[0], Ts * a * math.sin(x[0]) + x[1]])
        u = Ts * b * (q21 * f[0] + q22 * f[1]) / (1 + 0.5 * q22 * (Ts * b) ** 2)
        ft = f + np.array([0.0, -Ts * b]) * u
        F += 0.5 * (x @ Qs @ x - ft @ Qs @ ft) + u * u
        sb += u * u
        x = ft
    return F, V0, 0.5 * x @ Qs @ x, sb


@pytest.mark.parametrize("Q", [QP, _qsym(), _qsym(5e10)])
def test_cost_terms_match_a_direct_sum_and_telescope(Q):
    x0 = np.array([0.3, -0.5])
    xs, us = iterate(x0, 400, MODEL, beta_law(Q))
    t = cost_terms(xs, us, Q, MODEL)
    F, V0, VN, sb = _direct_cost(x0, 400, Q)
    assert t["F"] == pytest.approx(F, rel=1e-9)
    assert t["V0"] == pytest.approx(V0, rel=1e-12)
    assert t["sum_beta_sq"] == pytest.approx(sb, rel=1e-9)
    # the telescoped form: F - V0 = sum beta^2 - V_N, with no saturation term
    assert t["saturation_term"] == 0.0
    assert t["F"] - t["V0"] == pytest.approx(sb - VN, rel=1e-7)
    assert t["F"] > t["V0"]  # Lemma 3's F* = V(x0) fails


def test_identity_holds_with_saturation_through_its_extra_term():
    x0 = np.array([0.12, 0.0])
    xs, us = iterate(x0, 600, MODEL, beta_law(QP), 10.0)
    t = cost_terms(xs, us, QP, MODEL)
    assert t["saturation_term"] != 0.0
    rebuilt = t["V0"] - t["VN"] + t["sum_beta_sq"] + t["saturation_term"]
    assert t["F"] == pytest.approx(rebuilt, rel=1e-9)


def test_kappa_cost_matches_the_linearised_lyapunov_equation():
    """Small x0: the cost of u = kappa K x is x0^T P x0 with P from a discrete Lyapunov eq."""
    Q = _qsym()
    Ts, a, b = MODEL["Ts"], MODEL["a"], MODEL["b"]
    A = np.array([[1.0, Ts], [Ts * a, 1.0]])
    g = np.array([0.0, -Ts * b])
    K = linear_gain(Q, MODEL)
    Acl = A + np.outer(g, K)
    W0 = 0.5 * (Q - Acl.T @ Q @ Acl)  # l(x) of eq. (26), linearised

    def lin_cost(k: float, x0: np.ndarray) -> float:
        Ak = A + k * np.outer(g, K)
        P = solve_discrete_lyapunov(Ak.T, W0 + k * k * np.outer(K, K))
        return float(x0 @ P @ x0)

    x0 = np.array([1e-6, 0.0])
    kappas = np.array([0.4, 0.7, 1.0, 1.3])
    xs, us = iterate(np.broadcast_to(x0, (4, 2)), 4000, MODEL, kappa_law(kappas, Q))
    F = cost_terms(xs, us, Q, MODEL, weight="u")["F"]
    np.testing.assert_allclose(F, [lin_cost(k, x0) for k in kappas], rtol=1e-6)
    # and the minimiser found on a grid agrees with a scalar minimisation of the linear cost
    grid = np.round(np.arange(0.05, 1.5001, 0.01), 12)
    xs, us = iterate(np.broadcast_to(x0, (len(grid), 2)), 4000, MODEL, kappa_law(grid, Q))
    _, k_ref, edge = refine_minimum(grid, cost_terms(xs, us, Q, MODEL, weight="u")["F"])
    best = minimize_scalar(lambda k: lin_cost(k, x0), bounds=(0.05, 1.5), method="bounded")
    assert not edge
    assert k_ref == pytest.approx(best.x, abs=2e-3)
    assert abs(best.x - 1.0) > 0.1  # kappa = 1 is not the minimiser


def test_refine_minimum_is_exact_on_a_parabola_and_flags_edges():
    k = np.linspace(0, 1.5, 151)
    _, kr, edge = refine_minimum(k, (k - 0.6543) ** 2 + 3)
    assert kr == pytest.approx(0.6543, abs=1e-9) and not edge
    assert refine_minimum(k, k)[2]
    c = (k - 0.5) ** 2
    c[:60] = np.nan
    assert refine_minimum(k, c)[2]  # minimum next to a NaN: at the edge of the finite part


def test_lemma2_law_is_the_closed_form_of_eq_19():
    rng = np.random.default_rng(1)
    x = rng.normal(size=(50, 2))
    f, g = theory.rwp_fg(x, MODEL)
    Ts, b, q21, q22 = MODEL["Ts"], MODEL["b"], 32e6, 12e5
    den = 1 + 0.5 * q22 * (Ts * b) ** 2
    beta = Ts * b * (q21 * f[:, 0] + q22 * f[:, 1]) / den
    ft = f + np.stack([0 * beta, -Ts * b * beta], -1)
    w = Ts * b * (q21 * ft[:, 0] + q22 * ft[:, 1]) / den
    np.testing.assert_allclose(lemma2_law(QP)(f, g), beta + w, rtol=1e-12, atol=1e-9)
    np.testing.assert_allclose(lemma2_law(_qsym())(f, g), beta + w, rtol=1e-12, atol=1e-9)


def _setups():
    return [
        SetupConfig(name="sat", x1_0=0.12, unit="rad", u_bound=10.0, n_samples=10),
        SetupConfig(name="unsat", x1_0=0.12, unit="rad", u_bound=None, n_samples=10),
    ]


@pytest.fixture(scope="module")
def lemma3_out():
    cfg = Lemma3Config.model_validate({
        "n_samples": 1500, "kappa": {"start": 0.0, "stop": 1.5, "step": 0.05},
        "q11": {"n": 9},
        "lemma2_setups": [{"name": "rec", "x1_0": 75.0, "unit": "deg", "u_bound": 85.0,
                           "q21": 30e6}],
    })  # fmt: skip
    Qs = {"printed": QP, "qsym": _qsym(987403246.5)}
    return run_lemma3(cfg, _setups(), Qs, MODEL, lambda q21: 1.2 * q21 * q21 / 12e5)


def test_q11_changes_the_ratio_but_not_the_law(lemma3_out):
    tables, _, summary, _ = lemma3_out
    q = tables["q11_dependence"]
    assert set(q["setup"]) == {"unsat"}  # default: the unsaturated setups
    # independent: F/V0 = 1 + sum beta^2 / V0 with sum beta^2 from the direct loop
    _, _, _, sb = _direct_cost([0.12, 0.0], 1500, QP)
    for _, row in q.iterrows():
        V0 = 0.5 * row["q11"] * 0.12**2
        assert row["V0"] == pytest.approx(V0, rel=1e-12)
        assert row["F_over_V0"] == pytest.approx(1 + sb / V0, rel=1e-7)
    assert q["F_over_V0"].max() / q["F_over_V0"].min() > 1.5
    lo, hi = summary["q11_interval_lo"], summary["q11_interval_hi"]
    assert summary["q11_pd_bound"] < lo < hi


def test_q11_interval_by_brute_force():
    res = theory.q11_decrease_interval(32e6, 12e5, MODEL)
    for q11 in np.geomspace(res["pd_bound"] * 1.00001, 1e12, 400):
        Q = _qsym(q11)
        Acl = theory.rwp_linear_closed_loop(Q, MODEL)
        top = np.linalg.eigvalsh(Acl.T @ Q @ Acl - Q).max()
        inside = res["lo"] * (1 + 1e-6) < q11 < res["hi"] * (1 - 1e-6)
        outside = q11 < res["lo"] * (1 - 1e-6) or q11 > res["hi"] * (1 + 1e-6)
        if inside:
            assert top < 0
        if outside:
            assert top > 0


def test_decomposition_table_and_summary(lemma3_out):
    tables, figures, summary, _ = lemma3_out
    d = tables["cost_decomposition"].set_index(["setup", "Q"])
    row = d.loc[("unsat", "qsym")]
    assert row["converged"] and row["saturation_term"] == 0.0
    assert row["gap_over_V0"] == pytest.approx(row["sum_beta_sq_over_V0"], rel=1e-9)
    assert row["F_half_over_V0"] == pytest.approx(row["F_over_V0"], rel=1e-9)  # not truncation
    assert summary["lemma3_identity_residual_max"] < 1e-9
    assert summary["lemma3_gap_over_V0_unsat_qsym"] == pytest.approx(row["gap_over_V0"])
    m = tables["kappa_minimum"].set_index(["setup", "Q"])
    assert m.loc[("unsat", "qsym"), "F_min_over_V0"] <= m.loc[("unsat", "qsym"), "F_at_1_over_V0"]
    l2 = tables["lemma2_law"]
    assert set(l2["law"]) == {"beta", "beta_plus_w"} and set(l2["q21"]) == {30e6}
    assert {"kappa_curve_plot", "q11_dependence_plot"} <= set(figures)


def test_q11_interval_table_matches_the_summary(lemma3_out):
    tables, _, summary, _ = lemma3_out
    row = tables["q11_interval"].iloc[0]
    assert row["pd_bound"] == pytest.approx(32e6**2 / 12e5)
    assert row["lo"] == summary["q11_interval_lo"] and row["hi"] == summary["q11_interval_hi"]
    assert row["lo"] < row["best"] < row["hi"]


def test_hamiltonian_is_beta_squared_at_beta_and_minimised_at_half_beta():
    """The derivation gap and the optimality result of deviations.yaml, pointwise."""
    from rwp.analyses.lemma3 import hamiltonian

    rng = np.random.default_rng(3)
    Q = _qsym()
    for x in rng.normal(scale=[0.5, 2.0], size=(20, 2)):
        f, g = theory.rwp_fg(x, MODEL)
        b = float(theory.beta(f, g, Q))
        assert float(hamiltonian(x, b, Q, MODEL)) == pytest.approx(b * b, rel=1e-6)
        best = minimize_scalar(lambda u, x=x: float(hamiltonian(x, u, Q, MODEL)),
                               bracket=(b - 1.0, b + 1.0), tol=1e-12)  # fmt: skip
        assert best.x == pytest.approx(b / 2, abs=1e-6 * max(1.0, abs(b)))
