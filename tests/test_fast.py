"""rwp.sim: every law's compiled kernel equals its Python source on arrays, and
the numba and numpy paths agree with the numpy backend of rwp.sim.simulate and rwp.metrics.summarise
(bit for bit), divergence and saturation included."""

from __future__ import annotations

import numpy as np
import pytest

from rwp import controllers, sim
from rwp.jit import HAVE_NUMBA, python
from rwp.metrics import Band, summarise
from rwp.sim import stream
from rwp.sim.warm import warm
from tests import numpy_sim as fast
from tests.numpy_sim import simulate

if HAVE_NUMBA:
    from rwp.sim import euler_numba

BACKENDS = ["numpy", *(["numba"] if HAVE_NUMBA else [])]
RTOL = 1e-12
DEG = np.pi / 180


def _close(x, y, rtol=RTOL):
    """Equal NaN/inf pattern, and finite values within rtol of the run's magnitude.

    The absolute part is ``rtol * max |y|`` per run: the laws are evaluated in gain form,
    whose rounding differs from the printed form's by a few ulps of the largest terms.
    """
    x, y = np.asarray(x, dtype=float), np.asarray(y, dtype=float)
    assert x.shape == y.shape
    np.testing.assert_array_equal(np.isnan(x), np.isnan(y))
    np.testing.assert_array_equal(np.isinf(x), np.isinf(y))
    np.testing.assert_array_equal(x[np.isinf(x)], y[np.isinf(y)])
    fin = np.isfinite(y)
    mag = np.where(fin, np.abs(y), 0.0)
    scale = np.max(mag, axis=-1, keepdims=True) if y.ndim else mag
    err = np.abs(np.where(fin, x, 0.0) - np.where(fin, y, 0.0))
    assert np.all(err <= rtol * scale), float(np.max(err / np.maximum(scale, 1e-300)))


# ----------------------------------------------------------------------------- gains


def _option_sets(name):
    d = controllers.get(name)
    if not d.options:
        return [{}]
    ((key, values),) = d.options.items()
    return [{key: v} for v in values]


LAW_CASES = [(name, opts) for name in controllers.names() for opts in _option_sets(name)]


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize(("name", "opts"), LAW_CASES, ids=[f"{n}-{o}" for n, o in LAW_CASES])
def test_compiled_law_equals_its_python_source_on_arrays(name, opts):
    """One source: the compiled scalar law and its Python source on arrays agree exactly."""
    rng = np.random.default_rng(7)
    n = 400
    d = controllers.get(name)
    params = {k: v * rng.uniform(0.5, 2.0, n) for k, v in d.defaults.items()}
    model = {
        "a": rng.uniform(50, 100, n),
        "b": rng.uniform(0.5, 2.0, n),
        "Ts": rng.choice([1e-4, 1e-3, 1e-2], n),
    }
    P = d.pack(d.resolve_params(params, n), model, d.resolve_options(opts))
    x1 = rng.uniform(-3, 3, n)
    x2 = rng.uniform(-20, 20, n)
    on_arrays = python(d.kernel)(x1, x2, P.T)
    compiled = np.array([d.kernel(x1[i], x2[i], euler_numba.row(P, i)) for i in range(n)])
    np.testing.assert_array_equal(compiled, on_arrays)
    np.testing.assert_array_equal(d.law(x1, x2, d.resolve_params(params, n), model, **opts),
                                  on_arrays)  # fmt: skip


# ----------------------------------------------------------------------------- simulation

SIM_CASES = {
    # saturated at 10 from ref. [8]'s 0.12 rad and the paper's 76 deg (falls), per-run bound
    "ioc-saturated": dict(
        controller="ioc",
        x0=[[0.12, 0.0], [76 * DEG, 0.0], [-0.05, 0.4], [0.0, 0.0]],
        u_bound=[10.0, 10.0, 5.0, 10.0],
    ),
    # Appendix 1's f unsaturated diverges
    "ioc-appendix": dict(
        controller="ioc", x0=[[0.12, 0.0]], options={"f_variant": "appendix"}, u_bound=np.inf
    ),
    # printed 1/(Ts b) scaling diverges unsaturated
    "lyapunov-printed": dict(controller="lyapunov", x0=[[0.12, 0.0], [-0.3, 1.0]], u_bound=np.inf),
    "idapbc-ref8": dict(
        controller="idapbc",
        x0=[[0.12, 0.0], [0.5, -1.0]],
        options={"scaling": "ref8"},
        u_bound=10.0,
    ),  # fmt: skip
    "ioc_general": dict(controller="ioc_general", x0=[[0.12, 0.0], [0.2, 0.1]], u_bound=10.0),
    "lqr-mismatch": dict(
        controller="lqr",
        x0=[[0.12, 0.0], [0.1, 0.0], [0.3, 0.0]],
        plant={"a": [78.4, 90.0, 78.4], "b": 1.08, "c": 198.0, "Ts": [1e-3, 1e-3, 5e-3]},
        design={"a": 78.4},
        u_bound=np.inf,
    ),
    # initial states beyond a low divergence threshold (diverged at sample 0; simulate()
    # refuses non-finite ones), and the threshold crossed mid-run
    "diverged-at-start-and-threshold": dict(
        controller="ioc",
        x0=[[6.0, 0.0], [0.1, 7.0], [-6.2, 0.0], [1.4, 3.0], [0.12, 0.0]],
        u_bound=10.0,
        divergence_threshold=5.0,
    ),
    "swept-q": dict(
        controller="ioc",
        x0=[[0.12, 0.0]] * 6,
        params={"q21": np.linspace(5e6, 60e6, 6), "q22": 1.2e6},
        u_bound=10.0,
    ),
}


