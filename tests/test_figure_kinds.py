"""Each kind of report figure answers its question and reads at the size the report shows
it: the data drawn are the result files', the legend covers no data, titles take at most
two lines, no text falls off the figure, and text is at least 9 px as shown."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from test_report_tree import copy_of_tree, write_manifest

from rwp.report.figures import KINDS, comparison, comparison_digest, readability
from rwp.report.figures.registry import drawable
from rwp.style import REPORT_COLUMN_PX, context

#: Smallest text in pixels at the size the report shows a figure.
MIN_TEXT_PX = 9.0


@pytest.fixture
def tree(tmp_path_factory, tmp_path):
    return copy_of_tree(tmp_path_factory, tmp_path)


def assert_reads(fig) -> None:
    """The checks every report figure passes."""
    assert readability.pixel_width(fig) <= REPORT_COLUMN_PX  # shown at its full width
    assert readability.title_lines(fig) <= 2
    assert readability.legend_covers_data(fig) == []
    assert readability.texts_off_figure(fig) == []
    assert readability.smallest_text_px(fig) >= MIN_TEXT_PX


def _draw(results: Path, kind: str, experiments: Path | None = None):
    with context():
        comp = comparison(results, kind, experiments)
        if comp is not None:
            assert_reads(comp.figure)
        return comp


def _write_limits(results: Path, experiment: str, mpc_s: float, limit_s: float) -> None:
    folder = results / "limits"
    folder.mkdir(exist_ok=True)
    pd.DataFrame({"experiment": [experiment], "settled": [True], "settling_s": [mpc_s]}).to_csv(
        folder / "mpc.csv", index=False
    )
    pd.DataFrame({"experiment": [experiment], "band_limit_s": [limit_s]}).to_csv(
        folder / "limits.csv", index=False
    )
    _digested(folder)


def _markers(ax, marker: str) -> list[tuple[float, float]]:
    return [
        (float(ln.get_xdata()[0]), float(ln.get_ydata()[0]))
        for ln in ax.get_lines()
        if ln.get_marker() == marker and len(ln.get_xdata()) == 1
    ]


# --- Fig. 3: settling time per law, per setup, with the baselines --------------------------


def test_fig3_marks_each_laws_settling_time_and_the_mpc_beside_them(tree):
    results, experiments = tree
    _write_limits(results, "fig3_reconstructed", 0.2, 0.15)
    comp = _draw(results, "fig3", experiments)
    assert comp is not None and comp.experiments == ("fig3_as_printed", "fig3_reconstructed")
    (ax,) = comp.figure.get_axes()
    metrics = pd.read_csv(results / "fig3_reconstructed" / "metrics.csv")
    row = -1  # the second setup, one row below the first
    ioc = metrics.loc[metrics.law == "ioc"].iloc[0]
    (x, y) = _markers(ax, "o")[-1]
    if bool(ioc["settled"]):
        assert x == pytest.approx(ioc["settling_time_s"] * 1e3)
    assert abs(y - row) < 0.5
    ((mpc_x, mpc_y),) = _markers(ax, "v")
    assert mpc_x == pytest.approx(200.0) and abs(mpc_y - row) < 0.5  # the reconstruction's row
    assert _markers(ax, "|")[0][0] == pytest.approx(150.0)
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert any(label.startswith("NMPC") for label in labels)
    assert "as printed" in ax.get_yticklabels()[0].get_text()


def test_fig3_puts_runs_that_do_not_settle_in_their_own_column(tree):
    results, experiments = tree
    settled = pd.concat(
        pd.read_csv(results / name / "metrics.csv")["settled"]
        for name in ("fig3_as_printed", "fig3_reconstructed")
    ).astype(bool)
    assert (~settled).any()  # the printed setup's runs fall
    comp = _draw(results, "fig3", experiments)
    (ax,) = comp.figure.get_axes()
    hollow = [ln for ln in ax.get_lines() if ln.get_markerfacecolor() == "none"]
    never = ax.get_xticks()[-1]
    assert len(hollow) == int((~settled).sum())
    assert all(float(ln.get_xdata()[0]) == pytest.approx(never) for ln in hollow)
    assert ax.get_xticklabels()[-1].get_text() == "does not\nsettle"


def test_fig3_without_limits_draws_no_baseline(tree):
    results, experiments = tree
    comp = _draw(results, "fig3", experiments)
    (ax,) = comp.figure.get_axes()
    assert _markers(ax, "v") == [] and _markers(ax, "|") == []


# --- Fig. 2: q21 against the settling time and overshoot -----------------------------------


def test_fig2_draws_each_setups_settling_times_against_q21(tree):
    results, experiments = tree
    comp = _draw(results, "fig2", experiments)
    assert comp is not None
    axes = comp.figure.get_axes()
    assert [ax.get_title()[:3] for ax in axes] == ["(a)", "(b)", "(c)"]
    for name in ("fig2_as_printed", "fig2_small_angle"):
        assert name in comp.experiments
    metrics = pd.read_csv(results / "fig2_small_angle" / "metrics.csv").sort_values("q21")
    lines = [
        ln for ln in axes[1].get_lines() if ln.get_linestyle() != "None" and len(ln.get_xdata())
    ]
    overshoot = [ln.get_ydata() for ln in lines]
    assert any(np.allclose(y, metrics["overshoot_pct"]) for y in overshoot)
    q = [ln.get_xdata() for ln in lines]
    assert all(np.allclose(x, np.sort(x)) for x in q)
    assert comp.figure.legends, "one legend for the three panels, below them"


# --- the key figure -------------------------------------------------------------------------


def test_key_figure_marks_the_mpc_of_the_reconstruction_and_says_no_reference(tree):
    results, experiments = tree
    _write_limits(results, "fig3_reconstructed", 0.2, 0.15)
    comp = _draw(results, "key", experiments)
    left, right, _, right_input = comp.figure.get_axes()  # x1 on top, u under each
    assert _markers(left, "v") == []
    assert _markers(right, "v")[0][0] == pytest.approx(200.0)
    texts = [t.get_text().replace("\n", " ") for t in right_input.get_legend().get_texts()]
    assert "continuous reference: not drawn for any law" in texts


# --- the search map ------------------------------------------------------------------------


def _write_search(results: Path, printed=(76.0, 10.0)) -> None:
    folder = results / "search"
    folder.mkdir(exist_ok=True)
    rows = [
        {"x1_0_deg": x, "u_bound": u, "best_score": int(x < 10 * (u if np.isfinite(u) else 9))}
        for x in (5.0, 40.0, 76.0)
        for u in (10.0, 50.0, 90.0, np.inf)
    ]
    pd.DataFrame(rows).to_csv(folder / "map.csv", index=False)
    summary = {
        "n_observables": 13,
        "as_printed_point": {
            "setup_x1_0_deg": printed[0],
            "setup_u_bound": printed[1],
            "score": 1,
        },
        "rank1_setup": {"setup_x1_0_deg": 40.0, "setup_u_bound": 90.0},
    }
    (folder / "summary.json").write_text(json.dumps(summary))
    _digested(folder)


def test_search_map_marks_the_printed_point(tree):
    results, _ = tree
    assert not drawable(results, "search_map") and _draw(results, "search_map") is None
    _write_search(results)
    comp = _draw(results, "search_map")
    ax = comp.figure.get_axes()[0]
    printed = [ln for ln in ax.get_lines() if ln.get_label().startswith("as printed")]
    assert len(printed) == 1
    assert (printed[0].get_xdata()[0], printed[0].get_ydata()[0]) == (0.0, 76.0)  # U = 10
    assert "76°, |u| ≤ 10" in printed[0].get_label()
    (best,) = [ln for ln in ax.get_lines() if ln.get_label().startswith("best point")]
    assert (best.get_xdata()[0], best.get_ydata()[0]) == (2.0, 40.0)  # U = 90: the third
    assert "reproduces 1 of 13" in comp.caption


# --- the profiles of the search's unknowns ------------------------------------------------


def _write_profiles(results: Path, with_intervals: bool) -> pd.DataFrame:
    folder = results / "search"
    folder.mkdir(exist_ok=True)
    rows = [
        ("x1_0_deg", 70.0, 8, 13, False),
        ("x1_0_deg", 75.0, 11, 13, True),
        ("x1_0_deg", 80.0, 9, 13, False),
        ("U", 80.0, 11, 13, True),
        ("U", 85.0, 11, 13, True),
        ("U", 60.0, 7, 13, False),
        ("f_variant", "paper", 11, 13, True),
        ("f_variant", "appendix", 9, 13, False),
    ]
    frame = pd.DataFrame(rows, columns=["parameter", "value", "best_score", "max_score", "ties"])
    frame.to_csv(folder / "profiles.csv", index=False)
    if with_intervals:
        (folder / "identifiability.csv").write_text(
            "parameter,unit,lo,hi,best,closed,bound,note\n"
            "x1_0_deg,deg,74,76,75,true,closed,One sentence.\n"
            "U,,80,100,85,false,grid edge,One sentence.\n"
        )
    _digested(folder)
    return frame


def _digested(folder: Path) -> None:
    """The folder's manifest with its files' digests, as a run writes it (the report's
    figures are drawn from digested outputs only)."""
    name = folder.name
    write_manifest(folder, {"name": name, "title": name, "kind": "analysis"})


def test_profiles_draw_one_panel_per_parameter_from_the_file(tree):
    results, _ = tree
    assert _draw(results, "profiles") is None  # no profiles.csv: not computed, no figure
    frame = _write_profiles(results, with_intervals=False)
    comp = _draw(results, "profiles")
    axes = comp.figure.get_axes()
    assert [ax.get_title().split(" [")[0] for ax in axes] == ["x1_0_deg", "U", "f_variant"]
    (score,) = [ln for ln in axes[1].get_lines() if ln.get_label() == "best score"]
    mine = frame[frame.parameter == "U"].assign(v=lambda f: f.value.astype(float))
    mine = mine.sort_values("v")
    np.testing.assert_array_equal(score.get_xdata(), mine["v"])
    np.testing.assert_array_equal(score.get_ydata(), mine["best_score"])
    (ties,) = [ln for ln in axes[1].get_lines() if ln.get_label() == "tied at the best"]
    assert list(ties.get_xdata()) == [80.0, 85.0]
    assert [t.get_text() for t in axes[2].get_xticklabels()] == ["paper", "appendix"]
    assert readability.shaded_spans(axes[0]) == []


def test_profiles_shade_the_identified_interval(tree):
    results, _ = tree
    _write_profiles(results, with_intervals=True)
    comp = _draw(results, "profiles")
    x1, u, _ = comp.figure.get_axes()
    assert readability.shaded_spans(x1) == [(74.0, 76.0)]
    labels = [t.get_text().replace("\n", " ") for t in u.get_legend().get_texts()]
    assert any("80 to 100 (grid edge)" in label for label in labels)


def test_a_profile_change_changes_the_figures_digest(tree):
    results, experiments = tree
    _write_profiles(results, with_intervals=False)
    before = comparison_digest(results, "profiles", experiments, ("png",))
    path = results / "search" / "profiles.csv"
    path.write_text(path.read_text().replace(",8,", ",9,"))
    assert comparison_digest(results, "profiles", experiments, ("png",)) != before


def test_every_kind_has_a_file_of_its_own():
    keys = [entry.key for entry in KINDS.values()]
    assert len(set(keys)) == len(keys)
    assert not any(a != b and a.startswith(b) for a in keys for b in keys)


# --- one experiment's figures --------------------------------------------------------------


def test_an_experiments_figures_read_too(tree):
    from rwp.report.figures import experiment_figures
    from rwp.report.results import load_experiments

    results, _ = tree
    checked = 0
    for exp in load_experiments(results):
        if exp.kind != "simulation" or exp.figure_kind() is None:
            continue
        spec = type("Spec", (), {"title": exp.title, "setup": exp.setup, "figure": None})()
        spec.figure = type("F", (), {"kind": exp.figure_kind(), "title": exp.title})()
        with context():
            for fig in experiment_figures(spec, exp.metrics(), exp.trajectories()).values():
                assert_reads(fig)
                checked += 1
    assert checked >= 4


# --- one setup of the limits analysis ----------------------------------------------------


def test_limits_figure_draws_each_law_beside_the_time_optimal_inputs():
    from rwp.report.figures.limits import limits_figure

    t = np.arange(200) * 1e-3
    decay = {"x1": np.exp(-t / 0.05), "x2": -np.exp(-t / 0.05) / 0.05, "u": -np.ones(200)}
    slower = {k: 1.2 * v for k, v in decay.items()}
    with context():
        fig = limits_figure(
            "fig3_x",
            t,
            {"time-optimal (band)": decay, "time-optimal (origin)": decay},
            [("IOC", slower), ("NMPC", decay)],
        )
        assert_reads(fig)
    x1, x2, u = fig.get_axes()
    lines = {ln.get_label(): ln for ln in x1.get_lines()}
    np.testing.assert_array_equal(lines["IOC"].get_ydata(), slower["x1"])
    assert lines["time-optimal (band)"].get_linestyle() == "-"
    assert lines["time-optimal (origin)"].get_linestyle() == "--"
    assert [t.get_text() for t in x1.get_legend().get_texts()][:2] == ["IOC", "NMPC"]


def test_each_parameter_has_a_profile_figure_of_its_own(tree):
    from rwp.report.figures.profiles import profile_figures

    results, _ = tree
    assert profile_figures(results) == []
    _write_profiles(results, with_intervals=True)
    with context():
        figs = profile_figures(results)
        for comp in figs:
            assert_reads(comp.figure)
    assert [c.key for c in figs] == ["profile_x1_0_deg", "profile_U", "profile_f_variant"]
    (ax,) = figs[0].figure.get_axes()
    assert readability.shaded_spans(ax) == [(74.0, 76.0)]
