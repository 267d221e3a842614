"""Control laws: Eqs. (8)-(11) vs Eq. (33), Eqs. (34)-(35), saturation, LQR, registry."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg
from hypothesis import given
from hypothesis import strategies as st

from rwp import controllers
from rwp.controllers.comparators import idapbc_law, lyapunov_law
from rwp.controllers.ioc import APPENDIX_Q, ioc_closed_law, ioc_general, ioc_general_law
from rwp.controllers.lqr import lqr_gain
from rwp.controllers.registry import ControllerDef, register
from rwp.model import Plant, discrete_f, discrete_g, linearised

PAPER = {"a": 78.4, "b": 1.08, "Ts": 1e-3}


def _model(a, b, Ts, n):
    return {"a": np.full(n, a), "b": np.full(n, b), "Ts": np.full(n, Ts)}


# ---------------------------------------------------------------- IOC: Eqs. (8)-(11) vs (33)

angles = st.floats(-np.pi, np.pi, allow_nan=False)
rates = st.floats(-50.0, 50.0, allow_nan=False)
weights = st.floats(-1e8, 1e8, allow_nan=False)  # Q need not be symmetric or definite
positive_weights = st.floats(1e2, 1e8, allow_nan=False)


@given(
    x1=st.lists(angles, min_size=1, max_size=8),
    data=st.data(),
    variant=st.sampled_from(["paper", "appendix"]),
    a=st.floats(1.0, 200.0),
    b=st.floats(0.1, 5.0),
    Ts=st.floats(1e-4, 1e-1),
)
def test_general_form_equals_closed_form(x1, data, variant, a, b, Ts):
    n = len(x1)
    x1 = np.array(x1)
    x2 = np.array(data.draw(st.lists(rates, min_size=n, max_size=n)))
    p = {
        "q11": np.array(data.draw(st.lists(weights, min_size=n, max_size=n))),
        "q12": np.array(data.draw(st.lists(weights, min_size=n, max_size=n))),
        "q21": np.array(data.draw(st.lists(weights, min_size=n, max_size=n))),
        "q22": np.array(data.draw(st.lists(positive_weights, min_size=n, max_size=n))),
    }
    model = _model(a, b, Ts, n)
    u_gen = ioc_general_law(x1, x2, p, model, f_variant=variant)
    u_closed = ioc_closed_law(x1, x2, p, model, f_variant=variant)
    # Rounding scale: the magnitude of the terms that are summed in Eq. (33).
    f = discrete_f(np.stack([x1, x2], -1), a, Ts, variant)
    tb = Ts * b
    scale = tb * (np.abs(p["q21"] * f[:, 0]) + np.abs(p["q22"] * f[:, 1]))
    scale /= np.abs(1 + 0.5 * p["q22"] * tb * tb)
    assert np.all(np.abs(u_gen - u_closed) <= 1e-12 * scale + 1e-300)


@given(q11=weights, q12=weights, q11b=weights, q12b=weights, x1=angles, x2=rates)
def test_first_row_of_q_is_irrelevant(q11, q12, q11b, q12b, x1, x2):
    base = {"q21": np.array([32e6]), "q22": np.array([12e5])}
    x1, x2 = np.array([x1]), np.array([x2])
    model = _model(**PAPER, n=1)
    for variant in ("paper", "appendix"):
        u1 = ioc_general_law(
            x1,
            x2,
            {**base, "q11": np.array([q11]), "q12": np.array([q12])},
            model,
            f_variant=variant,
        )
        u2 = ioc_general_law(
            x1,
            x2,
            {**base, "q11": np.array([q11b]), "q12": np.array([q12b])},
            model,
            f_variant=variant,
        )
        np.testing.assert_array_equal(u1, u2)


def test_variants_differ_only_through_first_row_of_f():
    x1, x2 = np.array([0.1]), np.array([2.0])
    p = {"q21": np.array([32e6]), "q22": np.array([12e5])}
    model = _model(**PAPER, n=1)
    du = ioc_closed_law(x1, x2, p, model, "appendix") - ioc_closed_law(x1, x2, p, model, "paper")
    Ts, a, b = PAPER["Ts"], PAPER["a"], PAPER["b"]
    expected = Ts * b * 32e6 * (Ts * a - Ts) * 2.0 / (1 + 0.5 * 12e5 * (Ts * b) ** 2)
    np.testing.assert_allclose(du, expected, rtol=1e-12)


def test_closed_form_hand_value_at_appendix_point():
    # Eq. (33) written out for one state with the appendix's Q.
    x1, x2 = 0.3, -1.5
    Ts, a, b = PAPER["Ts"], PAPER["a"], PAPER["b"]
    q21, q22 = APPENDIX_Q[1]
    f1, f2 = Ts * x2 + x1, Ts * a * np.sin(x1) + x2
    expected = Ts * b * (q21 * f1 + q22 * f2) / (1 + 0.5 * q22 * (Ts * b) ** 2)
    u = ioc_closed_law(
        np.array([x1]), np.array([x2]), {"q21": q21, "q22": q22}, _model(**PAPER, n=1), "paper"
    )
    np.testing.assert_allclose(u, expected, rtol=1e-14)


def test_general_form_on_independent_three_state_two_input_model(rng):
    n, m, batch = 3, 2, 5
    f = rng.normal(size=(batch, n))
    g = rng.normal(size=(batch, n, m))
    Q = rng.normal(size=(batch, n, n)) + 3 * np.eye(n)  # not symmetric
    u = ioc_general(f, g, Q)
    assert u.shape == (batch, m)
    for i in range(batch):
        h = g[i].T @ Q[i] @ f[i]  # Eq. (8a)
        j = 0.5 * g[i].T @ Q[i] @ g[i]  # Eq. (8b)
        expected = -np.linalg.inv(np.eye(m) + j) @ h  # Eq. (11)
        np.testing.assert_allclose(u[i], expected, rtol=1e-12, atol=1e-14)
    # One Q broadcast over the batch.
    u_shared = ioc_general(f, g, Q[0])
    for i in range(batch):
        h = g[i].T @ Q[0] @ f[i]
        j = 0.5 * g[i].T @ Q[0] @ g[i]
        np.testing.assert_allclose(u_shared[i], -np.linalg.inv(np.eye(m) + j) @ h, rtol=1e-12)


def test_general_form_zero_at_origin_and_model_g():
    x = np.zeros((1, 2))
    f = discrete_f(x, 78.4, 1e-3)
    g = discrete_g(x, 1.08, 1e-3)[..., None]
    assert ioc_general(f, g, np.array(APPENDIX_Q))[0, 0] == 0.0


# ---------------------------------------------------------------- Eqs. (34), (35)


@pytest.mark.parametrize("scaling", ["printed", "ref8"])
def test_lyapunov_and_idapbc_hand_formulas(rng, scaling):
    n = 7
    x1, x2 = rng.uniform(-1, 1, n), rng.uniform(-5, 5, n)
    a, b, Ts = 78.4, 1.08, 1e-3
    model = _model(a, b, Ts, n)
    k1, k2 = rng.uniform(100, 5000, n), rng.uniform(10, 200, n)
    j1, alpha, r2 = rng.uniform(-2, 0, n), rng.uniform(100, 5000, n), rng.uniform(10, 200, n)
    scale = 1 / (Ts * b) if scaling == "printed" else 1 / b
    u_l = lyapunov_law(x1, x2, {"k1": k1, "k2": k2}, model, scaling=scaling)
    u_i = idapbc_law(x1, x2, {"j1": j1, "alpha": alpha, "r2": r2}, model, scaling=scaling)
    np.testing.assert_allclose(u_l, scale * (k1 * x1 + k2 * x2 + 2 * a * np.sin(x1)), rtol=1e-13)
    np.testing.assert_allclose(
        u_i, scale * (-j1 * alpha * x1 + r2 * x2 + a * np.sin(x1)), rtol=1e-13
    )


@pytest.mark.parametrize("name", ["lyapunov", "idapbc"])
def test_printed_scaling_is_ref8_over_ts(rng, name):
    d = controllers.get(name)
    n = 6
    x1, x2 = rng.uniform(-1, 1, n), rng.uniform(-5, 5, n)
    for Ts in (1e-3, 2e-3, 0.05):
        model = _model(78.4, 1.08, Ts, n)
        p = d.resolve_params(None, n)
        printed = d.law(x1, x2, p, model, scaling="printed")
        ref8 = d.law(x1, x2, p, model, scaling="ref8")
        np.testing.assert_allclose(printed / ref8, 1 / Ts, rtol=1e-14)


def test_paper_gains_make_idapbc_lyapunov_minus_a_sin():
    # With j1 = -1, alpha = k1, r2 = k2 the two laws differ by a sin(x1) / b only.
    x1, x2 = np.linspace(-1, 1, 9), np.linspace(3, -3, 9)
    model = _model(**PAPER, n=9)
    lyap = controllers.get("lyapunov")
    ida = controllers.get("idapbc")
    u_l = lyap.law(x1, x2, lyap.resolve_params(None, 9), model, scaling="ref8")
    u_i = ida.law(x1, x2, ida.resolve_params(None, 9), model, scaling="ref8")
    np.testing.assert_allclose(u_l - u_i, PAPER["a"] * np.sin(x1) / PAPER["b"], rtol=1e-12)


def test_paper_defaults():
    assert controllers.get("lyapunov").defaults == {"k1": 3500.0, "k2": 135.0}
    assert controllers.get("idapbc").defaults == {"j1": -1.0, "alpha": 3500.0, "r2": 135.0}
    assert controllers.get("ioc").defaults == {"q21": 32e6, "q22": 12e5}
    assert controllers.get("ioc_general").defaults == {
        "q11": 12e3,
        "q12": 2e4,
        "q21": 32e6,
        "q22": 12e5,
    }
    assert controllers.get("lyapunov").options["scaling"][0] == "printed"
    assert controllers.get("ioc").options["f_variant"][0] == "paper"


# ---------------------------------------------------------------- saturation


def test_saturation_clips_symmetrically():
    u = np.array([-25.0, -10.0, -3.0, 0.0, 9.99, 10.0, 1e9])
    np.testing.assert_array_equal(
        controllers.saturate(u, 10.0), [-10.0, -10.0, -3.0, 0.0, 9.99, 10.0, 10.0]
    )
    np.testing.assert_array_equal(controllers.saturate(u, np.inf), u)
    per_run = controllers.saturate(np.array([5.0, -5.0, 5.0]), np.array([1.0, 2.0, np.inf]))
    np.testing.assert_array_equal(per_run, [1.0, -2.0, 5.0])


@pytest.mark.parametrize("bound", [0.0, -1.0])
def test_saturation_refuses_non_positive_bound(bound):
    with pytest.raises(ValueError, match="positive"):
        controllers.saturate(np.array([1.0]), bound)


# ---------------------------------------------------------------- LQR baseline


LQR_CASES = [
    (78.4, 1.08, 1e-3, 1e4, 1e2, 1.0),
    (78.4, 1.08, 1e-2, 1.0, 1.0, 0.1),
    (50.0, 2.0, 5e-3, 1e3, 1.0, 10.0),
]


@pytest.mark.parametrize("a, b, Ts, q1, q2, r", LQR_CASES)
def test_lqr_gain_solves_discrete_riccati(a, b, Ts, q1, q2, r):
    K = lqr_gain(a, b, Ts, q1, q2, r)[None, :]
    _, _, Ad, Bd = linearised(Plant(a=a, b=b, Ts=Ts))
    Qc, R = np.diag([q1, q2]), np.array([[r]])
    # Independent solution of the DARE (scipy) and the optimal gain it implies.
    P = scipy.linalg.solve_discrete_are(Ad, Bd, Qc, R)
    K_ref = np.linalg.solve(R + Bd.T @ P @ Bd, Bd.T @ P @ Ad)
    np.testing.assert_allclose(K, K_ref, rtol=1e-8)
    # The cost matrix of this K (closed-loop Lyapunov equation) satisfies the DARE.
    Acl = Ad - Bd @ K
    P_K = scipy.linalg.solve_discrete_lyapunov(Acl.T, Qc + K.T @ R @ K)
    gain = np.linalg.solve(R + Bd.T @ P_K @ Bd, Bd.T @ P_K @ Ad)
    resid = Ad.T @ P_K @ Ad - P_K - Ad.T @ P_K @ Bd @ gain + Qc
    assert np.max(np.abs(resid)) <= 1e-6 * np.max(np.abs(P_K))
    assert np.all(np.abs(np.linalg.eigvals(Acl)) < 1)
    # The open loop is unstable (the upright bar), so the gain does real work.
    assert np.max(np.abs(np.linalg.eigvals(Ad))) > 1


def test_lqr_prepare_groups_per_run_parameters():
    d = controllers.get("lqr")
    n = 4
    p = d.resolve_params({"q1": [1e4, 1e3, 1e4, 1e3]}, n)
    model = _model(**PAPER, n=n)
    prepared = d.prepare(p, model)
    for i, q1 in enumerate([1e4, 1e3, 1e4, 1e3]):
        K = lqr_gain(78.4, 1.08, 1e-3, q1, 1e2, 1.0)
        assert prepared["K1"][i] == pytest.approx(K[0], rel=1e-12)
        assert prepared["K2"][i] == pytest.approx(K[1], rel=1e-12)
    x1, x2 = np.full(n, 0.1), np.full(n, -0.2)
    u = d.law(x1, x2, prepared, model)
    np.testing.assert_allclose(u, -(prepared["K1"] * 0.1 - prepared["K2"] * 0.2), rtol=1e-14)


# ---------------------------------------------------------------- registry


def test_registry_names():
    assert controllers.names() == sorted(
        ["idapbc", "ioc", "ioc_general", "lqr", "lyapunov", "swing_ioc"]
    )
    for name in controllers.names():
        d = controllers.get(name)
        assert d.name == name
        assert d.equation


def test_unknown_controller():
    with pytest.raises(KeyError, match="unknown controller 'pid'"):
        controllers.get("pid")


def test_unknown_parameter_and_option():
    d = controllers.get("ioc")
    with pytest.raises(ValueError, match=r"unknown parameter\(s\) \['k1'\]"):
        d.resolve_params({"k1": 1.0}, 1)
    with pytest.raises(ValueError, match=r"unknown option\(s\) \['scaling'\]"):
        d.resolve_options({"scaling": "ref8"})
    with pytest.raises(ValueError, match="f_variant='typo' not in"):
        d.resolve_options({"f_variant": "typo"})
    assert d.resolve_options(None) == {"f_variant": "paper"}
    assert controllers.get("lqr").resolve_options({}) == {}


def test_parameter_shape_mismatch_names_the_parameter():
    with pytest.raises(ValueError, match="q21"):
        controllers.get("ioc").resolve_params({"q21": [1.0, 2.0, 3.0]}, 2)


def test_duplicate_registration_refused():
    existing = controllers.get("ioc")
    clone = ControllerDef(name="ioc", law=existing.law, defaults={})
    with pytest.raises(ValueError, match="already registered"):
        register(clone)
    assert controllers.get("ioc") is existing


def test_laws_called_directly_refuse_unknown_options():
    x, p = np.array([0.1]), {"q21": np.array([1.0]), "q22": np.array([1.0])}
    with pytest.raises(ValueError, match="f variant"):
        ioc_closed_law(x, x, p, _model(**PAPER, n=1), f_variant="typo")
    with pytest.raises(ValueError, match="f variant"):
        ioc_general_law(x, x, {**p, "q11": x, "q12": x}, _model(**PAPER, n=1), f_variant="typo")
    with pytest.raises(ValueError, match="scaling"):
        lyapunov_law(x, x, {"k1": x, "k2": x}, _model(**PAPER, n=1), scaling="typo")
