"""Batch simulator: agreement with per-run loops, the linear closed loop, divergence, wheel."""

from __future__ import annotations

import numpy as np
import pytest

from rwp.metrics import summarise
from rwp.model import Plant, linearised
from tests.numpy_sim import simulate

A, B, C, TS = 78.4, 1.08, 198.0, 1e-3


def loop_ioc(x0, n, q21, q22, U, a=A, b=B, Ts=TS, design_b=None, variant="paper"):
    """Plain scalar loop of Eq. (4) under Eq. (33), written independently of the simulator."""
    bd = b if design_b is None else design_b
    x1, x2, u = np.zeros(n), np.zeros(n), np.zeros(n)
    x1[0], x2[0] = x0
    for k in range(n):
        f1 = (Ts * a if variant == "appendix" else Ts) * x2[k] + x1[k]
        f2 = Ts * a * np.sin(x1[k]) + x2[k]
        v = Ts * bd * (q21 * f1 + q22 * f2) / (1 + 0.5 * q22 * (Ts * bd) ** 2)
        u[k] = min(max(v, -U), U)
        if k + 1 < n:
            x1[k + 1] = Ts * x2[k] + x1[k]
            x2[k + 1] = Ts * a * np.sin(x1[k]) + x2[k] - Ts * b * u[k]
    return x1, x2, u


def test_sample_convention_matches_hand_loop():
    traj = simulate("ioc", [0.1, -0.5], 300, params={"q21": 2e7, "q22": 1.2e6}, u_bound=10.0)
    x1, x2, u = loop_ioc((0.1, -0.5), 300, 2e7, 1.2e6, 10.0)
    assert traj.x1[0, 0] == 0.1 and traj.x2[0, 0] == -0.5
    np.testing.assert_allclose(traj.x1[0], x1, rtol=1e-12, atol=1e-15)
    np.testing.assert_allclose(traj.x2[0], x2, rtol=1e-12, atol=1e-13)
    np.testing.assert_allclose(traj.u[0], u, rtol=1e-12, atol=1e-12)
    np.testing.assert_allclose(traj.time()[0], np.arange(300) * 1e-3, rtol=1e-15)


