"""Figures of one experiment in the paper's form: panels, one curve per run, the
continuous reference dashed for every run or for none, fell marked, y-limits that a
diverged run does not set, deterministic files. The report's figures across setups are
tested in test_figure_kinds.py."""

from __future__ import annotations

from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from matplotlib.figure import Figure
from test_report_tree import expand_runs, simulate_experiment

from rwp.report.figures import (
    OFF_AXES_NOTE,
    REFERENCE_ALL,
    REFERENCE_NONE,
    Y_PAD,
    Curve,
    experiment_captions,
    experiment_figures,
    figure_bytes,
    off_axes_note,
    y_range,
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
    """Labelled data lines (one per run) and dashed, unlabelled reference lines of an axis."""
    runs = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
    refs = [
        ln for ln in ax.get_lines() if ln.get_label().startswith("_") and ln.get_linestyle() == "--"
    ]
    return runs, refs


def _labels(legend):
    """Legend entries of the runs (the settling band's entry left out)."""
    return [t.get_text() for t in legend.get_texts() if not t.get_text().startswith("settling")]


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
    assert labels[:3] == ["5", "20", "35"] and labels[-1].replace("\n", " ") == REFERENCE_ALL
    assert labels[3].startswith("settling band ±")
    assert "×10⁶" in legend.get_title().get_text()  # q21 in units of 10^6


def test_curves_sorted_by_q21_whatever_the_run_order():
    metrics, traj = _data(IOC, [35e6, 5e6], np.degrees(0.12), with_ref=False)
    fig = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    labels = _labels(fig.get_axes()[0].get_legend())
    assert labels == ["5", "35"]
    solid, dashed = _curves(fig.get_axes()[0])
    assert dashed == []
    np.testing.assert_array_equal(solid[0].get_ydata(), traj.loc[traj.run_id == 1, "x1"])


def test_runs_that_fell_are_marked():
    metrics, traj = _data(IOC, [5e6, 20e6], 76.0, with_ref=False)
    assert metrics["fell"].all()
    fig = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    labels = _labels(fig.get_axes()[0].get_legend())
    assert labels == ["5 [fell]", "20 [fell]"]


def test_diverged_runs_are_marked():
    runs = [("Lyapunov", "lyapunov", {"k1": 3500.0, "k2": 135.0}, {"scaling": "printed"})]
    metrics, traj = simulate_experiment("e", "reading", 6.0, None, runs, False, n=400)
    assert metrics["diverged"].all()  # the printed 1/(Ts b) scaling, unsaturated
    fig = experiment_figures(_spec("fig3"), metrics, traj)["fig3"]
    labels = _labels(fig.get_axes()[1].get_legend())  # the legend stands right of u
    assert labels == ["Lyapunov [fell, diverged]"]


def test_fig3_one_x1_curve_per_controller_labelled_by_controller():
    metrics, traj = _data(FIG3, None, np.degrees(0.12), with_ref=True)
    figs = experiment_figures(_spec("fig3"), metrics, traj)
    assert set(figs) == {"fig3", "wheel_speed"}
    ax, u_ax = figs["fig3"].get_axes()  # x1, and u beside it
    solid, dashed = _curves(ax)
    assert len(solid) == 3 and len(dashed) == 3
    assert len(_curves(u_ax)[0]) == 3
    labels = _labels(u_ax.get_legend())
    # controllers sorted by label; law parameters that only differ between laws are omitted
    assert labels[:3] == ["IDA-PBC", "IOC", "Lyapunov"]
    assert labels[3].replace("\n", " ") == REFERENCE_ALL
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


def test_a_sweep_over_x1_0_is_labelled_by_x1_0_not_q21():
    m1, t1 = _data(IOC, [5e6], 2.0, with_ref=False)
    m2, t2 = _data(IOC, [5e6], 4.0, with_ref=False)
    m2["run_id"] = 1
    t2["run_id"] = 1
    metrics, traj = pd.concat([m1, m2]), pd.concat([t1, t2])
    legend = experiment_figures(_spec("fig2"), metrics, traj)["fig2"].get_axes()[0].get_legend()
    assert _labels(legend) == ["2", "4"]
    assert legend.get_title().get_text() == "x₁(0) [deg]"


def test_a_second_varying_key_is_added_to_the_label():
    m1, t1 = _data(IOC, [5e6, 20e6], 2.0, with_ref=False)
    m2, t2 = _data(IOC, [5e6, 20e6], 4.0, with_ref=False)
    m2["run_id"] += 2
    t2["run_id"] += 2
    metrics, traj = pd.concat([m1, m2]), pd.concat([t1, t2])
    legend = experiment_figures(_spec("fig2"), metrics, traj)["fig2"].get_axes()[0].get_legend()
    assert _labels(legend) == [
        "5 (x1_0_deg=2)",
        "5 (x1_0_deg=4)",
        "20 (x1_0_deg=2)",
        "20 (x1_0_deg=4)",
    ]
    assert "×10⁶" in legend.get_title().get_text()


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


def _curve(values, *, diverged=False, ref=None, label="r"):
    values = np.asarray(values, dtype=float)
    signals = {"x1": values}
    if ref is not None:
        signals["x1_ref"] = np.asarray(ref, dtype=float)
    return Curve(0, label, np.arange(values.size), signals, diverged)


def test_y_range_ignores_a_diverged_run_and_its_reference():
    calm = _curve([1.0, 0.5, 0.0])
    exploded = _curve([1.0, 3.0, np.nan], diverged=True, ref=[1.0, 40.0, 300.0])
    limits = y_range([calm, exploded], "x1")
    span = 1.0  # of the run that did not diverge
    assert limits.lo == pytest.approx(0.0 - Y_PAD * span)
    assert limits.hi == pytest.approx(1.0 + Y_PAD * span)
    assert limits.off_axes == (1,)
    assert off_axes_note([calm, exploded], limits.off_axes) == OFF_AXES_NOTE


def test_y_range_keeps_the_bounds_and_caps_x1_at_a_full_turn():
    u = Curve(0, "r", np.arange(3), {"u": np.array([2.0, -3.0, 0.0])})
    limits = y_range([u], "u", bounds=[10.0])
    assert (limits.lo, limits.hi) == pytest.approx((-10.0 - 2 * Y_PAD * 10, 10.0 + 2 * Y_PAD * 10))
    assert limits.off_axes == ()
    # every run diverged: their finite samples, with x1 capped at 2 pi
    spinning = _curve([0.5, 20.0, np.nan], diverged=True)
    capped = y_range([spinning], "x1")
    assert capped.hi == pytest.approx(2 * np.pi + Y_PAD * (2 * np.pi - 0.5))
    assert capped.off_axes == (0,)
    assert y_range([_curve([np.nan, np.nan])], "x1") is None


def test_a_diverged_run_does_not_squash_the_others_in_the_figure():
    runs = [
        ("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {"f_variant": "paper"}),
        ("Lyapunov", "lyapunov", {"k1": 3500.0, "k2": 135.0}, {"scaling": "printed"}),
    ]
    metrics, traj = simulate_experiment("e", "reading", 6.0, None, runs, False, n=400)
    assert metrics["diverged"].tolist() == [False, True]
    ax, u_ax = experiment_figures(_spec("fig3"), metrics, traj)["fig3"].get_axes()
    ioc = traj.loc[traj.run_id == 0, "x1"].to_numpy()
    lyap = traj.loc[traj.run_id == 1, "x1"].to_numpy()
    lo, hi = ax.get_ylim()
    assert lo <= ioc.min() and hi >= ioc.max()
    assert hi - lo == pytest.approx((ioc.max() - ioc.min()) * (1 + 2 * Y_PAD))
    assert np.nanmax(np.abs(lyap)) > hi  # the diverged run leaves the axes ...
    labels = [t.get_text() for t in u_ax.get_legend().get_texts()]
    assert labels[-1].replace("\n", " ") == f"↕ {OFF_AXES_NOTE}"  # ... and the legend says so


def test_a_reference_some_runs_lack_is_drawn_for_none_and_the_legend_says_so(fig2_case):
    metrics, traj = fig2_case
    traj = traj.copy()
    traj.loc[traj.run_id == 1, ["x1_ref", "x2_ref", "u_ref", "wheel_speed_ref"]] = np.nan
    fig = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    for ax in fig.get_axes():
        solid, dashed = _curves(ax)
        assert len(solid) == 3 and dashed == []  # none, though two runs have one
    labels = [t.get_text().replace("\n", " ") for t in fig.get_axes()[0].get_legend().get_texts()]
    assert labels[-1] == f"{REFERENCE_NONE}: only 2 of 3 runs have one"


def test_no_reference_at_all_gives_no_legend_entry():
    metrics, traj = _data(IOC, [5e6, 20e6], np.degrees(0.12), with_ref=False)
    fig = experiment_figures(_spec("fig2"), metrics, traj)["fig2"]
    labels = " ".join(t.get_text() for t in fig.get_axes()[0].get_legend().get_texts())
    assert "reference" not in labels
