"""Tests of the region-of-attraction analysis (rwp.analyses.roa)."""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from pydantic import ValidationError

from rwp import sim
from rwp.analyses import registry, roa
from rwp.runs.executors import SerialExecutor
from rwp.sim.batch import Trajectories
from tests.analysis_helpers import IDA, IOC, LQR, LYAP, ThreadExecutor, assert_same_output
from tests.numpy_sim import simulate
from tests.progress_helpers import RecordingBars

ROOT = Path(__file__).resolve().parents[1]
A, B = 78.4, 1.08


def small_config(**over) -> roa.RoaConfig:
    cfg = {
        "controllers": [IOC, LQR],
        "u_bounds": [10.0, None],
        "grid": {
            "x1": {"min": -1.0, "max": 1.0, "num": 5},
            "x2": {"min": -4.0, "max": 4.0, "num": 3},
        },
        "n_samples": 300,
        "chunk_size": 7,
    }
    cfg.update(over)
    return roa.RoaConfig.model_validate(cfg)


def ctx(executor=None) -> registry.AnalysisContext:
    return registry.AnalysisContext(
        ROOT / "results", ROOT / "experiments" / "roa.yaml", executor or SerialExecutor()
    )


def traj_from(x1: np.ndarray, x2: np.ndarray, diverged=None) -> Trajectories:
    n = x1.shape[0]
    div = np.zeros(n, bool) if diverged is None else np.asarray(diverged)
    return Trajectories(
        x1=x1,
        x2=x2,
        u=np.zeros_like(x1),
        wheel_speed=np.zeros_like(x1),
        Ts=np.full(n, 1e-3),
        u_bound=np.full(n, np.inf),
        diverged=div,
        diverged_at=np.where(div, 5, -1),
    )


# ----------------------------------------------------------------------------- the rule


def test_classify_rule_on_constructed_runs():
    N = 1000
    t = np.arange(N)
    rule = roa.StabilityRule(x1_tol_rad=0.01, x2_tol_rad_s=0.1, hold_s=0.1)
    x1 = np.vstack(
        [
            0.5 * np.exp(-t / 50.0),  # decays: in the box from sample 311
            np.where(t < 950, 0.5, 0.0),  # enters at 950: only 50 samples held
            np.where(t == 990, 0.05, 0.0),  # leaves the box near the end
            np.where(t < 6, 0.0, np.nan),  # diverged at 6
            np.full(N, 2 * np.pi),  # at rest at 2 pi: x1 not wrapped
        ]
    )
    x2 = np.zeros_like(x1)
    x2[3, 6:] = np.nan
    out = roa.classify(traj_from(x1, x2, diverged=[0, 0, 0, 1, 0]), rule)
    k_expected = int(np.ceil(50.0 * np.log(0.5 / 0.01)))  # first k with 0.5 e^(-k/50) <= 0.01
    np.testing.assert_array_equal(out["stabilised"], [True, False, False, False, False])
    assert out["capture_time_s"][0] == pytest.approx(k_expected * 1e-3)
    assert np.all(np.isinf(out["capture_time_s"][1:]))


def test_classify_needs_both_states_in_the_box():
    N = 500
    x1 = np.zeros((1, N))
    x2 = np.full((1, N), 0.2)  # above x2_tol throughout
    out = roa.classify(traj_from(x1, x2), roa.StabilityRule())
    assert not out["stabilised"][0]


# ----------------------------------------------------------------------------- physics


@pytest.mark.parametrize("entry", [IOC, LQR])
def test_unsaturated_ioc_and_lqr_stabilise_near_origin(entry):
    cfg = small_config(
        controllers=[entry],
        u_bounds=[None],
        n_samples=2000,
        grid={
            "x1": {"min": -0.05, "max": 0.05, "num": 3},
            "x2": {"min": -0.1, "max": 0.1, "num": 3},
        },
    )
    grid = roa.basin_grid(cfg, SerialExecutor())
    assert grid["stabilised"].all()


def test_ref8_state_inside_holding_limit_is_stabilised_with_bound_10():
    # Ref. [8]: x1(0) = 0.12 rad < asin(10.8 / 78.4) = 0.138 rad, x2(0) = 0, |u| <= 10.
    traj = simulate("ioc", [[0.12, 0.0]], 2000, u_bound=10.0)
    assert roa.classify(traj, roa.StabilityRule())["stabilised"][0]


