"""The profile figure of rwp.analyses.identifiability: a panel per parameter profiled, its
best scores against its values (others free, solid; at the printed a, dashed), the tied
values marked, the best score as a line, log axes for the positive scale parameters."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
from matplotlib.colors import to_rgba

from rwp.analyses import identifiability as ident

VALUES = {
    "x1_0_deg": ([60.0, 70.0, 80.0], [3, 5, 4]),
    "b_times_U": ([10.0, 20.0, math.inf], [5, 5, 2]),
    "U": ([5.0, 10.0, math.inf], [2, 5, 5]),
    "b": ([0.5, 1.08, ident.B_LIMIT], [5, 4, 4]),
    "a": ([39.2, 78.4], [5, 3]),
    "q21": ([30e6, 32e6], [4, 5]),
}


def profile(params=ident.PARAMETERS, shift: int = 0) -> pd.DataFrame:
    rows = [(p, v, s - shift) for p in params for v, s in zip(*VALUES[p], strict=True)]
    out = pd.DataFrame(rows, columns=["parameter", "value", "best_score"])
    out["max_score"] = 6
    out["ties"] = out["best_score"] == out["best_score"].max()
    return out.iloc[::-1].reset_index(drop=True)  # any order: each panel sorts by value


def test_a_panel_per_parameter_two_rows_of_three_with_the_profile_drawn():
    fig = ident.profile_figure(profile())
    axes = fig.axes
    assert [ax.get_title() for ax in axes] == [f"{p} [{ident.UNITS[p]}]"
                                               for p in ident.PARAMETERS]  # fmt: skip
    for i, (ax, p) in enumerate(zip(axes, ident.PARAMETERS, strict=True)):
        assert ax.get_subplotspec().get_geometry() == (2, 3, i, i)
        values, scores = (np.array(x, dtype=float) for x in VALUES[p])
        ok = np.isfinite(values)
        line, tied, top = ax.lines
        assert line.get_linestyle() == "-"
        assert line.get_xdata().tolist() == values[ok].tolist()  # unbounded U not drawn
        assert line.get_ydata().tolist() == scores[ok].tolist()
        marked = ok & (scores == 5)
        assert tied.get_xdata().tolist() == values[marked].tolist()
        assert tied.get_ydata().tolist() == scores[marked].tolist()
        assert to_rgba(tied.get_markerfacecolor()) == to_rgba("tab:red")
        assert list(top.get_ydata()) == [5, 5]  # the best score of all
        log = p in ("b", "a", "b_times_U", "U")
        assert ax.get_xscale() == ("log" if log else "linear"), p
        assert ax.get_ylabel() == ("best score" if i % 3 == 0 else "")
        assert (ax.get_legend() is not None) == (i == 0)
    assert fig._suptitle.get_text().startswith("Best score against each unknown")


def test_the_printed_a_profile_is_dashed_beside_the_free_one_and_labelled():
    fig = ident.profile_figure(profile(), profile(shift=1), 78.4)
    ax = fig.axes[0]
    free, free_tied, printed, printed_tied, _ = ax.lines
    assert (free.get_linestyle(), printed.get_linestyle()) == ("-", "--")
    assert to_rgba(free.get_color()) == to_rgba("0.2")
    assert to_rgba(printed.get_color()) == to_rgba("tab:blue")
    assert printed.get_ydata().tolist() == [2, 4, 3]
    assert printed_tied.get_xdata().tolist() == [70.0]  # tied within its own profile
    assert to_rgba(free_tied.get_markerfacecolor()) == to_rgba("tab:red")
    assert printed_tied.get_markerfacecolor() == "none"  # hollow
    labels = [t.get_text() for t in ax.get_legend().get_texts()]
    assert labels == ["others free", "a = 78.4"]


def test_only_the_parameters_profiled_get_a_panel():
    fig = ident.profile_figure(profile(("x1_0_deg", "b", "q21")))
    assert [ax.get_title().split()[0] for ax in fig.axes] == ["x1_0_deg", "b", "q21"]
    assert [ax.get_xscale() for ax in fig.axes] == ["linear", "log", "linear"]


def test_every_panel_lies_inside_the_figure_without_overlapping_another():
    """The panels and the title fit the figure (nothing cut off at an edge), and the figure
    fits the report's column (rwp.style.MAX_WIDTH_INCHES)."""
    from rwp.style import MAX_WIDTH_INCHES

    fig = ident.profile_figure(profile())
    assert fig.get_size_inches()[0] <= MAX_WIDTH_INCHES
    boxes = [ax.get_position() for ax in fig.axes]
    for box in boxes:
        assert 0.0 < box.x0 < box.x1 < 1.0 and 0.0 < box.y0 < box.y1 < 1.0
    for i, one in enumerate(boxes):
        for other in boxes[i + 1 :]:
            assert not one.overlaps(other)
    title_y = fig._suptitle.get_position()[1]
    assert max(box.y1 for box in boxes) < title_y <= 1.0
