"""Swing-up law (rwp.controllers.swing): one scalar body, numpy and numba, in the registry."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rwp import controllers
from rwp.controllers.swing import swing_ioc, swing_vector
from tests.numpy_sim import simulate

MODEL = {"a": 78.4, "b": 1.08, "Ts": 1e-3}
DEFAULTS = controllers.get("swing_ioc").defaults


def _p(**over):
    params = {k: np.asarray(over.get(k, v), dtype=float) for k, v in DEFAULTS.items()}
    model = {k: np.asarray(v) for k, v in MODEL.items()}
    return swing_vector(params, model)


def test_catch_region_is_eq33():
    """Inside the catch region the law is the closed form eq. (33) of rwp.controllers.ioc."""
    x1, x2 = np.array([0.05, -0.08, 2 * math.pi + 0.03]), np.array([0.5, -1.0, 0.2])
    u = swing_ioc(x1, x2, _p().T)
    ioc = controllers.get("ioc")
    wrapped = np.array([0.05, -0.08, 0.03])
    params = {"q21": np.full(3, 32e6), "q22": np.full(3, 12e5)}
    want = ioc.law(wrapped, x2, params, MODEL, f_variant="paper")
    np.testing.assert_allclose(u, want, rtol=1e-12)


def test_pumping_moves_energy_toward_upright():
    """Outside the catch region dE/dt = -b u x2 has the sign of (a - E)."""
    rng = np.random.default_rng(3)
    x1 = rng.uniform(0.3, 2 * math.pi - 0.3, 500)
    x2 = rng.uniform(-10, 10, 500)
    u = swing_ioc(x1, x2, _p().T)
    energy = 0.5 * x2**2 + MODEL["a"] * np.cos(x1)
    dE = -MODEL["b"] * u * x2
    moving = np.abs(x2) > 1e-9
    assert np.all(np.sign(dE[moving]) == np.sign(MODEL["a"] - energy[moving]))


def test_scalar_array_and_numba_agree():
    numba = pytest.importorskip("numba")
    compiled = numba.njit(swing_ioc)
    p = _p()  # shape (9,): one run
    rng = np.random.default_rng(5)
    xs = rng.uniform(-7, 7, (50, 2))
    xs[:10] *= 0.01  # some inside the catch region
    arr = swing_ioc(xs[:, 0], xs[:, 1], p)
    for (x1, x2), want in zip(xs, arr, strict=True):
        assert compiled(x1, x2, p) == pytest.approx(want, rel=1e-12, abs=1e-12)
        assert swing_ioc(float(x1), float(x2), p) == pytest.approx(want, rel=1e-12, abs=1e-12)


def test_brings_the_bar_upright_from_76_deg_at_bound_10():
    """Through the pipeline's simulator: upright within 2 % of 76 deg by the end, |u| <= 10."""
    traj = simulate("swing_ioc", [math.radians(76.0), 0.0], 2500, u_bound=10.0)
    assert not traj.diverged[0]
    assert np.max(np.abs(traj.u)) <= 10.0
    tail = traj.x1[0, -500:]
    assert np.max(np.abs(tail)) <= 0.02 * math.radians(76.0)
    assert np.max(np.abs(traj.x1[0])) > math.pi  # it swings through the hanging position
