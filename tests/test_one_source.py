"""One source per equation: a new nonlinear law written once, in this file, runs through
every simulator path on both backends and through an analysis; the backends agree bit for
bit because they run the same scalar source."""

from __future__ import annotations

import numpy as np
import pytest

from rwp import controllers, sim
from rwp.analyses import roa
from rwp.controllers import registry
from rwp.controllers.registry import ControllerDef
from rwp.jit import HAVE_NUMBA, python, scalar
from rwp.metrics import Band, summarise
from rwp.runs.executors import SerialExecutor

BACKENDS = ["numpy", *(["numba"] if HAVE_NUMBA else [])]


@scalar
def saturating_energy(x1, x2, p):
    """A nonlinear law not of the form G1 x1 + G2 x2 + G3 sin x1: gravity compensation plus
    a damping that weakens with speed, ``u = (a sin x1 + k1 x1 + k2 x2 / (1 + x2^2)) / b``."""
    return (p[0] * np.sin(x1) + p[1] * x1 + p[2] * x2 / (1.0 + x2 * x2)) / p[3]


def _prepare(p, model):
    return model["a"], p["k1"], p["k2"], model["b"]


LAW = ControllerDef(
    name="saturating_energy",
    kernel=saturating_energy,
    prepare=_prepare,
    defaults={"k1": 60.0, "k2": 12.0},
    units={"k1": "rad/s^2 per rad", "k2": "rad/s^2 per rad/s"},
    equation="test law",
)


@pytest.fixture
def registered(monkeypatch):
    """The law registered under its name for the duration of one test."""
    monkeypatch.setitem(registry._REGISTRY, LAW.name, LAW)
    return LAW.name


X0 = np.array([[0.12, 0.0], [-0.3, 1.0], [1.2, 4.0], [0.0, 0.0], [2.5, -6.0]])


def _by_hand(x0, n, a=78.4, b=1.08, Ts=1e-3, U=10.0, k1=60.0, k2=12.0):
    """The law and eq. (4) written out in plain floats (independent of the package)."""
    x1, x2 = float(x0[0]), float(x0[1])
    out = [x1]
    for _ in range(n - 1):
        u = (a * np.sin(x1) + k1 * x1 + k2 * x2 / (1.0 + x2 * x2)) / b
        u = min(max(u, -U), U)
        x1, x2 = Ts * x2 + x1, Ts * a * np.sin(x1) + x2 - Ts * b * u
        out.append(x1)
    return np.array(out)


@pytest.mark.parametrize("backend", BACKENDS)
def test_new_law_euler_trajectories_match_a_hand_loop(registered, backend):
    traj = sim.simulate(registered, X0, 400, u_bound=10.0, backend=backend)
    for i in range(X0.shape[0]):
        np.testing.assert_allclose(traj.x1[i], _by_hand(X0[i], 400), rtol=0, atol=1e-12)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("method", ["euler", "zoh"])
def test_new_law_backends_agree_bit_for_bit(method):
    """Passing the definition itself (no registration needed for the simulators)."""
    a = sim.simulate(LAW, X0, 300, u_bound=10.0, method=method, backend="numpy")
    b = sim.simulate(LAW, X0, 300, u_bound=10.0, method=method, backend="numba")
    for key in ("x1", "x2", "u", "wheel_speed"):
        tol = 0.0 if method == "euler" else 1e-9  # zoh: scipy's DOP853 vs the compiled one
        np.testing.assert_allclose(getattr(a, key), getattr(b, key), rtol=0, atol=tol)


@pytest.mark.parametrize("backend", BACKENDS)
def test_new_law_zoh_is_close_to_euler_at_small_ts(backend):
    plant = {"Ts": 1e-4}
    e = sim.simulate(LAW, X0[:2], 2000, u_bound=10.0, plant=plant, backend=backend)
    z = sim.simulate(LAW, X0[:2], 2000, u_bound=10.0, plant=plant, method="zoh", backend=backend)
    assert np.max(np.abs(e.x1 - z.x1)) < 1e-3
    assert np.max(np.abs(e.x1 - z.x1)) > 0  # two different plant discretisations


