"""The ``limits`` analysis end to end on a small setup, through the runner."""

from __future__ import annotations

import json
import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from rwp.analyses.limits import LimitsConfig
from rwp.limits.timeopt import Case, TimeOptimal
from rwp.runs.runner import RunError, run_specs

SIM = {
    "title": "small holdable setup",
    "setup": "reading",
    "reading": "a test setup",
    "plant": {"a": 78.4, "b": 1.08, "c": 198.0, "Ts": 1.0e-3},
    "n_samples": 700,
    "initial_state": {"x1": 6.0, "x2": 0.0, "unit": "deg"},
    "u_bound": 10.0,
    "controllers": [
        {"label": "IOC", "law": "ioc", "params": {"q21": 32.0e6, "q22": 12.0e5}},
        {"label": "LQR", "law": "lqr"},
    ],
}

CONFIG = {
    "setups": ["small"],
    "headline": {"experiment": "small", "controller": "IOC"},
    "printed": {
        "x1_0_deg": 5.0,
        "u_bound": 10.0,
        "n_samples": 800,
        "nlp_horizon": 700,
        "controller": {"label": "Swing + IOC", "law": "swing_ioc"},
    },
}

#: The summary keys the module docstring promises (the report reads them).
CONTRACT = [
    "solver", "n_solves", "n_failed_solves", "band_definition",
    "small_origin_limit_s", "small_band_limit_s", "small_best_ratio_to_band_limit",
    "headline_experiment", "headline_controller", "headline_settling_s",
    "headline_band_limit_s", "headline_origin_limit_s", "headline_ratio_to_band_limit",
    "printed_x1_0_deg", "printed_u_bound", "printed_holding_limit_deg", "printed_can_hold",
    "printed_origin_limit_s", "printed_origin_status", "printed_band_limit_s",
    "printed_band_status", "printed_optimal_max_abs_x1_deg",
    "printed_optimal_peak_wheel_speed_rad_s", "printed_optimal_peak_wheel_speed_rpm",
    "printed_swing_settled", "printed_swing_settling_s", "printed_swing_ratio_to_band_limit",
    "printed_swing_peak_wheel_speed_rad_s", "printed_swing_peak_wheel_speed_rpm",
    "printed_upright_by_admissible_controller", "verdict_line",
]  # fmt: skip


def _write(folder: Path, config: dict) -> Path:
    (folder / "small.yaml").write_text(yaml.safe_dump(SIM), encoding="utf-8")
    spec = {
        "kind": "analysis",
        "analysis": "limits",
        "title": "limits test",
        "depends_on": ["small"],
        "config": config,
    }
    path = folder / "limits.yaml"
    path.write_text(yaml.safe_dump(spec), encoding="utf-8")
    return path


@pytest.fixture(scope="module")
def ran(tmp_path_factory):
    root = tmp_path_factory.mktemp("limits")
    specs, out = root / "experiments", root / "results"
    specs.mkdir()
    path = _write(specs, CONFIG)
    run_specs([specs / "small.yaml", path], out)
    return out


def test_summary_keeps_its_key_contract(ran):
    summary = json.loads((ran / "limits" / "summary.json").read_text())
    missing = [k for k in CONTRACT if k not in summary]
    assert not missing
    assert isinstance(summary["verdict_line"], str) and summary["verdict_line"]
    assert summary["printed_can_hold"] is True  # 5 deg is inside the 7.9 deg limit


def test_limits_match_an_independent_solve_and_no_law_beats_them(ran):
    limits = pd.read_csv(ran / "limits" / "limits.csv")
    row = limits.iloc[0]
    case = Case(78.4, 1.08, 1e-3, 10.0, (6.0 * math.pi / 180, 0.0))
    want = TimeOptimal(case, 699, "origin").minimum()
    assert row["origin_limit_samples"] == want.n_star
    assert row["band_limit_samples"] <= row["origin_limit_samples"]
    ratios = pd.read_csv(ran / "limits" / "ratios.csv")
    metrics = pd.read_csv(ran / "small" / "metrics.csv")
    assert list(ratios["settling_samples"]) == list(metrics["settling_samples"])
    assert list(ratios["resimulated_settling_samples"]) == list(metrics["settling_samples"])
    assert (ratios["settling_samples"] >= ratios["band_limit_samples"]).all()
    expected = ratios["settling_samples"] / ratios["band_limit_samples"]
    pd.testing.assert_series_equal(
        ratios["ratio_to_band_limit"], expected, check_names=False, rtol=1e-12
    )


def test_every_solve_is_recorded_with_its_status(ran):
    solves = pd.read_csv(ran / "limits" / "solves.csv")
    summary = json.loads((ran / "limits" / "summary.json").read_text())
    assert len(solves) == summary["n_solves"]
    assert int((~solves["feasible"]).sum()) == summary["n_failed_solves"]
    assert solves["status"].notna().all()
    # a failed solve carries no number
    assert solves.loc[~solves["feasible"], "residual"].isna().all()


