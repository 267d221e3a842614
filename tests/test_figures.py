"""Figures in the paper's form: panels, one curve per run, reference dashed, fell marked,
side-by-side columns in setup order, deterministic files."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from test_report_tree import copy_of_tree, expand_runs, simulate_experiment

from rwp.report.figures import (
    comparison_figures,
    comparisons,
    experiment_captions,
    experiment_figures,
    figure_bytes,
)

IOC = [("IOC", "ioc", {"q22": 1.2e6}, {"f_variant": "paper"})]
FIG3 = [
    ("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {"f_variant": "paper"}),
    ("Lyapunov", "lyapunov", {"k1": 3500.0, "k2": 135.0}, {"scaling": "ref8"}),
    ("IDA-PBC", "idapbc", {"j1": -1.0, "alpha": 3500.0, "r2": 135.0}, {"scaling": "ref8"}),
]


def _spec(kind: str, title: str = "T", setup: str = "as_printed") -> SimpleNamespace:
    return SimpleNamespace(
        title=title, setup=setup, reading="r", figure=SimpleNamespace(kind=kind, title=None)
    )


def _data(controllers, q21s, x1_0_deg, *, with_ref, u_bound=10.0, n=200):
    runs = expand_runs(controllers, q21s, x1_0_deg, u_bound)
    return simulate_experiment("e", "as_printed", x1_0_deg, u_bound, runs, with_ref, n=n)


def _curves(ax):
    """Solid labelled data lines (one per run) and dashed reference lines of an axis."""
    solid = [ln for ln in ax.get_lines() if ln.get_linestyle() == "-"]
    dashed = [ln for ln in ax.get_lines() if ln.get_linestyle() == "--"]
    return solid, dashed


@pytest.fixture(scope="module")
def fig2_case():
    return _data(IOC, [5e6, 20e6, 35e6], np.degrees(0.12), with_ref=True)


def test_fig2_has_three_panels_with_one_curve_per_q21(fig2_case):
    metrics, traj = fig2_case
    figs = experiment_figures(_spec("fig2"), metrics, traj)
    assert set(figs) == {"fig2", "wheel_speed"}
    fig = figs["fig2"]
    assert isinstance(fig, Figure)
    axes = fig.get_axes()
    assert len(axes) == 3
    assert [ax.get_title()[:3] for ax in axes] == ["(a)", "(b)", "(c)"]
    for ax, signal in zip(axes, ("x1", "x2", "u"), strict=True):
        solid, dashed = _curves(ax)
        assert len(solid) == 3 and len(dashed) == 3
        for run_id, line in enumerate(solid):
            expected = traj.loc[traj.run_id == run_id, signal].to_numpy()
            np.testing.assert_array_equal(line.get_ydata(), expected)
            np.testing.assert_array_equal(line.get_xdata(), np.arange(200))
        for run_id, line in enumerate(dashed):
            expected = traj.loc[traj.run_id == run_id, f"{signal}_ref"].to_numpy()
            np.testing.assert_array_equal(line.get_ydata(), expected)
    # the u panel shows the bound +-10 as dotted lines
    dotted = [ln for ln in axes[2].get_lines() if ln.get_linestyle() == ":"]
    assert sorted(ln.get_ydata()[0] for ln in dotted) == [-10.0, 10.0]


def test_fig2_legend_in_units_of_1e6_and_reference_entry(fig2_case):
    metrics, traj = fig2_case
    legend = experiment_figures(_spec("fig2"), metrics, traj)["fig2"].get_axes()[0].get_legend()
    labels = [t.get_text() for t in legend.get_texts()]
    assert labels == ["5", "20", "35", "continuous reference"]
    assert "×10⁶" in legend.get_title().get_text()  # q21 in units of 10^6


def test_curves_sorted_by_q21_whatever_the_run_order():
    metrics, traj = _data(IOC, [35e6, 5e6], np.degrees(0.12), with_ref=False)
    fig = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    labels = [t.get_text() for t in fig.get_axes()[0].get_legend().get_texts()]
    assert labels == ["5", "35"]
    solid, dashed = _curves(fig.get_axes()[0])
    assert dashed == []
    np.testing.assert_array_equal(solid[0].get_ydata(), traj.loc[traj.run_id == 1, "x1"])


def test_runs_that_fell_are_marked():
    metrics, traj = _data(IOC, [5e6, 20e6], 76.0, with_ref=False)
    assert metrics["fell"].all()
    fig = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    labels = [t.get_text() for t in fig.get_axes()[0].get_legend().get_texts()]
    assert labels == ["5 [fell]", "20 [fell]"]


def test_diverged_runs_are_marked():
    runs = [("Lyapunov", "lyapunov", {"k1": 3500.0, "k2": 135.0}, {"scaling": "printed"})]
    metrics, traj = simulate_experiment("e", "reading", 6.0, None, runs, False, n=400)
    assert metrics["diverged"].all()  # the printed 1/(Ts b) scaling, unsaturated
    fig = experiment_figures(_spec("fig3"), metrics, traj)["fig3"]
    labels = [t.get_text() for t in fig.get_axes()[0].get_legend().get_texts()]
    assert labels == ["Lyapunov [fell, diverged]"]


def test_fig3_one_x1_curve_per_controller_labelled_by_controller():
    metrics, traj = _data(FIG3, None, np.degrees(0.12), with_ref=True)
    figs = experiment_figures(_spec("fig3"), metrics, traj)
    assert set(figs) == {"fig3", "wheel_speed"}
    (ax,) = figs["fig3"].get_axes()
    solid, dashed = _curves(ax)
    assert len(solid) == 3 and len(dashed) == 3
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    # controllers sorted by label; law parameters that only differ between laws are omitted
    assert labels == ["IDA-PBC", "IOC", "Lyapunov", "continuous reference"]
    by_label = dict(zip(metrics["controller"], metrics["run_id"], strict=True))
    for line, label in zip(solid, labels, strict=False):
        expected = traj.loc[traj.run_id == by_label[label], "x1"].to_numpy()
        np.testing.assert_array_equal(line.get_ydata(), expected)


def test_wheel_speed_panel_plots_wheel_speed():
    metrics, traj = _data(FIG3[:2], None, np.degrees(0.12), with_ref=False)
    fig = experiment_figures(_spec("none"), metrics, traj)
    assert set(fig) == {"wheel_speed"}
    (ax,) = fig["wheel_speed"].get_axes()
    solid, _ = _curves(ax)
    for line, run_id in zip(solid, (0, 1), strict=True):
        np.testing.assert_array_equal(
            line.get_ydata(), traj.loc[traj.run_id == run_id, "wheel_speed"]
        )


def test_a_varying_sweep_key_is_added_to_the_label():
    m1, t1 = _data(IOC, [5e6], 2.0, with_ref=False)
    m2, t2 = _data(IOC, [5e6], 4.0, with_ref=False)
    m2["run_id"] = 1
    t2["run_id"] = 1
    metrics, traj = pd.concat([m1, m2]), pd.concat([t1, t2])
    fig = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    labels = [t.get_text() for t in fig.get_axes()[0].get_legend().get_texts()]
    assert labels == ["5 (x1_0_deg=2)", "5 (x1_0_deg=4)"]


def test_no_trajectories_no_figures(fig2_case):
    metrics, traj = fig2_case
    assert experiment_figures(_spec("fig2"), metrics, None) == {}
    assert experiment_figures(_spec("fig2"), metrics, traj.iloc[0:0]) == {}


def test_captions_count_runs_that_fell_from_the_metrics():
    metrics, _ = _data(IOC, [5e6, 20e6], 76.0, with_ref=False)
    captions = experiment_captions(_spec("fig2", title="Fig. 2 as printed"), metrics)
    assert "2 runs; 2 fell, 0 diverged" in captions["fig2"]
    assert "Fig. 2 as printed" in captions["wheel_speed"]


def test_figure_files_are_deterministic(fig2_case):
    metrics, traj = fig2_case
    first = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    second = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    for fmt in ("png", "svg"):
        assert figure_bytes(first, fmt) == figure_bytes(second, fmt)
    svg = figure_bytes(first, "svg").decode()
    assert "<dc:date>" not in svg
    assert figure_bytes(first, "png").startswith(b"\x89PNG")


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    return copy_of_tree(tmp_path_factory, tmp_path_factory.mktemp("cmp"))


def test_comparison_has_one_column_per_setup_in_setup_order(tree):
    results, _ = tree
    figs = comparison_figures(results)
    assert set(figs) == {"fig2_comparison", "fig3_comparison"}
    fig2 = figs["fig2_comparison"]
    assert len(fig2.get_axes()) == 3 * 2  # three panels for each of the two fig2 setups
    top = [ax for ax in fig2.get_axes() if ax.get_title().count("\n") >= 1]
    assert [ax.get_title().split("\n")[0] for ax in top] == [
        "Fig2 as printed [as_printed]",
        "Fig2 small angle [reading]",
    ]
    assert "x1(0) = 0.12 rad as in ref. [8]" in top[1].get_title()
    fig3 = figs["fig3_comparison"]
    assert len(fig3.get_axes()) == 2
    titles = [ax.get_title().split("\n")[0] for ax in fig3.get_axes()]
    assert titles == ["Fig3 as printed [as_printed]", "Fig3 reconstructed [reconstructed]"]


def test_comparison_curves_come_from_each_experiments_trajectories(tree):
    results, _ = tree
    fig3 = {c.key: c for c in comparisons(results)}["fig3_comparison"]
    assert fig3.experiments == ("fig3_as_printed", "fig3_reconstructed")
    traj = pd.read_csv(results / "fig3_reconstructed" / "trajectories.csv")
    metrics = pd.read_csv(results / "fig3_reconstructed" / "metrics.csv")
    solid, dashed = _curves(fig3.figure.get_axes()[1])
    assert len(solid) == len(metrics) and dashed == []
    ioc = int(metrics.loc[metrics.controller == "IOC", "run_id"].iloc[0])
    np.testing.assert_array_equal(solid[0].get_ydata(), traj.loc[traj.run_id == ioc, "x1"])
    assert "[reconstructed]" in fig3.caption
