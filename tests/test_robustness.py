"""Tests of the parametric robustness analysis (rwp.analyses.robustness)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml
from pydantic import ValidationError

from rwp.analyses import registry, roa, robustness
from rwp.metrics import summarise
from rwp.runs.executors import SerialExecutor
from rwp.sim import simulate
from tests.analysis_helpers import IOC, LQR, LYAP, ThreadExecutor, assert_same_output
from tests.progress_helpers import RecordingBars

ROOT = Path(__file__).resolve().parents[1]
SPEC = yaml.safe_load((ROOT / "experiments" / "robustness.yaml").read_text())
A, B = 78.4, 1.08


def config(**over) -> robustness.RobustnessConfig:
    cfg = {
        "controllers": [IOC, LQR, LYAP],
        "initial_state": {"x1": 0.12, "x2": 0.0, "unit": "rad"},
        "u_bound": 10.0,
        "n_samples": 1000,
        "perturbation": {"max_rel": 0.2, "grid_num": 3, "mc_samples": 5, "seed": 7},
    }
    cfg.update(over)
    return robustness.RobustnessConfig.model_validate(cfg)


def ctx(executor=None) -> registry.AnalysisContext:
    return registry.AnalysisContext(
        ROOT / "results", ROOT / "experiments" / "robustness.yaml", executor or SerialExecutor()
    )


def test_perturbations_grid_contains_nominal_and_mc_is_seeded():
    p = robustness.Perturbation(max_rel=0.2, grid_num=5, mc_samples=50, seed=11)
    s = robustness.perturbations(p)
    grid = s[s["sample"] == "grid"]
    assert len(grid) == 25
    centre = grid.iloc[12]
    assert centre["da"] == 0.0 and centre["db"] == 0.0
    np.testing.assert_allclose(sorted(set(grid["da"])), [-0.2, -0.1, 0.0, 0.1, 0.2])
    mc = s[s["sample"] == "monte_carlo"]
    rng = np.random.default_rng(11)
    np.testing.assert_array_equal(mc["da"], rng.uniform(-0.2, 0.2, 50))
    np.testing.assert_array_equal(mc["db"], rng.uniform(-0.2, 0.2, 50))
    pd.testing.assert_frame_equal(s, robustness.perturbations(p))


def test_zero_perturbation_equals_the_nominal_run():
    cfg = config()
    runs = robustness.robustness_runs(cfg, SerialExecutor())
    centre = (3 * 3 - 1) // 2
    for entry in (IOC, LQR, LYAP):
        row = runs[
            (runs["controller"] == entry["label"])
            & (runs["sample"] == "grid")
            & (runs["index"] == centre)
        ].iloc[0]
        assert row["a"] == A and row["b"] == B
        # The analysis's own simulator (rwp.fast, the law in gain form), so equality is exact;
        # its agreement with rwp.simulate to rounding is tested in test_fast.py.
        traj = simulate(
            entry["law"],
            [[0.12, 0.0]],
            1000,
            params=entry.get("params"),
            options=entry.get("options"),
            u_bound=10.0,
        )
        m = summarise(traj)
        c = roa.classify(traj, roa.StabilityRule())
        for key in robustness.METRIC_COLUMNS:
            assert row[key] == m[key][0], key
        assert row["stabilised"] == c["stabilised"][0]
        assert row["capture_time_s"] == c["capture_time_s"][0]
        assert row["stabilised"]  # 0.12 rad < asin(10.8 / 78.4): the nominal loop settles


def test_design_stays_nominal_on_a_perturbed_plant():
    # One Monte Carlo plant re-simulated independently with design = nominal.
    cfg = config(controllers=[IOC])
    runs = robustness.robustness_runs(cfg, SerialExecutor())
    row = runs[runs["sample"] == "monte_carlo"].iloc[2]
    traj = simulate(
        "ioc",
        [[0.12, 0.0]],
        1000,
        params=IOC["params"],
        plant={"a": row["a"], "b": row["b"]},
        design={"a": A, "b": B, "Ts": 1e-3},
        u_bound=10.0,
    )
    assert row["settling_time_s"] == summarise(traj)["settling_time_s"][0]
    retuned = simulate(
        "ioc",
        [[0.12, 0.0]],
        1000,
        params=IOC["params"],
        plant={"a": row["a"], "b": row["b"]},
        u_bound=10.0,
    )
    assert not np.array_equal(traj.u, retuned.u)  # the design model matters


def test_unholdable_plants_are_flagged_and_paper_laws_lose_them():
    # a sin(0.12) > b U: the perturbed plant cannot hold x1(0) = 0.12 rad with |u| <= 10.
    cfg = config(controllers=[IOC, LYAP], perturbation={"grid_num": 5, "mc_samples": 0})
    runs = robustness.robustness_runs(cfg, SerialExecutor())
    expected = runs["a"] * math.sin(0.12) <= runs["b"] * 10.0
    np.testing.assert_array_equal(runs["holdable"], expected)
    assert (~runs["holdable"]).any() and runs["holdable"].any()
    # an unholdable start is never held during the run: the bar falls
    assert runs.loc[~runs["holdable"], "fell"].all()


def test_summary_table_fractions():
    cfg = config()
    out = robustness.run(cfg, ctx())
    runs, table = out.tables["runs"], out.tables["robustness"]
    assert len(table) == 3 * 2
    for row in table.itertuples():
        sel = runs[(runs["controller"] == row.controller) & (runs["sample"] == row.sample)]
        assert row.n == len(sel)
        assert row.fraction_stabilised == pytest.approx(sel["stabilised"].mean())
        assert row.fraction_holdable == pytest.approx(sel["holdable"].mean())
        settled = sel[sel["stabilised"] & sel["settled"]]["settling_time_s"]
        if len(settled):
            assert row.settling_time_s_median == pytest.approx(np.median(settled))
            assert row.settling_time_s_max == pytest.approx(settled.max())
    s = out.summary["controllers"]["IOC"]["grid"]
    assert s["fraction_stabilised"] == pytest.approx(
        table[(table["controller"] == "IOC") & (table["sample"] == "grid")][
            "fraction_stabilised"
        ].iloc[0]
    )
    assert set(out.captions) == set(out.tables) | set(out.figures)


def test_executor_equivalence_serial_vs_threads():
    cfg = config(chunk_size=6, n_samples=500)
    serial = robustness.run(cfg, ctx(SerialExecutor()))
    threaded = robustness.run(cfg, ctx(ThreadExecutor()))
    assert_same_output(serial, threaded)


def test_spec_file_validates():
    assert SPEC["analysis"] == "robustness"
    cfg = registry.get("robustness").config_model.model_validate(SPEC["config"])
    assert cfg.perturbation.max_rel == 0.2
    assert cfg.x0() == (0.12, 0.0)


@pytest.mark.parametrize(
    "over",
    [
        {"unknown": 1},
        {"perturbation": {"grid_num": 4}},
        {"perturbation": {"max_rel": 1.5}},
        {"controllers": [{"label": "X", "law": "nope"}]},
        {"initial_state": {"x1": 0.1}},
        {"u_bound": 0.0},
    ],
)
def test_bad_config_refused(over):
    with pytest.raises(ValidationError):
        config(**over)


def test_holding_fraction_start_is_inside_each_plants_limit():
    cfg = config(start={"mode": "holding_fraction", "fraction": 0.5})
    runs = robustness.robustness_runs(cfg, SerialExecutor())
    # independent: a' sin(x1(0) / 0.5) = b' U, the perturbed plant's holding limit
    np.testing.assert_allclose(runs["a"] * np.sin(runs["x1_0_rad"] / 0.5), runs["b"] * 10.0,
                               rtol=1e-12)  # fmt: skip
    assert runs["holdable"].all()
    assert runs["x1_0_rad"].nunique() > 1
    fixed = robustness.robustness_runs(config(), SerialExecutor())
    assert (fixed["x1_0_rad"] == 0.12).all() and not fixed["holdable"].all()
    out = robustness.run(cfg, ctx())
    assert out.summary["start_mode"] == "holding_fraction"
    assert "holding limit" in out.summary["start"]
    assert out.summary["lqr_weights"]["q1"] == 1e4


def test_holding_fraction_needs_a_bound():
    with pytest.raises(ValidationError, match="finite u_bound"):
        config(start={"mode": "holding_fraction"}, u_bound=None)


def test_the_runs_report_every_chunk_and_the_same_table():
    cfg = config(chunk_size=4)
    bars = RecordingBars()
    runs = robustness.robustness_runs(cfg, SerialExecutor(), progress=bars)
    bar = bars.only()
    n_plants = len(robustness.perturbations(cfg.perturbation))
    per_controller = math.ceil(n_plants / 4)
    assert bar.total == per_controller * len(cfg.controllers) == sum(bar.steps)
    assert bar.steps == [per_controller] * len(cfg.controllers) and bar.closed
    pd.testing.assert_frame_equal(runs, robustness.robustness_runs(cfg, SerialExecutor()))