@pytest.mark.parametrize("backend", BACKENDS)
def test_new_law_streamed_metrics_equal_summarise(backend):
    bands = [Band(), Band("absolute", 0.01)]
    traj = sim.simulate(LAW, X0, 500, u_bound=10.0, backend="numpy")
    got = sim.simulate(LAW, X0, 500, u_bound=10.0, output="metrics", bands=bands,
                       backend=backend)  # fmt: skip
    for band, cols in zip(bands, got, strict=True):
        expected = summarise(traj, band)
        assert list(cols) == list(expected)
        for key, value in expected.items():
            if value.dtype == object:
                np.testing.assert_array_equal(cols[key], value, err_msg=key)
            else:
                np.testing.assert_allclose(cols[key], value, rtol=1e-12, err_msg=key)


def test_new_law_on_arrays_is_its_own_source():
    P = LAW.pack(LAW.resolve_params(None, 3), {"a": 78.4, "b": 1.08, "Ts": 1e-3}, {})
    x1, x2 = np.array([0.1, -0.2, 1.0]), np.array([0.0, 2.0, -3.0])
    expected = (78.4 * np.sin(x1) + 60.0 * x1 + 12.0 * x2 / (1.0 + x2 * x2)) / 1.08
    np.testing.assert_array_equal(python(saturating_energy)(x1, x2, P.T), expected)


def test_new_law_runs_through_the_roa_analysis(registered):
    config = roa.RoaConfig.model_validate({
        "controllers": [{"label": "new", "law": registered}, {"label": "IOC", "law": "ioc"}],
        "u_bounds": [10.0],
        "grid": {"x1": {"min": -0.6, "max": 0.6, "num": 5},
                 "x2": {"min": -2.0, "max": 2.0, "num": 3}},
        "n_samples": 1500,
    })  # fmt: skip
    grid = roa.basin_grid(config, SerialExecutor())
    new = grid[grid["controller"] == "new"]
    assert len(new) == 15
    assert new["stabilised"].any()
    # the origin's neighbour at rest is held by the new law (hand loop: settles)
    hand = _by_hand(np.array([0.3, 0.0]), 1500)
    row = new[(np.isclose(new["x1"], 0.3)) & (np.isclose(new["x2"], 0.0))]
    assert bool(row["stabilised"].iloc[0]) == bool(abs(hand[-1]) < 0.01)


def test_new_law_is_not_left_registered():
    assert LAW.name not in controllers.names()


@scalar
def _fresh_law(x1, x2, p):
    """A law no other test compiles: ``u = p0 x1 + p1 x2``."""
    return p[0] * x1 + p[1] * x2


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
def test_auto_backend_compiles_only_where_it_pays_and_ignores_the_process_history():
    law = ControllerDef(name="fresh", kernel=_fresh_law, prepare=lambda p, m: (p["k1"], p["k2"]),
                        defaults={"k1": 60.0, "k2": 12.0})  # fmt: skip
    small = sim.prepare(law, [[0.1, 0.0]], 100)
    large = sim.prepare(law, np.zeros((2000, 2)), 1000)
    assert sim.auto_backend(small, "trajectories") == "numpy"  # compiling would cost more
    assert sim.auto_backend(large, "trajectories") == "numba"
    sim.simulate(law, [[0.1, 0.0]], 100, backend="numba")
    sim.simulate(law, [[0.1, 0.0]], 100, backend="numba", output="metrics")
    # compiled now, yet the choice is the same: a result never depends on what ran before
    assert sim.auto_backend(small, "trajectories") == "numpy"
    assert sim.auto_backend(small, "metrics") == "numpy"


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
def test_auto_backend_compiles_a_registered_law_at_any_size():
    small = sim.prepare("ioc", [[0.1, 0.0]], 10)
    assert sim.auto_backend(small, "trajectories") == "numba"  # cached on disk: no compile cost