@pytest.mark.parametrize("entry", [IOC, LQR, LYAP, IDA])
def test_30_degrees_at_rest_cannot_be_held_with_bound_10(entry):
    # While x1 in [30, 150] deg: x2' = a sin x1 - b u >= a/2 - 10.8 > 0, so x1 grows from
    # rest; within 0.2 s it moves at most (a + bU) 0.2^2 / 2 = 1.78 rad, staying below
    # 150 deg, so x1 >= 30 deg for the whole 0.2 s run: never in the box around 0.
    assert A * math.sin(math.radians(30)) > B * 10.0
    x0 = math.radians(30.0)
    cfg = small_config(
        controllers=[entry],
        u_bounds=[10.0],
        n_samples=200,
        symmetric=False,
        grid={
            "x1": {"min": x0, "max": x0 + 1e-9, "num": 2},
            "x2": {"min": 0.0, "max": 1e-9, "num": 2},
        },
    )
    grid = roa.basin_grid(cfg, SerialExecutor())
    assert not grid["stabilised"].any()
    traj = simulate(
        entry["law"],
        [[x0, 0.0]],
        200,
        params=entry.get("params"),
        options=entry.get("options"),
        u_bound=10.0,
    )
    assert np.all(traj.x1 >= x0 - 1e-12)
    assert np.all(np.diff(traj.x1[0]) >= 0)


def test_holding_limit_values():
    lim, all_angles = roa.holding_limit(roa.PlantSpec(), 10.0)
    assert lim == pytest.approx(math.asin(10.8 / 78.4))
    assert not all_angles
    assert roa.holding_limit(roa.PlantSpec(), 85.0)[1]  # 1.08 * 85 = 91.8 >= 78.4
    assert roa.holding_limit(roa.PlantSpec(), math.inf)[1]


# ----------------------------------------------------------------------------- machinery


def test_symmetry_mirroring_equals_full_grid():
    sym = roa.basin_grid(small_config(symmetric=True), SerialExecutor())
    full = roa.basin_grid(small_config(symmetric=False), SerialExecutor())
    pd.testing.assert_frame_equal(sym, full)


def test_symmetry_and_chunking_exact_for_a_switching_loop():
    # The printed scaling 1/(Ts b) with U = 85 switches between the bounds and is sensitive
    # to rounding; mirroring and chunking must still reproduce the full grid exactly.
    printed = {"label": "Lyap printed", "law": "lyapunov", "options": {"scaling": "printed"}}
    over = {
        "controllers": [printed],
        "u_bounds": [85.0],
        "n_samples": 1500,
        "grid": {
            "x1": {"min": -3.0, "max": 3.0, "num": 7},
            "x2": {"min": -15.0, "max": 15.0, "num": 5},
        },
    }
    full = roa.basin_grid(small_config(symmetric=False, chunk_size=4096, **over), SerialExecutor())
    sym = roa.basin_grid(small_config(symmetric=True, chunk_size=5, **over), SerialExecutor())
    pd.testing.assert_frame_equal(sym, full)
    assert 0 < full["stabilised"].sum() < len(full)  # a mixed map, not a trivial one


def test_grid_axis_exactly_antisymmetric():
    v1, v2 = roa.state_grid(small_config())
    np.testing.assert_array_equal(v1[::-1], -v1)
    np.testing.assert_array_equal(v2[::-1], -v2)


def test_executor_equivalence_serial_vs_threads():
    cfg = small_config()
    serial = roa.run(cfg, ctx(SerialExecutor()))
    threaded = roa.run(cfg, ctx(ThreadExecutor()))
    assert_same_output(serial, threaded)


def test_injected_simulator_is_used():
    calls = []

    def counting(*args, **kwargs):
        calls.append(args[0])
        return sim.simulate(*args, **kwargs)  # the default simulator, counted

    cfg = small_config()
    grid = roa.basin_grid(cfg, SerialExecutor(), simulate_fn=counting)
    # per controller: bounds x half of the 15 grid states (rounded up) x (1 + 4 perturbed)
    per_controller = 2 * 8 * (1 + len(roa.SENSITIVITY_PATTERNS))
    assert len(calls) == 2 * math.ceil(per_controller / 7)
    pd.testing.assert_frame_equal(grid, roa.basin_grid(cfg, SerialExecutor()))