#: Laws that diverge unsaturated, held by the bound: the loop amplifies rounding, so a
#: last-bit change anywhere (the gain form, or x0 moved by one ulp) grows to visible size.
SENSITIVE_CASES = {
    "idapbc-printed-saturated": dict(
        controller="idapbc", x0=[[0.12, 0.0]], u_bound=10.0, wheel_speed0=3.0
    ),
    "ioc-appendix-saturated": dict(
        controller="ioc", x0=[[0.12, 0.0]], options={"f_variant": "appendix"}, u_bound=10.0
    ),
}


def _sim_kwargs(case):
    kw = dict(SIM_CASES.get(case) or SENSITIVE_CASES[case])
    controller, x0 = kw.pop("controller"), np.asarray(kw.pop("x0"), dtype=float)
    return controller, x0, kw


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", sorted(SIM_CASES))
@pytest.mark.parametrize("n_samples", [1, 2, 1000])
def test_trajectories_agree_with_simulate(case, backend, n_samples):
    controller, x0, kw = _sim_kwargs(case)
    ref = simulate(controller, x0, n_samples, **kw)
    got = sim.simulate(controller, x0, n_samples, backend=backend, **kw)
    np.testing.assert_array_equal(got.diverged, ref.diverged)
    np.testing.assert_array_equal(got.diverged_at, ref.diverged_at)
    np.testing.assert_array_equal(got.Ts, ref.Ts)
    np.testing.assert_array_equal(got.u_bound, ref.u_bound)
    for key in ("x1", "x2", "u", "wheel_speed"):
        _close(getattr(got, key), getattr(ref, key))


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", sorted(SENSITIVE_CASES))
def test_rounding_sensitive_loops_differ_only_as_much_as_one_ulp_of_x0(case, backend):
    """Equal to rounding while the loop is unsaturated-stable (first 200 samples); over the
    whole run no further from ``simulate`` than ``simulate`` is from itself with x0 moved
    by one ulp."""
    controller, x0, kw = _sim_kwargs(case)
    ref = simulate(controller, x0, 1000, **kw)
    ulp = simulate(controller, np.nextafter(x0, np.inf), 1000, **kw)
    got = sim.simulate(controller, x0, 1000, backend=backend, **kw)
    for key in ("x1", "x2", "u", "wheel_speed"):
        g, r, e = getattr(got, key), getattr(ref, key), getattr(ulp, key)
        _close(g[:, :200], r[:, :200])
        assert np.max(np.abs(g - r)) <= 4 * np.max(np.abs(e - r)), key
    assert np.max(np.abs(ulp.x1 - ref.x1)) > 1e-8  # the loop really is sensitive


def test_cases_exercise_divergence_and_saturation():
    """The agreement cases above are not vacuous: they contain divergences and saturation."""
    diverged = saturated = 0
    for case in SIM_CASES:
        controller, x0, kw = _sim_kwargs(case)
        ref = simulate(controller, x0, 1000, **kw)
        diverged += int(np.sum(ref.diverged_at > 0))
        peak_u = np.max(np.where(np.isfinite(ref.u), np.abs(ref.u), 0.0), axis=1)
        saturated += int(np.sum(peak_u == ref.u_bound))
    assert diverged >= 4 and saturated >= 8


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("case", sorted(SIM_CASES | SENSITIVE_CASES))
def test_numba_and_numpy_paths_agree(case):
    """Both paths do the same IEEE operations in the same order (sin from libm / numpy):
    equal bit for bit, the rounding-sensitive loops included."""
    controller, x0, kw = _sim_kwargs(case)
    a = sim.simulate(controller, x0, 1000, backend="numba", **kw)
    b = sim.simulate(controller, x0, 1000, backend="numpy", **kw)
    np.testing.assert_array_equal(a.diverged_at, b.diverged_at)
    for key in ("x1", "x2", "u", "wheel_speed"):
        np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("serial_below", [0, 10**12])
