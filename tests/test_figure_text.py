"""The report's figures as a reader meets them: no title shortened or cut (with the longest
titles the replication's specs give), every text inside the canvas of the saved file (the
project's style), the Fig. 3 setups' figures with u(t) beside x1(t), the key figure's
bands stated with how each is set, setups (and runs) told apart without colour."""

from __future__ import annotations

import io
import json
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pytest
import yaml
from matplotlib import image as mpimg
from test_report_tree import copy_of_tree

from rwp.report.figures import comparison, experiment_figures, figure_bytes, readability
from rwp.report.figures.curves import U_LABEL
from rwp.report.results import load_experiments
from rwp.style import context

ROOT = Path(__file__).resolve().parents[1]


def _longest_title(prefix: str) -> str:
    titles = [
        yaml.safe_load(p.read_text()).get("title", "")
        for p in sorted((ROOT / "experiments").glob(f"{prefix}_*.yaml"))
    ]
    return max(titles, key=len)


@pytest.fixture
def tree(tmp_path_factory, tmp_path):
    """The report tree, its experiments titled with the longest titles of the real specs."""
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    for manifest in results.glob("*/manifest.json"):
        data = json.loads(manifest.read_text())
        if data.get("kind") == "simulation":
            prefix = "fig3" if data["name"].startswith("fig3") else "fig2"
            data["title"] = _longest_title(prefix)
            manifest.write_text(json.dumps(data, indent=2))
    return results, experiments


def _titles(fig) -> list[str]:
    titles = [fig.get_suptitle()]
    for ax in fig.get_axes():
        titles += [ax.get_title(loc) for loc in ("left", "center", "right")]
    return [t for t in titles if t]


def _assert_text_whole(fig) -> None:
    """No title shortened, no text beyond the canvas of the saved PNG."""
    assert not [t for t in _titles(fig) if "…" in t]
    data = figure_bytes(fig, "png")  # as the file is written (the project's style)
    height, width = mpimg.imread(io.BytesIO(data)).shape[:2]
    assert (width, height) == tuple(np.round(fig.get_size_inches() * fig.dpi).astype(int))
    assert readability.texts_off_figure(fig) == []


def _experiment_figures(results: Path):
    for exp in load_experiments(results):
        if exp.kind != "simulation" or exp.trajectories_path() is None:
            continue
        figure = SimpleNamespace(kind=exp.figure_kind(), title=None)
        spec = SimpleNamespace(title=exp.title, setup=exp.setup, figure=figure)
        yield exp, experiment_figures(spec, exp.metrics(), exp.trajectories())


@pytest.mark.parametrize("kind", ["key", "fig2", "fig3"])
def test_report_figures_keep_every_title_whole_and_inside(tree, kind):
    results, experiments = tree
    with context():
        comp = comparison(results, kind, experiments)
        assert comp is not None
        _assert_text_whole(comp.figure)


def test_experiment_figures_keep_every_title_whole_and_inside(tree):
    results, _ = tree
    seen = 0
    with context():
        for _, figures in _experiment_figures(results):
            for fig in figures.values():
                _assert_text_whole(fig)
                seen += 1
    assert seen >= 4


def test_fig3_figures_show_u_beside_x1(tree):
    results, _ = tree
    found = 0
    with context():
        for exp, figures in _experiment_figures(results):
            if exp.figure_kind() != "fig3":
                continue
            x1_ax, u_ax = figures["fig3"].get_axes()
            assert x1_ax.get_ylabel().startswith("x₁") and u_ax.get_ylabel() == U_LABEL
            assert u_ax.get_position().x0 > x1_ax.get_position().x1  # beside, to the right
            traj = exp.trajectories()
            lines = [ln for ln in u_ax.get_lines() if not ln.get_label().startswith("_")]
            drawn = [ln.get_ydata() for ln in lines]
            runs = [traj.loc[traj.run_id == r, "u"].to_numpy() for r in traj.run_id.unique()]
            assert len(drawn) == len(runs)
            assert all(any(np.array_equal(d, r) for r in runs) for d in drawn)
            bound = float(exp.metrics()["u_bound"].iloc[0])
            dotted = {ln.get_ydata()[0] for ln in u_ax.get_lines() if ln.get_linestyle() == ":"}
            assert {bound, -bound} <= dotted
            found += 1
    assert found == 2


def test_the_u_axis_says_the_paper_gives_no_unit(tree):
    results, _ = tree
    with context():
        for exp, figures in _experiment_figures(results):
            if exp.figure_kind() == "fig2":
                assert figures["fig2"].get_axes()[2].get_ylabel() == U_LABEL


def test_both_key_panels_state_their_settling_band_and_how_it_is_set(tree):
    results, experiments = tree
    with context():
        comp = comparison(results, "key", experiments)
    panels = comp.figure.get_axes()
    assert len(panels) == 4  # x1 on top, u under each; the legends under the u panels
    for ax in panels[2:]:
        texts = [t.get_text().replace("\n", " ") for t in ax.get_legend().get_texts()]
        band = [t for t in texts if t.startswith("settling band ±")]
        assert len(band) == 1
        assert band[0].endswith(("% of |x₁(0)|)", "(absolute)"))


def _styles(lines) -> list[tuple[str, str]]:
    return [(str(ln.get_linestyle()), str(ln.get_marker())) for ln in lines]


def test_fig2_summary_tells_setups_apart_without_colour(tree):
    results, experiments = tree
    with context():
        comp = comparison(results, "fig2", experiments)
    fig = comp.figure
    (legend,) = fig.legends
    names = [t.get_text() for t in legend.get_texts()]
    setups = [h for h, n in zip(legend.legend_handles, names, strict=True)
              if not n.startswith(("hollow", "printed"))]  # fmt: skip
    assert len(setups) >= 2
    pairs = _styles(setups)
    assert all(m not in ("None", "", " ") for _, m in pairs)
    assert len(set(pairs)) == len(pairs)  # no two setups share line style and marker
    assert len({m for _, m in pairs}) == len(pairs)  # the markers alone tell them apart
    # the lines drawn use the setups' styles
    drawn = {(str(ln.get_linestyle()), ln.get_color()) for ln in fig.get_axes()[0].get_lines()}
    for handle in setups:
        assert (str(handle.get_linestyle()), handle.get_color()) in drawn


def test_runs_of_one_law_in_a_fig2_figure_have_a_marker_each(tree):
    results, _ = tree
    with context():
        for exp, figures in _experiment_figures(results):
            if exp.figure_kind() != "fig2":
                continue
            ax = figures["fig2"].get_axes()[0]
            runs = [ln for ln in ax.get_lines() if not ln.get_label().startswith("_")]
            markers = [ln.get_marker() for ln in runs]
            assert len(runs) >= 2 and len(set(markers)) == len(runs)