def test_tables_and_summary_consistent():
    cfg = small_config()
    out = roa.run(cfg, ctx())
    table, horizon = out.tables["basin_area"], out.tables["horizon"]
    window = 2.0 * 8.0
    assert len(table) == 4
    np.testing.assert_allclose(table["area_rad2_s"], table["fraction"] * window)
    for row in table.itertuples():
        sel = out.tables["grid"]
        sel = sel[(sel["controller"] == row.controller) & (sel["u_bound"] == row.u_bound)]
        assert row.fraction == pytest.approx(sel["stabilised"].mean())
        last = horizon[
            (horizon["controller"] == row.controller) & (horizon["u_bound"] == row.u_bound)
        ].iloc[-1]
        assert last["t_s"] == pytest.approx(0.3)
        assert last["fraction"] == pytest.approx(row.fraction)
        key = roa.bound_label(row.u_bound)
        assert out.summary["basin_fraction"][row.controller][key] == pytest.approx(row.fraction)
    assert set(out.figures) == set(out.captions) - set(out.tables)


def test_map_figure_draws_holding_limit():
    cfg = small_config()
    out = roa.run(cfg, ctx())
    axes = out.figures["roa_maps"].axes
    lim = math.asin(B * 10.0 / A)
    first = sorted(line.get_xdata()[0] for line in axes[0].lines)  # U = 10 panel
    np.testing.assert_allclose(first, [-lim, lim])
    assert not axes[1].lines  # unsaturated: every angle can be held, no line


# ----------------------------------------------------------------------------- config


def test_spec_file_validates():
    spec = yaml.safe_load((ROOT / "experiments" / "roa.yaml").read_text())
    assert spec["analysis"] == "roa"
    cfg = registry.get("roa").config_model.model_validate(spec["config"])
    assert cfg.bounds() == [10.0, 20.0, 50.0, 85.0, math.inf]
    assert [c.law for c in cfg.controllers] == [
        "ioc",
        "lyapunov",
        "lyapunov",
        "idapbc",
        "idapbc",
        "lqr",
    ]


@pytest.mark.parametrize(
    "over",
    [
        {"unknown": 1},
        {"controllers": [{"label": "X", "law": "nope"}]},
        {"controllers": [{"label": "X", "law": "ioc", "params": {"k1": 1.0}}]},
        {"controllers": [IOC, IOC]},
        {"u_bounds": [10.0, 10.0]},
        {"u_bounds": [-1.0]},
        {"grid": {"x1": {"min": -1.0, "max": 2.0, "num": 5}}},
        {"rule": {"x1_tol_rad": 0.0}},
    ],
)
def test_bad_config_refused(over):
    with pytest.raises(ValidationError):
        small_config(**over)


# ----------------------------------------------------------------------------- dask


@pytest.mark.dask
def test_dask_executor_agrees_with_serial():
    pytest.importorskip("distributed")
    from rwp.runs.executors import DaskExecutor

    cfg = small_config(n_samples=100)
    serial = roa.basin_grid(cfg, SerialExecutor())
    dask = roa.basin_grid(cfg, DaskExecutor(n_workers=2))
    pd.testing.assert_frame_equal(serial, dask)


def test_wrapped_rule_counts_upright_at_two_pi_n():
    N = 400
    x1 = np.vstack([np.full(N, 2 * np.pi), np.full(N, -4 * np.pi + 0.005), np.full(N, np.pi)])
    tr = traj_from(x1, np.zeros_like(x1))
    plain = roa.classify(tr, roa.StabilityRule())
    wrapped = roa.classify(tr, roa.StabilityRule(wrap_x1=True))
    np.testing.assert_array_equal(plain["stabilised"], [False, False, False])
    np.testing.assert_array_equal(wrapped["stabilised"], [True, True, False])
    np.testing.assert_allclose(roa.wrap_angle(np.array([2 * np.pi, 3 * np.pi, -0.1])),
                               [0.0, -np.pi, -0.1], atol=1e-12)  # fmt: skip


def test_wrap_angle_is_mod_bit_for_bit():
    """The shortcut inside ``[0, 2 pi)`` gives ``np.mod(x + pi, 2 pi) - pi`` exactly."""
    rng = np.random.default_rng(1)
    edges = [0.0, -0.0, np.pi, -np.pi, 3 * np.pi, -3 * np.pi, np.nextafter(np.pi, 0.0),
             np.nextafter(-np.pi, 0.0), np.nextafter(-np.pi, -4.0), 1e300, -1e300, 5e-324,
             np.nan, np.inf, -np.inf]  # fmt: skip
    x = np.concatenate([rng.normal(0.0, 2.0, 20_000), rng.normal(0.0, 300.0, 5_000), edges])
    with np.errstate(invalid="ignore"):
        expected = np.mod(x + np.pi, 2 * np.pi) - np.pi
        got = roa.wrap_angle(x.reshape(5, -1)).ravel()
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))