def test_batch_equals_per_run(rng):
    n = 6
    x0 = np.column_stack([rng.uniform(-0.13, 0.13, n), rng.uniform(-0.5, 0.5, n)])
    q21 = rng.uniform(5e6, 4e7, n)
    bound = np.array([10.0, np.inf, 5.0, 10.0, 20.0, np.inf])
    batch = simulate("ioc", x0, 400, params={"q21": q21}, u_bound=bound)
    for i in range(n):
        solo = simulate("ioc", x0[i], 400, params={"q21": q21[i]}, u_bound=bound[i])
        for name in ("x1", "x2", "u", "wheel_speed"):
            np.testing.assert_array_equal(getattr(batch, name)[i], getattr(solo, name)[0])
        x1, _, u = loop_ioc(x0[i], 400, q21[i], 12e5, bound[i])
        np.testing.assert_allclose(batch.x1[i], x1, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(batch.u[i], u, rtol=1e-9, atol=1e-10)


@pytest.mark.parametrize("name", ["lyapunov", "idapbc", "lqr", "ioc_general"])
def test_batch_equals_per_run_other_laws(name):
    x0 = np.array([[0.12, 0.0], [-0.05, 0.3], [0.02, -1.0]])
    opts = {"scaling": "ref8"} if name in ("lyapunov", "idapbc") else None
    batch = simulate(name, x0, 250, options=opts, u_bound=[10.0, np.inf, 3.0])
    for i, U in enumerate([10.0, np.inf, 3.0]):
        solo = simulate(name, x0[i], 250, options=opts, u_bound=U)
        np.testing.assert_array_equal(batch.x1[i], solo.x1[0])
        np.testing.assert_array_equal(batch.u[i], solo.u[0])


def _closed_loop_matrix(name, plant):
    """``Ad_cl`` of the linear closed loop, u = -K x, from hand gains of each law."""
    a, b, Ts = plant.a, plant.b, plant.Ts
    if name == "ioc":  # Eq. (33) with sin x1 -> x1 and the paper's f
        q21, q22 = 32e6, 12e5
        c = Ts * b / (1 + 0.5 * q22 * (Ts * b) ** 2)
        K = -c * np.array([q21 + q22 * Ts * a, q21 * Ts + q22])
    elif name == "lyapunov":  # Eq. (34), ref. [8] scaling
        K = -np.array([(3500.0 + 2 * a) / b, 135.0 / b])
    elif name == "idapbc":  # Eq. (35), ref. [8] scaling
        K = -np.array([(3500.0 + a) / b, 135.0 / b])
    else:
        raise AssertionError(name)
    _, _, Ad, Bd = linearised(plant)
    return Ad - Bd @ K[None, :]


@pytest.mark.parametrize("name", ["ioc", "lyapunov", "idapbc"])
def test_small_angle_matches_linear_discrete_solution(name):
    plant = Plant()
    x0 = np.array([1e-6, -2e-6])
    n = 600
    opts = {"scaling": "ref8"} if name != "ioc" else None
    traj = simulate(name, x0, n, options=opts, u_bound=np.inf)
    Acl = _closed_loop_matrix(name, plant)
    expected = np.empty((n, 2))
    x = x0.copy()
    for k in range(n):
        expected[k] = x
        x = Acl @ x
    # Neglected: sin x1 - x1 ~ x1^3/6, relatively 1e-13 of the state here.
    np.testing.assert_allclose(traj.x1[0], expected[:, 0], rtol=0, atol=1e-9 * 1e-6)
    np.testing.assert_allclose(traj.x2[0], expected[:, 1], rtol=0, atol=1e-9 * 1e-4)
    assert np.max(np.abs(np.linalg.eigvals(Acl))) < 1
    assert abs(traj.x1[0, -1]) < abs(x0[0])


def test_lqr_small_angle_matches_linear_solution():
    from rwp.controllers.lqr import lqr_gain

    plant = Plant()
    K = lqr_gain(plant.a, plant.b, plant.Ts, 1e4, 1e2, 1.0)
    _, _, Ad, Bd = linearised(plant)
    Acl = Ad - Bd @ K[None, :]
    x0 = np.array([1e-6, 0.0])
    traj = simulate("lqr", x0, 500, u_bound=np.inf)
    xs = [x0]
    for _ in range(499):
        xs.append(Acl @ xs[-1])
    xs = np.array(xs)
    np.testing.assert_allclose(traj.x1[0], xs[:, 0], rtol=0, atol=1e-15)
    np.testing.assert_allclose(traj.u[0], -(xs @ K), rtol=0, atol=1e-12)


def test_divergence_flagged_per_run_without_exception():
    # Eq. (34) as printed (1/(Ts b)) unsaturated diverges; the same law bounded at 10 in
    # the same batch, and the run at the origin, are unaffected.
    x0 = np.array([[0.12, 0.0], [0.12, 0.0], [0.0, 0.0]])
    bound = np.array([np.inf, 10.0, np.inf])
    traj = simulate("lyapunov", x0, 500, options={"scaling": "printed"}, u_bound=bound)
    assert traj.diverged.tolist() == [True, False, False]
    k = traj.diverged_at[0]
    assert k > 0 and traj.diverged_at[1] == -1 and traj.diverged_at[2] == -1
    assert np.all(np.isfinite(traj.x1[0, :k])) and np.all(np.isnan(traj.x1[0, k:]))
    assert np.all(np.isnan(traj.wheel_speed[0, k:]))
    for i in (1, 2):
        solo = simulate("lyapunov", x0[i], 500, options={"scaling": "printed"}, u_bound=bound[i])
        np.testing.assert_array_equal(traj.x1[i], solo.x1[0])
    np.testing.assert_array_equal(traj.x1[2], 0.0)
    m = summarise(traj)
    assert m["diverged"].tolist() == [True, False, False]
    assert not m["settled"][0] and m["fell"][0]
    assert m["outcome"].tolist()[0] == "diverged"
    # a diverged run has no overshoot (NaN, "not defined"); every other value is a number
    assert np.isnan(m["overshoot_pct"][0]) and not np.isnan(m["overshoot_pct"][1:]).any()
    for key, col in m.items():
        if key not in ("outcome", "overshoot_pct"):
            assert not np.any(np.isnan(np.asarray(col, dtype=float))), key


def test_ref8_scaling_unsaturated_is_stable_printed_is_not():
    x0 = [0.12, 0.0]
    printed = simulate("lyapunov", x0, 1000, options={"scaling": "printed"}, u_bound=np.inf)
    ref8 = simulate("lyapunov", x0, 1000, options={"scaling": "ref8"}, u_bound=np.inf)
    assert printed.diverged[0] and not ref8.diverged[0]
    assert abs(ref8.x1[0, -1]) < 1e-6
    ida = simulate("idapbc", x0, 1000, options={"scaling": "printed"}, u_bound=np.inf)
    assert ida.diverged[0]


def test_nonfinite_initial_state_is_diverged_at_zero():
    # simulate() refuses a non-finite x0 (tests/test_simulate_refusals.py); the driver
    # itself, given one in a batch, marks the run diverged at sample 0
    from rwp.sim import euler_numpy, prepare
    from rwp.sim.batch import Batch
    from rwp.sim.stream import to_trajectories

    ok = prepare("ioc", [[0.0, 0.0], [0.1, 0.0]], 50, u_bound=np.inf)
    x0 = np.array([[np.nan, 0.0], [0.1, 0.0]])
    batch = Batch(ok.law, x0, ok.P, ok.K, ok.n_samples, ok.threshold)
    traj = to_trajectories(batch, euler_numpy.trajectories(batch))
    assert traj.diverged.tolist() == [True, False]
    assert traj.diverged_at.tolist() == [0, -1]
    assert np.all(np.isfinite(traj.x1[1]))


def test_wheel_speed_is_ts_c_cumsum_u():
    traj = simulate("ioc", [[0.1, 0.0], [-0.05, 0.2]], 700, u_bound=10.0, wheel_speed0=[0.0, 3.0])
    for i, w0 in enumerate([0.0, 3.0]):
        expected = w0 + TS * C * np.concatenate([[0.0], np.cumsum(traj.u[i, :-1])])
        np.testing.assert_allclose(traj.wheel_speed[i], expected, rtol=1e-12, atol=1e-10)
    # The wheel does not return to zero: a net impulse is needed to bring the bar up.
    assert abs(traj.wheel_speed[0, -1]) > 1.0


def test_per_run_plant_parameters():
    plants = [Plant(), Plant(a=60.0, b=1.5, c=100.0, Ts=2e-3), Plant(a=90.0, b=0.9, Ts=5e-4)]
    batch = simulate(
        "ioc",
        np.tile([0.1, 0.0], (3, 1)),
        400,
        plant={k: [getattr(p, k) for p in plants] for k in ("a", "b", "c", "Ts")},
        u_bound=10.0,
    )
    for i, p in enumerate(plants):
        solo = simulate("ioc", [0.1, 0.0], 400, plant=p, u_bound=10.0)
        np.testing.assert_array_equal(batch.x1[i], solo.x1[0])
        np.testing.assert_array_equal(batch.wheel_speed[i], solo.wheel_speed[0])
        x1, _, u = loop_ioc((0.1, 0.0), 400, 32e6, 12e5, 10.0, a=p.a, b=p.b, Ts=p.Ts)
        np.testing.assert_allclose(batch.x1[i], x1, rtol=1e-10, atol=1e-14)
        np.testing.assert_allclose(batch.time()[i], np.arange(400) * p.Ts, rtol=1e-14)
    np.testing.assert_array_equal(batch.Ts, [p.Ts for p in plants])


def test_design_model_differs_from_plant():
    # Controller designed for b = 1.3, plant has b = 1.08 (robustness setups).
    traj = simulate("ioc", [0.1, 0.0], 500, design={"b": 1.3}, u_bound=10.0)
    x1, _, u = loop_ioc((0.1, 0.0), 500, 32e6, 12e5, 10.0, design_b=1.3)
    np.testing.assert_allclose(traj.x1[0], x1, rtol=1e-10, atol=1e-14)
    np.testing.assert_allclose(traj.u[0], u, rtol=1e-9, atol=1e-10)
    nominal = simulate("ioc", [0.1, 0.0], 500, u_bound=10.0)
    same = simulate("ioc", [0.1, 0.0], 500, design={"a": A, "b": B, "Ts": TS}, u_bound=10.0)
    np.testing.assert_array_equal(nominal.x1, same.x1)
    assert np.max(np.abs(traj.x1 - nominal.x1)) > 1e-6


@pytest.mark.parametrize(
    "kwargs, match",
    [
        ({"n_samples": 0}, "n_samples"),
        ({"n_samples": 2.5}, "n_samples"),
        ({"x0": [[0.1, 0.0, 0.0]]}, "x0"),
        ({"x0": np.zeros((2, 2, 2))}, "x0"),
        ({"design": {"b": np.nan}}, "design.b"),
        ({"plant": {"a": np.inf}}, "plant.a"),
        ({"u_bound": 0.0}, "u_bound"),
        ({"u_bound": [10.0, 10.0, 10.0]}, "u_bound"),
        ({"design": {"c": 1.0}}, "design"),
        ({"plant": {"d": 1.0}}, "plant"),
        ({"plant": {"Ts": -1e-3}}, "plant.Ts"),
        ({"params": {"q21": [1.0, 2.0, 3.0]}}, "q21"),
        ({"options": {"f_variant": "typo"}}, "f_variant"),
    ],
)
def test_bad_arguments_raise_named_errors(kwargs, match):
    args = {"x0": [[0.1, 0.0], [0.0, 0.0]], "n_samples": 10}
    args.update(kwargs)
    x0, n = args.pop("x0"), args.pop("n_samples")
    with pytest.raises(ValueError, match=match):
        simulate("ioc", x0, n, **args)


def test_single_sample_run():
    traj = simulate("ioc", [0.1, 0.0], 1, u_bound=10.0)
    assert traj.x1.shape == (1, 1) and traj.u.shape == (1, 1)
    assert np.isfinite(traj.u[0, 0]) and abs(traj.u[0, 0]) <= 10.0


def test_appendix_variant_unsaturated_diverges_as_its_linear_loop_predicts():
    # Appendix 1's f (Ts a x2 + x1) puts a closed-loop eigenvalue of the linearised loop
    # outside the unit circle (near -1.54); eq. (6)'s f gives two stable real eigenvalues.
    plant = Plant()
    a, b, Ts = plant.a, plant.b, plant.Ts
    q21, q22 = 32e6, 12e5
    c = Ts * b / (1 + 0.5 * q22 * (Ts * b) ** 2)
    _, _, Ad, Bd = linearised(plant)
    for variant, f1_gain, unstable in (("paper", Ts, False), ("appendix", Ts * a, True)):
        K = -c * np.array([q21 + q22 * Ts * a, q21 * f1_gain + q22])
        rho = np.max(np.abs(np.linalg.eigvals(Ad - Bd @ K[None, :])))
        traj = simulate("ioc", [0.12, 0.0], 1000, options={"f_variant": variant}, u_bound=np.inf)
        assert (rho > 1) == unstable
        assert bool(traj.diverged[0]) == unstable


def test_trajectories_repr_is_one_short_line():
    """A sweep's repr does not print its samples."""
    from tests.numpy_sim import simulate as simulate_numpy

    traj = simulate_numpy("ioc", [[0.1, 0.0], [1.3, 0.0]], 1000)
    text = repr(traj)
    assert "\n" not in text and len(text) < 200
    assert "2 runs x 1000 samples" in text and "|u| <= [10.0]" in text


def test_default_bound_is_the_papers_and_unbounded_only_when_asked():
    """One default everywhere: |u| <= 10 (rwp.paper.U_BOUND, the specs' default)."""
    from rwp import paper, sim

    x0 = [np.radians(76.0), 0.0]
    for backend in ("numpy", "auto"):
        traj = sim.simulate("ioc", x0, 1000, backend=backend)
        assert np.nanmax(np.abs(traj.u)) <= paper.U_BOUND
        np.testing.assert_array_equal(traj.u_bound, [paper.U_BOUND])
    free = sim.simulate("ioc", x0, 1000, u_bound=None, backend="numpy")
    inf = sim.simulate("ioc", x0, 1000, u_bound=np.inf, backend="numpy")
    assert np.nanmax(np.abs(free.u)) > 1000 * paper.U_BOUND
    np.testing.assert_array_equal(free.u, inf.u)
