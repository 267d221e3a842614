"""The memo of validated setups inside ``rwp.sim.simulate`` (``rwp.sim.single``): the same
results bit for bit as the full path, no confusion between setups, the full path's errors,
and no state shared with a returned array."""

from __future__ import annotations

import numpy as np
import pytest

from rwp import controllers, sim
from rwp.controllers import registry
from rwp.jit import HAVE_NUMBA
from rwp.model import Plant
from rwp.sim import single, stream

BACKENDS = ["numpy", *(["numba"] if HAVE_NUMBA else [])]
FIELDS = ("x1", "x2", "u", "wheel_speed", "Ts", "u_bound", "diverged", "diverged_at")
X0 = [[0.12, 0.0]]
X0_3 = [[0.12, 0.0], [-0.4, 1.5], [1.3, 6.0]]
LAWS = [(name, None) for name in controllers.names()]
LAWS += [(name, {k: v[-1]}) for name in controllers.names()
         for k, v in controllers.get(name).options.items()]  # fmt: skip


def full_path(law, x0, n, backend="numpy", **setup):
    """``simulate``'s full path (every argument checked), without the memo."""
    batch = sim.prepare(law, x0, n, **setup)
    be = sim.resolve_backend(backend)
    if backend == "auto":
        be = sim.auto_backend(batch, "trajectories")
    return stream.to_trajectories(batch, sim.EULER[be][0](batch))


def assert_same(got, ref):
    """Every array of two ``Trajectories`` equal bit for bit (``-0.0`` is not ``0.0``)."""
    for key in FIELDS:
        a, b = getattr(got, key), getattr(ref, key)
        assert a.dtype == b.dtype and a.shape == b.shape, key
        np.testing.assert_array_equal(a, b, err_msg=key)
        assert a.tobytes() == b.tobytes(), key


@pytest.fixture
def memo():
    """An empty memo; its statistics tell which calls it served."""
    single.validated_setup.cache_clear()
    yield single.validated_setup
    single.validated_setup.cache_clear()


@pytest.mark.parametrize("backend", ["auto", *BACKENDS])
@pytest.mark.parametrize(("name", "opts"), LAWS, ids=[f"{n}-{o}" for n, o in LAWS])
def test_memo_gives_the_full_path_bit_for_bit(memo, name, opts, backend):
    setup = {"options": opts, "u_bound": 10.0}
    for x0 in (X0, X0_3, [0.3, -2.0]):
        first = sim.simulate(name, x0, 300, backend=backend, **setup)
        again = sim.simulate(name, x0, 300, backend=backend, **setup)
        ref = full_path(name, x0, 300, backend=backend, **setup)
        assert_same(first, ref)
        assert_same(again, ref)
        assert_same(again, full_path(name, x0, 300, backend="numpy", **setup))
    assert memo.cache_info().hits >= 3  # the second call of each shape came from the memo


def test_memo_serves_every_scalar_argument(memo):
    setup = {
        "params": {"q21": 2e7, "q22": np.float64(1.0e6)},
        "options": {"f_variant": "appendix"},
        "plant": Plant(a=70.0, Ts=2e-3),
        "design": {"b": 1.2},
        "u_bound": np.float32(8.5),
        "wheel_speed0": 3,
        "divergence_threshold": 1e3,
    }
    for _ in range(3):
        got = sim.simulate("ioc", X0_3, np.int64(400), **setup)
        assert_same(got, full_path("ioc", X0_3, 400, backend="auto", **setup))
    assert memo.cache_info().hits == 2 and memo.cache_info().misses == 1