def test_perturbations_are_closed_under_negation():
    x0 = np.array([[0.3, -2.0], [0.0, 0.0]])
    plus = roa.perturbed_states(x0, 1e-12)
    minus = roa.perturbed_states(-x0, 1e-12)
    assert {tuple(map(tuple, -p)) for p in plus} == {tuple(map(tuple, m)) for m in minus}
    for p in plus:
        np.testing.assert_allclose(np.abs(p - x0), 1e-12 * np.maximum(np.abs(x0), 1.0), rtol=1e-3)


def test_backends_agree_outside_the_sensitive_class():
    """numpy and compiled backends of rwp.sim.simulate: equal classes wherever
    neither finds the state sensitive; saturation-held switching loops have sensitive
    states, smooth loops none."""
    printed = {"label": "Lyap printed", "law": "lyapunov", "options": {"scaling": "printed"}}
    cfg = small_config(
        controllers=[printed, IOC, LYAP], u_bounds=[85.0, 10.0], n_samples=1500,
        grid={"x1": {"min": -3.0, "max": 3.0, "num": 9}, "x2": {"min": -15.0, "max": 15.0,
              "num": 7}}, chunk_size=4096,
    )  # fmt: skip
    fast = roa.basin_grid(cfg, SerialExecutor())
    slow = roa.basin_grid(cfg, SerialExecutor(), simulate_fn=simulate)
    outside = (fast["class"] != "sensitive") & (slow["class"] != "sensitive")
    assert (fast["class"][outside] == slow["class"][outside]).all()
    switching = fast["controller"] == "Lyap printed"
    assert fast.loc[switching & (fast["u_bound"] == 85.0), "sensitive"].any()
    smooth = fast["controller"] != "Lyap printed"
    assert not fast.loc[smooth, "sensitive"].any() and not slow.loc[smooth, "sensitive"].any()
    assert (fast.loc[smooth, "stabilised"] == slow.loc[smooth, "stabilised"]).all()
    # classes and flags are consistent
    assert not (fast["stabilised"] & fast["sensitive"]).any()
    assert set(fast["class"]) <= {"stabilised", "not_stabilised", "sensitive"}


def test_upright_by_wrap_counts_runs_that_end_at_two_pi_n():
    """A run that ends upright at 2 pi n counts with the wrapped rule and is flagged; the
    unwrapped rule does not count it (an injected simulator that ends runs at x1(0) rounded
    to a multiple of 2 pi)."""

    def fake(law, x0, n, **kwargs):
        end = 2 * np.pi * np.round(x0[:, 0])  # x1(0) in {-3..3} rad -> 2 pi n
        x1 = np.repeat(end[:, None], n, axis=1)
        return traj_from(x1, np.zeros_like(x1))

    over = {"controllers": [LQR], "u_bounds": [None], "n_samples": 300,
            "grid": {"x1": {"min": -3.0, "max": 3.0, "num": 7},
                     "x2": {"min": -1.0, "max": 1.0, "num": 3}}}  # fmt: skip
    wrapped = roa.basin_grid(small_config(rule={"wrap_x1": True}, **over), SerialExecutor(), fake)
    plain = roa.basin_grid(small_config(**over), SerialExecutor(), fake)
    n = np.round(wrapped["x1"].to_numpy())
    np.testing.assert_array_equal(wrapped["stabilised"], np.ones(len(n), bool))
    np.testing.assert_array_equal(wrapped["upright_by_wrap"], n != 0)
    np.testing.assert_array_equal(plain["stabilised"], n == 0)
    assert not plain["upright_by_wrap"].any()


def test_the_basin_grid_reports_every_chunk_and_the_same_grid():
    cfg = small_config()
    bars = RecordingBars()
    grid = roa.basin_grid(cfg, SerialExecutor(), progress=bars)
    bar = bars.only()
    # 8 of the 15 states (symmetric) x 2 bounds, each nominal and 4 times perturbed
    per_controller = math.ceil(8 * 2 * 5 / cfg.chunk_size)
    assert bar.total == per_controller * len(cfg.controllers) == sum(bar.steps)
    assert bar.steps == [per_controller] * len(cfg.controllers) and bar.closed
    pd.testing.assert_frame_equal(grid, roa.basin_grid(cfg, SerialExecutor()))


def test_the_roa_analysis_passes_its_progress_to_the_grid():
    bars = RecordingBars()
    roa.run(small_config(), dataclasses.replace(ctx(), progress=bars))
    bar = bars.only()
    assert bar.label.startswith("roa") and sum(bar.steps) == bar.total > 0