def test_each_limit_carries_its_evidence_and_says_it_is_local(ran):
    """Issue 23 item 8: the least violation IPOPT reached one sample earlier is recorded
    beside each limit, and every limit says it is a local optimum (an upper bound)."""
    limits = pd.read_csv(ran / "limits" / "limits.csv")
    solves = pd.read_csv(ran / "limits" / "solves.csv")
    row = limits.iloc[0]
    for problem in ("origin", "band"):
        n = int(row[f"{problem}_limit_samples"])
        mine = solves[(solves["case"] == "small") & (solves["problem"] == problem)]
        below = mine[mine["n"] == n - 1]
        assert len(below) and not below["feasible"].any()
        least = row[f"{problem}_below_least_violation"]
        assert least == below["violation"].min()
        if row[f"{problem}_below_status"] == "Infeasible_Problem_Detected":
            assert least > 1e-6  # far from feasible: the evidence behind "infeasible"
        at = mine[(mine["n"] == n) & mine["feasible"]]
        assert len(at) and (at["violation"] <= 1e-6).all()
    assert (limits["optimality"] == "local optimum (an upper bound)").all()
    summary = json.loads((ran / "limits" / "summary.json").read_text())
    assert "local optimum (an upper bound)" in summary["limit_optimality"]
    assert summary["printed_origin_limit_optimality"] == "local optimum (an upper bound)"
    assert "local optim" in summary["verdict_line"]
    printed = pd.read_csv(ran / "limits" / "printed.csv").set_index("what")
    assert printed.loc["time_optimal_origin", "optimality"] == "local optimum (an upper bound)"
    assert pd.isna(printed.loc["swing_law", "optimality"])


def test_unbounded_setup_is_refused_with_a_clear_message(tmp_path):
    specs, out = tmp_path / "experiments", tmp_path / "results"
    specs.mkdir()
    path = _write(specs, CONFIG)
    sim = dict(SIM, u_bound=None)
    (specs / "small.yaml").write_text(yaml.safe_dump(sim), encoding="utf-8")
    with pytest.raises((RunError, ValueError), match="no bound on u"):
        run_specs([specs / "small.yaml", path], out)


def test_config_refuses_unknown_keys():
    with pytest.raises(ValueError, match="extra"):
        LimitsConfig.model_validate(CONFIG | {"horizon": 5})


def _roa_possible(cfg, ctx, solves, summary, tables):
    """The basin part of ``limits`` alone: plan, its solves as jobs, assembly."""
    from rwp.analyses.limits import roa_possible
    from rwp.analyses.limits.jobs import run_jobs
    from rwp.analyses.limits.roa_possible import plan_roa, roa_jobs
    from rwp.analyses.limits.solving import solver_of

    plan = plan_roa(cfg, ctx)
    jobs = roa_jobs(cfg, plan, solver_of(cfg.solver, ctx))
    solved = dict(zip(jobs, run_jobs(list(jobs.values()), ctx.jobs), strict=True))
    roa_possible(cfg, plan, solved, solves, summary, tables)


def test_roa_possible_on_a_small_grid(tmp_path):
    """Near-upright states are certified by the swing law; a mirror pair gets one answer;
    a state the law cannot bring up in time goes to the solver and is recorded."""
    from rwp.analyses import AnalysisContext

    roa = tmp_path / "roa"
    roa.mkdir()
    states = [(0, 0, -3.0, 0.0), (1, 0, -0.05, 0.0), (2, 0, 0.05, 0.0), (3, 0, 3.0, 0.0)]
    grid = pd.DataFrame(
        [
            {"controller": "IOC", "i_x1": a, "i_x2": b, "x1": x1, "x2": x2, "u_bound": 10.0}
            for a, b, x1, x2 in states
        ]
    )
    grid.to_csv(roa / "grid.csv", index=False)
    pd.DataFrame(
        [{"controller": "IOC", "u_bound": 10.0, "fraction": 0.5, "n_samples": 600}]
    ).to_csv(roa / "basin_area.csv", index=False)
    cfg = LimitsConfig.model_validate(
        CONFIG | {"roa": {"controller": {"label": "Swing", "law": "swing_ioc"}}}
    )
    solves, summary, tables = [], {}, {}
    ctx = AnalysisContext(tmp_path, tmp_path / "x.yaml")
    _roa_possible(cfg, ctx, solves, summary, tables)
    table = tables["roa_possible"]
    near = table[table["x1"].abs() < 0.1]
    assert near["swing_captured_wrapped"].all() and (near["how"] == "swing_law").all()
    far = table[table["x1"].abs() > 1.0]
    assert not far["swing_captured_wrapped"].any()
    assert far["how"].nunique() == 1  # the mirror state reuses the answer
    assert len({s["case"] for s in solves}) == 1  # one of the pair was solved
    assert summary["roa_possible_fraction_lower"] <= summary["roa_possible_fraction_upper"]
    assert summary["roa_paper_law_fraction"] == 0.5


