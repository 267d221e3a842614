"""Model: eq. (2), the Euler model eqs. (4)-(6), linearisation, holding limit."""

from __future__ import annotations

import numpy as np
import pytest
from scipy.integrate import solve_ivp

from rwp.model import (
    PAPER_A,
    PAPER_B,
    PAPER_C,
    PAPER_TS,
    Plant,
    continuous_rhs,
    discrete_f,
    discrete_g,
    discrete_step,
    linearised,
)


def test_paper_defaults():
    p = Plant()
    assert (p.a, p.b, p.c, p.Ts) == (78.4, 1.08, 198.0, 1e-3)
    assert (PAPER_A, PAPER_B, PAPER_C, PAPER_TS) == (78.4, 1.08, 198.0, 1e-3)


@pytest.mark.parametrize("field, value", [("a", np.nan), ("b", np.inf), ("Ts", 0.0), ("Ts", -1.0)])
def test_plant_validation(field, value):
    with pytest.raises(ValueError, match=f"Plant.{field}"):
        Plant(**{field: value})


def test_holding_limit():
    # a sin(x1) = b U at the edge: asin(10.8 / 78.4) = 7.92 deg for U = 10.
    lim = Plant().holding_limit(10.0)
    assert lim == pytest.approx(np.arcsin(1.08 * 10 / 78.4), rel=1e-15)
    assert np.degrees(lim) == pytest.approx(7.918, abs=1e-3)
    assert Plant().holding_limit(1e3) == pytest.approx(np.pi / 2)
    # At the limit the bound balances gravity exactly.
    assert 78.4 * np.sin(lim) == pytest.approx(1.08 * 10.0, rel=1e-12)


def test_continuous_rhs_eq2():
    x = np.array([[0.3, -2.0], [0.0, 0.0], [-1.0, 4.0]])
    u = np.array([1.5, 0.0, -3.0])
    dx = continuous_rhs(x, u, 78.4, 1.08)
    expected = np.column_stack([x[:, 1], 78.4 * np.sin(x[:, 0]) - 1.08 * u])
    np.testing.assert_allclose(dx, expected, rtol=1e-15)


def test_discrete_f_both_variants():
    x = np.array([0.2, -3.0])
    a, Ts = 78.4, 1e-3
    f_paper = discrete_f(x, a, Ts)
    f_app = discrete_f(x, a, Ts, "appendix")
    np.testing.assert_allclose(f_paper, [Ts * -3.0 + 0.2, Ts * a * np.sin(0.2) - 3.0], rtol=1e-15)
    np.testing.assert_allclose(f_app, [Ts * a * -3.0 + 0.2, Ts * a * np.sin(0.2) - 3.0], rtol=1e-15)
    with pytest.raises(ValueError, match="unknown f variant"):
        discrete_f(x, a, Ts, "typo")


def test_discrete_g_broadcasts_per_run():
    x = np.zeros((3, 2))
    g = discrete_g(x, np.array([1.0, 2.0, 3.0]), 1e-3)
    np.testing.assert_allclose(g, [[0, -1e-3], [0, -2e-3], [0, -3e-3]], rtol=1e-15)
    assert discrete_g(np.zeros(2), 1.08, 1e-3).shape == (2,)


def test_discrete_step_is_euler_of_eq2(rng):
    x = rng.normal(size=(10, 2))
    u = rng.normal(size=10)
    Ts = 1e-3
    step = discrete_step(x, u, 78.4, 1.08, Ts)
    np.testing.assert_allclose(step, x + Ts * continuous_rhs(x, u, 78.4, 1.08), rtol=1e-14)
    # Eq. (5): f + g u with Eq. (6).
    np.testing.assert_allclose(
        step, discrete_f(x, 78.4, Ts) + discrete_g(x, 1.08, Ts) * u[:, None], rtol=1e-15
    )


def test_linearised_matches_finite_differences():
    plant = Plant()
    A, B, Ad, Bd = linearised(plant)
    eps = 1e-7
    J = np.column_stack(
        [
            (
                continuous_rhs(e * eps, 0.0, plant.a, plant.b)
                - continuous_rhs(-e * eps, 0.0, plant.a, plant.b)
            )
            / (2 * eps)
            for e in np.eye(2)
        ]
    )
    np.testing.assert_allclose(A, J, rtol=1e-8, atol=1e-8)
    dB = (
        continuous_rhs(np.zeros(2), eps, plant.a, plant.b)
        - continuous_rhs(np.zeros(2), -eps, plant.a, plant.b)
    ) / (2 * eps)
    np.testing.assert_allclose(B[:, 0], dB, rtol=1e-8)
    np.testing.assert_allclose(Ad, np.eye(2) + plant.Ts * A, rtol=1e-15)
    np.testing.assert_allclose(Bd, plant.Ts * B, rtol=1e-15)
    # Upright equilibrium is unstable: eigenvalues +-sqrt(a).
    np.testing.assert_allclose(sorted(np.linalg.eigvals(A).real), [-np.sqrt(78.4), np.sqrt(78.4)])


def test_euler_model_converges_first_order_to_eq2():
    # Open loop (u = 0) for 0.2 s from a small angle: halving Ts halves the error.
    a, b, T, x0 = 78.4, 1.08, 0.2, np.array([0.05, 0.0])
    ref = solve_ivp(lambda t, x: continuous_rhs(x, 0.0, a, b), (0, T), x0, rtol=1e-12, atol=1e-14)
    errors = []
    for Ts in (2e-3, 1e-3, 5e-4):
        x = x0.copy()
        for _ in range(round(T / Ts)):
            x = discrete_step(x, 0.0, a, b, Ts)
        errors.append(np.abs(x - ref.y[:, -1]).max())
    ratios = np.array(errors[:-1]) / np.array(errors[1:])
    np.testing.assert_allclose(ratios, 2.0, rtol=0.05)