@pytest.mark.parametrize(
    ("change"),
    [
        {"params": {"q21": 5e6}},
        {"params": {"q22": 2e6}},
        {"u_bound": 3.0},
        {"u_bound": np.inf},
        {"wheel_speed0": 5.0},
        {"wheel_speed0": -0.0},  # the same float as 0.0 to ==, not bit for bit
        {"plant": {"Ts": 2e-3}},
        {"plant": Plant(b=1.3)},
        {"design": {"a": 70.0}},
        {"options": {"f_variant": "appendix"}},
        {"divergence_threshold": 0.01},
    ],
    ids=lambda c: repr(c),
)
@pytest.mark.parametrize("backend", BACKENDS)
def test_memo_does_not_confuse_setups(memo, change, backend):
    base = {"params": {"q21": 32e6}, "u_bound": 10.0, "wheel_speed0": 0.0}
    x0 = [[0.05, 0.3]]  # inside the bound at first: q21 changes the input
    before = sim.simulate("ioc", x0, 500, backend=backend, **base)
    assert_same(before, full_path("ioc", x0, 500, backend=backend, **base))
    changed = sim.simulate("ioc", x0, 500, backend=backend, **{**base, **change})
    assert_same(changed, full_path("ioc", x0, 500, backend=backend, **{**base, **change}))
    different = [k for k in FIELDS if not np.array_equal(getattr(before, k), getattr(changed, k))]
    assert different or change == {"wheel_speed0": -0.0}
    if change == {"wheel_speed0": -0.0}:
        assert np.signbit(changed.wheel_speed[0, 0]) and not np.signbit(before.wheel_speed[0, 0])
    assert_same(sim.simulate("ioc", x0, 500, backend=backend, **base), before)


def test_memo_does_not_confuse_horizons_runs_laws_or_backends(memo):
    a = sim.simulate("ioc", X0, 300, u_bound=10.0)
    assert sim.simulate("ioc", X0, 301, u_bound=10.0).n_samples == 301
    assert sim.simulate("ioc", X0 * 2, 300, u_bound=10.0).n_runs == 2
    assert_same(sim.simulate("ioc_general", X0, 300, u_bound=10.0),
                full_path("ioc_general", X0, 300, u_bound=10.0))  # fmt: skip
    assert_same(sim.simulate("ioc", X0, 300, u_bound=10.0, backend="numpy"), a)
    assert_same(sim.simulate("ioc", X0, 300, u_bound=10.0), a)


def test_a_law_registered_again_under_its_name_is_followed(memo, monkeypatch):
    """The memo keys the registered definition, not only its name."""
    ioc = controllers.get("ioc")
    before = sim.simulate("ioc", X0, 300, u_bound=10.0)
    other = controllers.get("lqr")
    monkeypatch.setitem(registry._REGISTRY, "ioc", other)
    assert_same(sim.simulate("ioc", X0, 300, u_bound=10.0),
                full_path(other, X0, 300, u_bound=10.0))  # fmt: skip
    monkeypatch.setitem(registry._REGISTRY, "ioc", ioc)
    assert_same(sim.simulate("ioc", X0, 300, u_bound=10.0), before)
    monkeypatch.delitem(registry._REGISTRY, "ioc")
    with pytest.raises(KeyError, match="unknown controller 'ioc'"):
        sim.simulate("ioc", X0, 300, u_bound=10.0)