def test_roa_under_the_other_wrapping_rule_is_refused(tmp_path):
    """One wrapping rule for the ROA: limits refuses a roa result made with the other."""
    from rwp.analyses import AnalysisContext

    roa = tmp_path / "roa"
    roa.mkdir()
    row = {"controller": "IOC", "i_x1": 0, "i_x2": 0, "x1": 0.05, "x2": 0.0, "u_bound": 10.0}
    pd.DataFrame([row]).to_csv(roa / "grid.csv", index=False)
    pd.DataFrame(
        [{"controller": "IOC", "u_bound": 10.0, "fraction": 1.0, "n_samples": 300}]
    ).to_csv(roa / "basin_area.csv", index=False)
    (roa / "summary.json").write_text(json.dumps({"wrap_x1": False}))
    cfg = LimitsConfig.model_validate(
        CONFIG | {"roa": {"controller": {"label": "Swing", "law": "swing_ioc"}}}
    )
    assert cfg.roa is not None and cfg.roa.rule.wrap_x1 is True
    ctx = AnalysisContext(tmp_path, tmp_path / "x.yaml")
    with pytest.raises(ValueError, match="wrap_x1"):
        _roa_possible(cfg, ctx, [], {}, {})
    (roa / "summary.json").write_text(json.dumps({"wrap_x1": True}))
    summary: dict = {}
    _roa_possible(cfg, ctx, [], summary, {})
    assert summary["roa_wrap_x1"] is True


def test_a_swing_up_that_passes_the_horizontal_settles_by_the_band_alone():
    """From 76 deg at |u| <= 10 the swing law falls past horizontal (summarise: fell, never
    settled) and then stays upright: swing_settling measures that, on the wrapped angle."""
    from rwp.analyses.limits import swing_settling
    from rwp.metrics import summarise
    from tests.numpy_sim import simulate

    x0 = math.radians(76.0)
    traj = simulate("swing_ioc", [x0, 0.0], 2500, u_bound=10.0)
    assert bool(summarise(traj)["fell"][0])  # the regulation metrics call it fallen
    k = swing_settling(traj, 0.02 * x0)
    assert k is not None and 0 < k < 2500
    wrapped = traj.x1[0] - 2 * math.pi * np.round(traj.x1[0] / (2 * math.pi))
    assert np.all(np.abs(wrapped[k:]) <= 0.02 * x0)
    assert np.abs(wrapped[k - 1]) > 0.02 * x0
    assert swing_settling(traj, 0.0) is None  # a band it never stays in


def test_basin_solves_in_processes_equal_the_serial_ones(tmp_path):
    """The basin's solves run as jobs in two processes give the tables a serial run gives."""
    import dataclasses
    import shutil

    from rwp.analyses import AnalysisContext
    from rwp.runs.executors import ProcessExecutor

    roa = tmp_path / "roa"
    roa.mkdir()
    states = [(0, 0, -3.0, 0.0), (1, 0, -2.0, 0.0), (2, 0, 2.0, 0.0), (3, 0, 3.1, 0.0)]
    pd.DataFrame(
        [
            {"controller": "IOC", "i_x1": a, "i_x2": b, "x1": x1, "x2": x2, "u_bound": 10.0}
            for a, b, x1, x2 in states
        ]
    ).to_csv(roa / "grid.csv", index=False)
    pd.DataFrame(
        [{"controller": "IOC", "u_bound": 10.0, "fraction": 0.5, "n_samples": 600}]
    ).to_csv(roa / "basin_area.csv", index=False)
    cfg = LimitsConfig.model_validate(
        CONFIG | {"roa": {"controller": {"label": "Swing", "law": "swing_ioc"}}}
    )
    runs = []
    for name, jobs in (("serial", None), ("processes", ProcessExecutor(2))):
        root = tmp_path / name  # each its own solve cache: nothing served from the other
        shutil.copytree(roa, root / "roa")
        ctx = AnalysisContext(root, root / "x.yaml")
        ctx = ctx if jobs is None else dataclasses.replace(ctx, jobs=jobs)
        solves, summary, tables = [], {}, {}
        _roa_possible(cfg, ctx, solves, summary, tables)
        runs.append((pd.DataFrame(solves).drop(columns="seconds"), summary, tables))
    (s0, m0, t0), (s1, m1, t1) = runs
    pd.testing.assert_frame_equal(s0, s1)
    assert m0 == m1 and len(s0) >= 2  # two states of the four were solved
    for key in t0:
        pd.testing.assert_frame_equal(t0[key], t1[key])
