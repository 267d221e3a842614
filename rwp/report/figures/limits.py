"""The figure of one setup of the limits analysis: x1, x2 and u of each law (the paper's,
the LQR and NMPC baselines) against the time-optimal inputs under |u| ≤ U (solid: entry
into the settling band, dashed: the origin), Euler model Eq. (4).

Drawn by :mod:`rwp.analyses.limits` from its own solves; the legend stands right of the
panels, so that no curve is covered.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import numpy as np
from matplotlib.figure import Figure
from numpy.typing import NDArray

from rwp.report.figures.panels import figure_title, grid_axes, legend_right
from rwp.style import TEXT_PT

#: Panels: signal and y label.
PANELS = (("x1", "x₁ [rad]"), ("x2", "x₂ [rad/s]"), ("u", "u"))
#: Width and height in inches (at most the report's column wide).
SIZE = (9.0, 6.6)
#: Line width of a law, and of a time-optimal input.
LAW_LW, OPTIMAL_LW = 1.0, 1.4


def limits_figure(
    experiment: str,
    t: NDArray[np.float64],
    optimal: Mapping[str, Mapping[str, NDArray[np.float64]]],
    laws: Sequence[tuple[str, Mapping[str, NDArray[np.float64]]]],
) -> Figure:
    """Three stacked panels (x1, x2, u against t) of ``laws`` (``(label, signals)``) and of
    the time-optimal ``optimal`` inputs (``{label: signals}``; a label starting
    ``time-optimal (band`` drawn solid, the others dashed), one legend right of them."""
    fig = Figure(figsize=SIZE)
    axes = grid_axes(fig, 3, 1, top=0.5, right=2.6, left=0.85, bottom=0.55, hspace=0.35)[:, 0]
    for ax, (key, ylabel) in zip(axes, PANELS, strict=True):
        for label, signals in laws:
            values = signals[key]
            ax.plot(t[: values.size], values, lw=LAW_LW, alpha=0.85, label=label)
        for label, signals in optimal.items():
            values = signals[key]
            style = "-" if label.startswith("time-optimal (band") else "--"
            ax.plot(t[: values.size], values, style, color="k", lw=OPTIMAL_LW, label=label)
        ax.set_ylabel(ylabel)
        ax.grid(True, lw=0.4, alpha=0.6)
        if key != PANELS[-1][0]:
            ax.tick_params(labelbottom=False)
    axes[-1].set_xlabel("t [s]")
    handles, labels = axes[0].get_legend_handles_labels()
    legend_right(axes[0], handles, labels, 26)
    figure_title(fig, f"{experiment}: each law against the time-optimal input, |u| ≤ U")
    for ax in axes:
        ax.tick_params(labelsize=TEXT_PT + 1)
    return fig