@pytest.mark.parametrize("backend", BACKENDS)
def test_errors_after_a_memoised_call(memo, backend):
    sim.simulate("ioc", X0, 300, u_bound=10.0, backend=backend)
    sim.simulate("ioc", X0, 300, u_bound=10.0, backend=backend)
    assert memo.cache_info().hits == 1
    for x0 in ([[0.1, 0.0, 0.0]], [0.1], [[[0.1, 0.0]]]):
        with pytest.raises(ValueError, match="x0 must have shape"):
            sim.simulate("ioc", x0, 300, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="unknown parameter"):
        sim.simulate("ioc", X0, 300, params={"q23": 1.0}, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="unknown option"):
        sim.simulate("ioc", X0, 300, options={"nope": "x"}, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="u_bound must be positive"):
        sim.simulate("ioc", X0, 300, u_bound=-1.0, backend=backend)
    with pytest.raises(ValueError, match="u_bound must be positive"):
        sim.simulate("ioc", X0, 300, u_bound=np.nan, backend=backend)
    with pytest.raises(ValueError, match="n_samples must be a positive integer"):
        sim.simulate("ioc", X0, 0, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="plant: unknown constant"):
        sim.simulate("ioc", X0, 300, plant={"d": 1.0}, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="plant.Ts must be positive"):
        sim.simulate("ioc", X0, 300, plant={"Ts": 0.0}, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="design.b must be finite"):
        sim.simulate("ioc", X0, 300, design={"b": np.inf}, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="divergence_threshold must be positive"):
        sim.simulate("ioc", X0, 300, divergence_threshold=0.0, u_bound=10.0, backend=backend)
    with pytest.raises(KeyError, match="unknown controller"):
        sim.simulate("iocc", X0, 300, u_bound=10.0, backend=backend)
    with pytest.raises(ValueError, match="backend must be one of"):
        sim.simulate("ioc", X0, 300, u_bound=10.0, backend="fortran")
    # a non-finite initial state, or one beyond a turn, is refused after a memoised call
    # as on the full path (as the spec loader refuses it)
    for bad, match in (([[np.nan, 0.0]], "not finite"), ([[76.0, 0.0]], "beyond one turn")):
        with pytest.raises(ValueError, match=match):
            sim.simulate("ioc", bad, 300, u_bound=10.0, backend=backend)
        with pytest.raises(ValueError, match=match):
            full_path("ioc", bad, 300, backend=backend, u_bound=10.0)
    assert_same(sim.simulate("ioc", X0, 300, u_bound=10.0, backend=backend),
                full_path("ioc", X0, 300, backend=backend, u_bound=10.0))  # fmt: skip


@pytest.mark.parametrize("backend", BACKENDS)
def test_mutating_a_result_or_the_arguments_does_not_reach_the_memo(memo, backend):
    params = {"q21": 2e7}
    x0 = np.array(X0_3)
    ref = full_path("ioc", x0, 300, backend=backend, params=params, u_bound=10.0)
    got = sim.simulate("ioc", x0, 300, backend=backend, params=params, u_bound=10.0)
    for key in FIELDS:
        arr = getattr(got, key)
        arr[...] = np.asarray(7).astype(arr.dtype)
    x0[...] = 0.5
    again = sim.simulate("ioc", X0_3, 300, backend=backend, params=params, u_bound=10.0)
    assert memo.cache_info().hits == 1
    assert_same(again, ref)
    assert not any(np.shares_memory(getattr(again, k), getattr(got, k)) for k in FIELDS)
    params["q21"] = 5e6
    setup = {"backend": backend, "params": params, "u_bound": 10.0}
    assert_same(sim.simulate("ioc", X0_3, 300, **setup), full_path("ioc", X0_3, 300, **setup))


@pytest.mark.parametrize("backend", BACKENDS)
def test_array_valued_arguments_take_the_full_path(memo, backend):
    q21 = np.array([2e7, 3.2e7, 5e6])
    setup = {"params": {"q21": q21}, "u_bound": np.array([10.0, 5.0, np.inf])}
    got = sim.simulate("ioc", X0_3, 300, backend=backend, **setup)
    assert memo.cache_info().currsize == 0
    assert_same(got, full_path("ioc", X0_3, 300, backend=backend, **setup))
    for i in range(3):
        one = sim.simulate("ioc", [X0_3[i]], 300, backend=backend, params={"q21": q21[i]},
                           u_bound=setup["u_bound"][i])  # fmt: skip
        for key in ("x1", "x2", "u", "wheel_speed", "diverged_at"):
            np.testing.assert_array_equal(getattr(one, key)[0], getattr(got, key)[i])
    law = controllers.get("ioc")
    assert_same(sim.simulate(law, X0, 300, u_bound=10.0, backend=backend),
                full_path("ioc", X0, 300, backend=backend, u_bound=10.0))  # fmt: skip
    assert memo.cache_info().currsize == 3  # the three single runs only


def test_the_memo_is_bounded(memo):
    for i in range(single.MEMO_SIZE + 5):
        sim.simulate("lqr", X0, 2, params={"q1": 1e4 + i})
    assert memo.cache_info().currsize == single.MEMO_SIZE
