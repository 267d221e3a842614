"""Figures that answer: published values marked, overlapping curves told apart, the LQR a
baseline, the settling band drawn, honest titles, captions that name the spec and command,
and the report's figures taken from the cache when their inputs are unchanged."""

from __future__ import annotations

import shutil
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from matplotlib.patches import Rectangle
from test_report_tree import copy_of_tree, expand_runs, simulate_experiment

import rwp.report.figures as figures
from rwp.report.figures import (
    LAW_STYLES,
    experiment_figures,
    honest_title,
    key_comparison,
    published_times,
    registry,
)
from rwp.report.render import render_report

FIG3 = [
    ("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {"f_variant": "paper"}),
    ("Lyapunov", "lyapunov", {"k1": 3500.0, "k2": 135.0}, {"scaling": "ref8"}),
    ("IDA-PBC", "idapbc", {"j1": -1.0, "alpha": 3500.0, "r2": 135.0}, {"scaling": "ref8"}),
    ("LQR", "lqr", {"q1": 1e4, "q2": 1e2, "r": 1.0}, {}),
]
CLAIMS_YAML = """\
claims:
  - id: fig3_ioc_370ms
    where: {section: "Section 4.2, Fig. 3", quote: "about 370 ms"}
    statement: "The IOC settles in about 370 ms."
    source: {kind: metrics, figure: [fig3]}
    measure: {select: {column: settling_time_s, where: {law: ioc}, aggregate: only}}
    compare: {op: approx, value: 0.37, rel: 0.1}
    unit: s
    tolerance_note: "10 %"
  - id: fig3_lyapunov_470ms
    where: {section: "Section 4.2, Fig. 3", quote: "about 470 ms"}
    statement: "The Lyapunov law settles in about 470 ms."
    source: {kind: metrics, figure: [fig3]}
    measure: {select: {column: settling_time_s, where: {law: lyapunov}, aggregate: only}}
    compare: {op: approx, value: 0.47, rel: 0.1}
    unit: s
    tolerance_note: "10 %"
  - id: fig3_ioc_360ms_conclusion
    where: {section: "Section 5 (Conclusions)", quote: "about 360 ms"}
    statement: "The IOC settles in about 360 ms."
    source: {kind: metrics, figure: [fig3]}
    measure: {select: {column: settling_time_s, where: {law: ioc}, aggregate: only}}
    compare: {op: approx, value: 0.36, rel: 0.1}
    unit: s
    tolerance_note: "10 %"
"""


def _spec(title: str = "Fig. 3, as printed", setup: str = "as_printed"):
    return SimpleNamespace(
        title=title, setup=setup, reading="", figure=SimpleNamespace(kind="fig3", title=title)
    )


@pytest.fixture(scope="module")
def fig3_case():
    runs = expand_runs(FIG3, None, np.degrees(0.12), 10.0)
    return simulate_experiment("e", "reading", np.degrees(0.12), 10.0, runs, False, n=300)


def test_lqr_is_labelled_a_baseline_and_overlapping_laws_look_different(fig3_case):
    metrics, traj = fig3_case
    ax, _ = experiment_figures(_spec(), metrics, traj)["fig3"].get_axes()  # x1, u
    lines = {ln.get_label(): ln for ln in ax.get_lines() if not ln.get_label().startswith("_")}
    assert "LQR (baseline, not in the paper)" in lines
    lyap, ida = lines["Lyapunov"], lines["IDA-PBC"]
    assert (lyap.get_linestyle(), lyap.get_linewidth(), lyap.get_marker()) != (
        ida.get_linestyle(),
        ida.get_linewidth(),
        ida.get_marker(),
    )
    assert ida.get_marker() == LAW_STYLES["idapbc"]["marker"]


def test_the_settling_band_is_drawn_from_the_metrics(fig3_case):
    metrics, traj = fig3_case
    ax, u_ax = experiment_figures(_spec(), metrics, traj)["fig3"].get_axes()
    assert not u_ax.patches  # the band is x1's
    band = 0.02 * abs(metrics["x1_0_rad"].iloc[0])  # relative band of the tree's metrics
    spans = [p for p in ax.patches if isinstance(p, Rectangle)]
    assert len(spans) == 1
    y0, y1 = sorted(spans[0].get_path().transformed(spans[0].get_patch_transform()).vertices[:, 1])[
        ::3
    ]
    assert np.isclose(y0, -band) and np.isclose(y1, band)


def test_a_run_with_changed_values_is_not_titled_as_printed(fig3_case):
    metrics, traj = fig3_case  # x1(0) = 0.12 rad, not the printed 76 deg
    fig = experiment_figures(_spec(), metrics, traj)["fig3"]
    title = fig.get_suptitle()
    assert "as printed" not in title.replace("not as printed", "")
    assert "x1_0_deg=6.875" in title
    printed = metrics.assign(x1_0_deg=76.0)
    assert honest_title("Fig. 3, as printed", printed) == "Fig. 3, as printed"
    assert honest_title("Fig. 3, a reading", metrics) == "Fig. 3, a reading"


def test_published_times_come_from_the_fig3_claims(tmp_path):
    (tmp_path / "claims.yaml").write_text(CLAIMS_YAML)
    marks = published_times(tmp_path)
    assert [(m.seconds, m.laws) for m in marks] == [(0.37, ("ioc",)), (0.47, ("lyapunov",))]
    assert published_times(tmp_path / "absent") == []


def test_key_figure_marks_the_published_times_beside_the_best_reconstruction(
    tmp_path_factory, tmp_path
):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    (experiments / "claims.yaml").write_text(CLAIMS_YAML)
    comp = key_comparison(results, experiments)
    assert comp is not None
    assert comp.experiments == ("fig3_as_printed", "fig3_reconstructed")
    axes = comp.figure.get_axes()
    assert len(axes) == 4  # x1 of each setup on top, its input u under it
    for ax in axes[:2]:
        verticals = sorted(ln.get_xdata()[0] for ln in ax.get_lines() if ln.get_linestyle() == "-.")
        assert verticals == [370.0, 470.0]
        assert [p for p in ax.patches if isinstance(p, Rectangle)]  # the band
    for ax, exp in zip(axes[2:], comp.experiments, strict=True):
        metrics = pd.read_csv(results / exp / "metrics.csv")
        bound = float(metrics["u_bound"].iloc[0])
        dotted = sorted(ln.get_ydata()[0] for ln in ax.get_lines() if ln.get_linestyle() == ":")
        assert dotted == [-bound, bound]  # the bound |u| <= U, from the run's metrics
        drawn = [ln for ln in ax.get_lines() if ln.get_linestyle() != ":"]
        peaks = [float(np.max(np.abs(ln.get_ydata()))) for ln in drawn]
        assert peaks and max(peaks) <= bound + 1e-9  # u never beyond its bound
        assert ax.get_legend() is not None  # the legend under the input panel
    assert all(ax.get_legend() is None for ax in axes[:2])  # not over the x1 data
    assert "experiments/fig3_as_printed.yaml" in comp.caption
    assert "rwp run experiments/fig3_as_printed.yaml experiments/fig3_reconstructed.yaml" in (
        comp.caption
    )


def test_comparison_captions_name_the_specs_and_the_command(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    comp = figures.comparison(results, "fig3", experiments)
    assert comp is not None
    assert "experiments/fig3_as_printed.yaml, experiments/fig3_reconstructed.yaml" in comp.caption
    assert "rwp run experiments/fig3_as_printed.yaml" in comp.caption


def test_a_cached_report_draws_nothing_until_an_input_changes(
    tmp_path_factory, tmp_path, monkeypatch
):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    render_report(results, experiments)
    before = {p.name: p.read_bytes() for p in (results / "figures").iterdir()}

    def no_drawing(*args, **kwargs):
        raise AssertionError("a figure was drawn")

    monkeypatch.setattr(registry, "comparison", no_drawing)
    render_report(results, experiments)  # every figure from the cache
    assert {p.name: p.read_bytes() for p in (results / "figures").iterdir()} == before
    metrics = results / "fig3_reconstructed" / "metrics.csv"
    metrics.write_text(metrics.read_text().replace("reconstructed", "reconstructed "))
    with pytest.raises(AssertionError, match="a figure was drawn"):
        render_report(results, experiments)


def test_the_cache_is_not_used_for_other_formats(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    render_report(results, experiments)
    assert figures.cached_comparison(results, "fig2", experiments, ("png",)) is not None
    assert figures.cached_comparison(results, "fig2", experiments, ("png", "svg")) is None
    shutil.rmtree(results / "figures")
    assert figures.cached_comparison(results, "fig2", experiments, ("png",)) is None


def test_captions_name_the_swept_column():
    runs = expand_runs([FIG3[0]], None, 2.0, 10.0)
    m1, _ = simulate_experiment("e", "reading", 2.0, 10.0, runs, False, n=50)
    m2, _ = simulate_experiment("e", "reading", 4.0, 10.0, runs, False, n=50)
    m2["run_id"] = 1
    metrics = pd.concat([m1, m2])
    caption = figures.experiment_captions(_spec(), metrics)["fig2"]
    assert "one curve per x₁(0) [deg]" in caption and "q21" not in caption
    sweep = pd.concat([m1, m1.assign(run_id=1, q21=[20e6])])
    q21 = figures.experiment_captions(_spec(), sweep)["fig2"]
    assert "one curve per q21 (legend in units of 1e6)" in q21