def test_serial_and_parallel_kernels_agree(monkeypatch, serial_below):
    controller, x0, kw = _sim_kwargs("ioc-saturated")
    x0 = np.repeat(x0, 50, axis=0)
    kw["u_bound"] = np.repeat(kw["u_bound"], 50)
    ref = simulate(controller, x0, 300, **kw)
    monkeypatch.setattr(euler_numba, "SERIAL_BELOW", serial_below)
    got = sim.simulate(controller, x0, 300, backend="numba", **kw)
    np.testing.assert_array_equal(got.x1, ref.x1)
    m = fast.simulate_metrics(controller, x0, 300, backend="numba", **kw)
    np.testing.assert_array_equal(m["settling_samples"], summarise(ref)["settling_samples"])


# ----------------------------------------------------------------------------- metrics

INT_OR_BOOL = ("settling_samples", "settled", "fell", "diverged", "outcome")
BANDS = [
    (Band(), Band()),
    (Band("absolute", 0.005), Band("absolute", 0.05)),
    (Band("relative", 0.1), Band("relative", 0.3)),
]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", sorted(SIM_CASES))
@pytest.mark.parametrize("bands", range(len(BANDS)))
def test_metrics_only_match_summarise(case, backend, bands):
    band, x2_band = BANDS[bands]
    controller, x0, kw = _sim_kwargs(case)
    for n_samples in (1, 1000):
        expected = summarise(simulate(controller, x0, n_samples, **kw), band, x2_band)
        got = fast.simulate_metrics(
            controller, x0, n_samples, band=band, x2_band=x2_band, backend=backend, **kw
        )
        assert list(got) == list(expected)
        for key, value in expected.items():
            assert got[key].shape == value.shape and got[key].dtype.kind == value.dtype.kind, key
            if key in INT_OR_BOOL:
                np.testing.assert_array_equal(got[key], value, err_msg=key)
            else:
                _close(got[key], value)


@pytest.mark.parametrize("backend", BACKENDS)
def test_metrics_without_x2_band_drop_that_column_only(backend):
    controller, x0, kw = _sim_kwargs("ioc-saturated")
    full = fast.simulate_metrics(controller, x0, 500, backend=backend, **kw)
    lean = fast.simulate_metrics(controller, x0, 500, x2_band=None, backend=backend, **kw)
    assert list(lean) == [k for k in full if k != "x2_settling_time_s"]
    for key, value in lean.items():
        np.testing.assert_array_equal(value, full[key])


ALL_BANDS = [Band(), Band("absolute", 0.01), Band("relative", 0.1), Band("absolute", 0.005)]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("case", sorted(SIM_CASES))
@pytest.mark.parametrize("x2_band", [Band(), None])
def test_several_bands_from_one_simulation_equal_one_band_each(case, backend, x2_band):
    """One simulation with several x1 bands gives, band by band, the single-band columns
    (and so ``summarise`` on the trajectories, by the test above)."""
    controller, x0, kw = _sim_kwargs(case)
    many = fast.simulate_metrics_bands(
        controller, x0, 700, bands=ALL_BANDS, x2_band=x2_band, backend=backend, **kw
    )
    assert len(many) == len(ALL_BANDS)
    for band, got in zip(ALL_BANDS, many, strict=True):
        one = fast.simulate_metrics(
            controller, x0, 700, band=band, x2_band=x2_band, backend=backend, **kw
        )
        assert list(got) == list(one)
        for key, value in one.items():
            np.testing.assert_array_equal(got[key], value, err_msg=f"{band}: {key}")


@pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")
@pytest.mark.parametrize("serial_below", [0, 10**12])
def test_several_bands_agree_across_backends(monkeypatch, serial_below):
    controller, x0, kw = _sim_kwargs("ioc-saturated")
    x0 = np.repeat(x0, 40, axis=0)
    kw["u_bound"] = np.repeat(kw["u_bound"], 40)
    monkeypatch.setattr(euler_numba, "SERIAL_BELOW", serial_below)
    a = fast.simulate_metrics_bands(controller, x0, 400, bands=ALL_BANDS, backend="numba", **kw)
    b = fast.simulate_metrics_bands(controller, x0, 400, bands=ALL_BANDS, backend="numpy", **kw)
    for ma, mb in zip(a, b, strict=True):
        for key in INT_OR_BOOL:
            np.testing.assert_array_equal(ma[key], mb[key], err_msg=key)
        _close(ma["settling_time_s"], mb["settling_time_s"])
    settled = [m["settling_samples"][0] for m in a]  # the run from 0.12 rad, bound 10
    assert len(set(settled)) == len(ALL_BANDS)  # the bands differ, so must their results


