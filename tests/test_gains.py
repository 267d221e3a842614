"""Tests of the gain optimisation of eq. (33) (rwp.analyses.gains)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pytest
import yaml
from pydantic import ValidationError

from rwp.analyses import gains, registry
from rwp.metrics import summarise
from rwp.runs.executors import SerialExecutor
from tests.analysis_helpers import ThreadExecutor, assert_same_output
from tests.numpy_sim import simulate

ROOT = Path(__file__).resolve().parents[1]
SPEC = yaml.safe_load((ROOT / "experiments" / "gain_optimisation.yaml").read_text())
A, B = 78.4, 1.08


def config(**over) -> gains.GainsConfig:
    cfg = dict(SPEC["config"])
    cfg.update(over)
    return gains.GainsConfig.model_validate(cfg)


SMALL_LANDSCAPE = {
    "log10_q21": {"min": 6.0, "max": 8.0, "num": 5},
    "log10_q22": {"min": 5.0, "max": 7.0, "num": 5},
}
REF8 = {"label": "ref8", "x1": 0.12, "unit": "rad", "u_bound": 10.0}
PRINTED = {"label": "printed", "x1": 76.0, "unit": "deg", "u_bound": 10.0}


def ctx(executor=None) -> registry.AnalysisContext:
    return registry.AnalysisContext(
        ROOT / "results", ROOT / "experiments" / "x.yaml", executor or SerialExecutor()
    )


def test_objective_costs_mark_infeasible_runs():
    m = {
        "ise_x1": np.array([1.0, 2.0, 3.0, 4.0]),
        "settling_time_s": np.array([0.3, np.inf, 0.5, 0.4]),
        "settled": np.array([True, False, True, True]),
        "fell": np.array([False, False, True, False]),
        "diverged": np.array([False, False, False, True]),
    }
    np.testing.assert_array_equal(gains.OBJECTIVES["ise"].cost(m), [1.0, 2.0, np.inf, np.inf])
    np.testing.assert_array_equal(
        gains.OBJECTIVES["settling_time"].cost(m), [0.3, np.inf, np.inf, np.inf]
    )


def test_landscape_matches_direct_simulation():
    cfg = config(cases=[REF8], landscape=SMALL_LANDSCAPE)
    land = gains.landscape_grid(cfg, SerialExecutor())
    row = land.iloc[7]
    traj = simulate(
        "ioc", [[0.12, 0.0]], 1000, params={"q21": row["q21"], "q22": row["q22"]}, u_bound=10.0
    )
    m = summarise(traj)
    assert row["ise_x1"] == pytest.approx(m["ise_x1"][0], rel=1e-12)
    assert row["settling_time_s"] == pytest.approx(m["settling_time_s"][0])
    assert row["cost_ise"] == pytest.approx(m["ise_x1"][0], rel=1e-12)
    assert len(land) == 25


def test_76_degrees_with_bound_10_falls_for_every_gain():
    # a sin(76 deg) = 76.1 > b U = 10.8: x2' > 0 for x1 in [76, 104] deg whatever u is, so the
    # bar passes pi/2 from rest.
    assert A * math.sin(math.radians(76.0)) > B * 10.0
    cfg = config(
        cases=[PRINTED],
        landscape=SMALL_LANDSCAPE,
        optimiser={"seed": 0, "population": 5, "maxiter": 2},
    )
    out = gains.run(cfg, ctx())
    assert out.tables["landscape"]["fell"].all()
    assert out.summary["cases"]["printed"]["fell_for_every_gain"]
    assert np.isinf(out.tables["optimum"]["cost"]).all()


@pytest.mark.parametrize("objective", ["ise", "settling_time"])
def test_optimum_no_worse_than_paper_gains(objective):
    cfg = config(cases=[REF8], objectives=[objective])
    out = gains.run(cfg, ctx())
    t = out.tables["optimum"]
    opt = t[t["gains"] == "optimum"].iloc[0]
    paper = t[t["gains"] == "paper"].iloc[0]
    assert np.isfinite(paper["cost"])
    assert opt["cost"] <= paper["cost"]
    assert not opt["fell"]
    # the table's metrics are those of a fresh simulation of the optimal gains
    traj = simulate(
        "ioc", [[0.12, 0.0]], 1000, params={"q21": opt["q21"], "q22": opt["q22"]}, u_bound=10.0
    )
    m = summarise(traj)
    assert opt["ise_x1"] == pytest.approx(m["ise_x1"][0], rel=1e-12)
    assert opt["settling_time_s"] == pytest.approx(m["settling_time_s"][0])
    assert opt["peak_abs_u"] <= 10.0


def test_optimiser_is_seeded_and_stays_in_the_box():
    cfg = config(
        cases=[REF8],
        landscape=SMALL_LANDSCAPE,
        objectives=["ise"],
        optimiser={"seed": 3, "population": 6, "maxiter": 3, "init": "latinhypercube"},
    )
    land = gains.landscape_grid(cfg, SerialExecutor())
    one = gains.optimise(cfg, cfg.cases[0], "ise", land)
    two = gains.optimise(cfg, cfg.cases[0], "ise", land)
    assert one == two
    assert 6.0 <= one.log_q21 <= 8.0 and 5.0 <= one.log_q22 <= 7.0
    assert one.n_evaluations == 6 * (one.n_generations + 1)


def test_executor_equivalence_serial_vs_threads():
    cfg = config(
        cases=[REF8, PRINTED],
        landscape=SMALL_LANDSCAPE,
        chunk_size=10,
        n_samples=500,
        optimiser={"seed": 0, "population": 5, "maxiter": 1},
    )
    serial = gains.run(cfg, ctx(SerialExecutor()))
    threaded = gains.run(cfg, ctx(ThreadExecutor()))
    assert_same_output(serial, threaded)


def test_figure_and_captions():
    cfg = config(
        cases=[REF8],
        landscape=SMALL_LANDSCAPE,
        optimiser={"seed": 0, "population": 5, "maxiter": 1},
    )
    out = gains.run(cfg, ctx())
    assert set(out.figures) == {"gain_landscape"}
    assert set(out.captions) == set(out.figures) | set(out.tables)
    ax = out.figures["gain_landscape"].axes[0]
    marked = {line.get_label(): (line.get_xdata()[0], line.get_ydata()[0]) for line in ax.lines}
    assert marked["paper"] == pytest.approx((math.log10(32e6), math.log10(1.2e6)))
    assert "optimum" in marked


def test_spec_file_validates():
    assert SPEC["analysis"] == "gains"
    cfg = registry.get("gains").config_model.model_validate(SPEC["config"])
    x0 = {c.label: c.x0() for c in cfg.cases}
    assert x0["printed 76 deg"][0] == pytest.approx(math.radians(76.0))
    assert x0["ref8 0.12 rad"][0] == 0.12
    assert all(c.u_bound == 10.0 for c in cfg.cases)


@pytest.mark.parametrize(
    "over",
    [
        {"unknown": 1},
        {"objectives": ["mse"]},
        {"objectives": ["ise", "ise"]},
        {"cases": [REF8, REF8]},
        {"cases": [{"label": "x", "x1": 1.0}]},
        {"landscape": {"log10_q21": {"min": 7.0, "max": 6.0, "num": 3}}},
        {"optimiser": {"population": 2}},
    ],
)
def test_bad_config_refused(over):
    with pytest.raises(ValidationError):
        config(**over)


def test_near_optimal_fraction():
    costs = np.array([1.0, 1.005, 1.02, np.inf])
    assert gains.near_optimal_fraction(costs, 1.0, 0.01) == 0.5
    assert gains.near_optimal_fraction(costs, np.inf, 0.01) is None