def test_no_band_is_refused():
    with pytest.raises(ValueError, match="bands"):
        fast.simulate_metrics_bands("ioc", [[0.1, 0.0]], 10, bands=[])


def test_numpy_metrics_chunking_does_not_change_results(monkeypatch):
    controller, x0, kw = _sim_kwargs("diverged-at-start-and-threshold")
    whole = fast.simulate_metrics(controller, x0, 400, backend="numpy", **kw)
    monkeypatch.setattr(stream, "CHUNK_SAMPLES", 400 * 2)  # two runs per chunk
    chunked = fast.simulate_metrics(controller, x0, 400, backend="numpy", **kw)
    for key, value in whole.items():
        np.testing.assert_array_equal(chunked[key], value, err_msg=key)


def test_settling_of_a_known_run():
    """Independent check of one column: the saturated IOC run from 0.12 rad settles into
    the 2 % band at the first sample after which |x1| <= 0.0024 holds to the end."""
    x0 = [[0.12, 0.0]]
    ref = simulate("ioc", x0, 1000, u_bound=10.0)
    outside = np.flatnonzero(np.abs(ref.x1[0]) > 0.02 * 0.12)
    m = fast.simulate_metrics("ioc", x0, 1000, u_bound=10.0)
    assert m["settling_samples"][0] == outside[-1] + 1
    assert m["settling_time_s"][0] == pytest.approx((outside[-1] + 1) * 1e-3)


# ----------------------------------------------------------------------------- errors


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        (dict(n_samples=0), "n_samples"),
        (dict(n_samples=2.5), "n_samples"),
        (dict(u_bound=-1.0), "u_bound"),
        (dict(u_bound=[1.0, 2.0, 3.0]), "u_bound"),
        (dict(x0=[[0.1, 0.0, 0.0]]), "x0"),
        (dict(design={"c": 1.0}), "design"),
        (dict(backend="gpu"), "backend"),
        (dict(options={"f_variant": "other"}), "f_variant"),
    ],
)
def test_bad_arguments_are_refused(kwargs, message):
    args = dict(controller="ioc", x0=[[0.1, 0.0], [0.2, 0.0]], n_samples=10) | kwargs
    for fn in (sim.simulate, fast.simulate_metrics):
        with pytest.raises(ValueError, match=message):
            fn(args["controller"], args["x0"], args["n_samples"], **{
                k: v for k, v in args.items() if k not in ("controller", "x0", "n_samples")
            })  # fmt: skip


def test_warm_compiles_the_kernels_the_simulators_call(monkeypatch):
    if not HAVE_NUMBA:
        assert warm() is False
        return
    from rwp import controllers
    from rwp.sim import per_law, zoh_kernel

    names = ("trajectories", "trajectories_serial", "metrics", "metrics_serial")
    modules = {law: per_law.drivers(controllers.get(law)) for law in controllers.names()}
    called = set()
    targets = [*((law, m, n) for law, m in modules.items() for n in names),
               ("zoh", zoh_kernel, "zoh_dop853")]  # fmt: skip
    for law, module, name in targets:
        kernel = getattr(module, name)

        def spy(*args, _kernel=kernel, _key=(law, name)):
            called.add(_key)
            return _kernel(*args)

        monkeypatch.setattr(module, name, spy)
    from rwp.sim import single

    single.validated_setup.cache_clear()  # earlier tests' setups hold the drivers unspied
    assert warm() is True
    assert called == {(law, n) for law in modules for n in names} | {("zoh", "zoh_dop853")}


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize(("name", "opts"), LAW_CASES, ids=[f"{n}-{o}" for n, o in LAW_CASES])
def test_single_run_runner_equals_simulate(name, opts, backend):
    """``rwp.sim.runner`` (validated once, for the latency path) gives ``simulate``'s run,
    with the default parameters and with a parameter changed per call."""
    from rwp import sim

    run = sim.runner(name, 300, options=opts, u_bound=10.0, backend=backend)
    key, value = next(iter(controllers.get(name).defaults.items()))
    for params in ({}, {key: 0.9 * value}):
        got = run(0.1, -0.2, **params)
        ref = simulate(name, [[0.1, -0.2]], 300, params=params, options=opts, u_bound=10.0)
        for sig in ("x1", "x2", "u", "wheel_speed", "diverged_at"):
            np.testing.assert_array_equal(getattr(got, sig), getattr(ref, sig), err_msg=sig)
    with pytest.raises(ValueError, match="unknown parameter"):
        run(0.1, nope=1.0)
