"""Checks that a figure reads at the size the report shows it, as numbers a test can
assert on: how many lines its titles take, whether a legend covers data, whether any text
falls off the figure, and the smallest text in pixels as shown.

Written here because no plotting library measures these: they are read off matplotlib's
own layout (``get_window_extent`` after a draw).
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
from matplotlib.axes import Axes
from matplotlib.backends.backend_agg import FigureCanvasAgg
from matplotlib.figure import Figure
from matplotlib.image import AxesImage
from matplotlib.legend import Legend
from matplotlib.lines import Line2D
from matplotlib.patches import Rectangle
from matplotlib.text import Text
from matplotlib.transforms import Bbox

from rwp.style import REPORT_COLUMN_PX


def _drawn(fig: Figure) -> FigureCanvasAgg:
    canvas = FigureCanvasAgg(fig)
    canvas.draw()
    return canvas


def pixel_width(fig: Figure) -> int:
    """The figure's width in pixels as written (its size times its dpi)."""
    return round(fig.get_size_inches()[0] * fig.dpi)


def shown_scale(fig: Figure, column_px: int = REPORT_COLUMN_PX) -> float:
    """The share of its pixel width at which the report shows the figure: 1 if it fits in
    the report's column, else column / width."""
    return min(1.0, column_px / pixel_width(fig))


def title_lines(fig: Figure) -> int:
    """The most lines of any title: the figure's and each axes' (left, centre, right)."""
    titles = [fig.get_suptitle()] if hasattr(fig, "get_suptitle") else []
    for ax in fig.get_axes():
        titles += [ax.get_title(loc) for loc in ("left", "center", "right")]
    return max((t.count("\n") + 1 for t in titles if t), default=0)


def _legends(fig: Figure) -> list[Legend]:
    found = list(fig.legends)
    for ax in fig.get_axes():
        legend = ax.get_legend()
        if legend is not None:
            found.append(legend)
    return found


def _spans_axes(line: Line2D) -> bool:
    """A reference line across the whole axes (axhline/axvline): not data to keep free."""
    axes = line.axes
    if axes is None:
        return False
    return not all(line.get_transform().contains_branch_seperately(axes.transData))


def _inside(points: np.ndarray, box: Bbox) -> np.ndarray:
    return points[
        (points[:, 0] >= box.x0)
        & (points[:, 0] <= box.x1)
        & (points[:, 1] >= box.y0)
        & (points[:, 1] <= box.y1)
    ]


def _points(ax: Axes) -> Iterator[np.ndarray]:
    """Display coordinates of the data drawn on ``ax`` (the vertices of its lines, the
    points of its collections) that lie inside its axes box."""
    box = ax.get_window_extent()
    for line in ax.get_lines():
        if not line.get_visible() or _spans_axes(line):
            continue
        xy = np.column_stack([line.get_xdata(orig=False), line.get_ydata(orig=False)])
        xy = xy.astype(float)
        xy = xy[np.isfinite(xy).all(axis=1)]
        if xy.size:
            yield _inside(line.get_transform().transform(xy), box)
    for collection in ax.collections:
        offsets = np.asarray(collection.get_offsets(), dtype=float)
        if offsets.size:
            yield _inside(collection.get_offset_transform().transform(offsets), box)


def legend_covers_data(fig: Figure) -> list[str]:
    """The legends (by their first entry) that lie over data: a drawn point of a line or
    collection inside the legend's box, or any overlap with an axes showing an image."""
    _drawn(fig)
    covering = []
    for legend in _legends(fig):
        box: Bbox = legend.get_window_extent()
        name = legend.get_texts()[0].get_text() if legend.get_texts() else "legend"
        for ax in fig.get_axes():
            if not ax.get_visible():
                continue
            if any(isinstance(a, AxesImage) for a in ax.get_images()) and box.overlaps(
                ax.get_window_extent()
            ):
                covering.append(name)
                break
            hit = False
            for points in _points(ax):
                if points.size and _inside(points, box).size:
                    hit = True
                    break
            if hit:
                covering.append(name)
                break
    return covering


def texts_off_figure(fig: Figure, tolerance: float = 1.0) -> list[str]:
    """Texts (and legends) that reach beyond the figure's edges: cut off in the file."""
    _drawn(fig)
    frame = fig.bbox
    out = []
    items: list[Text | Legend] = [*_legends(fig), *_texts(fig)]
    for item in items:
        if isinstance(item, Text) and (not item.get_visible() or not item.get_text()):
            continue
        box = item.get_window_extent()
        if (
            box.x0 < frame.x0 - tolerance
            or box.y0 < frame.y0 - tolerance
            or box.x1 > frame.x1 + tolerance
            or box.y1 > frame.y1 + tolerance
        ):
            out.append(item.get_text() if isinstance(item, Text) else "legend")
    return out


def _hidden_ticks(fig: Figure) -> set[int]:
    """Ids of the tick labels outside their axis's view (kept by matplotlib, not drawn)."""
    hidden: set[int] = set()
    for ax in fig.get_axes():
        for axis in (ax.xaxis, ax.yaxis):
            lo, hi = sorted(axis.get_view_interval())
            pad = 1e-9 * max(abs(lo), abs(hi), 1.0)
            for tick in [*axis.get_major_ticks(), *axis.get_minor_ticks()]:
                if not lo - pad <= tick.get_loc() <= hi + pad:
                    hidden.update((id(tick.label1), id(tick.label2)))
    return hidden


def _texts(fig: Figure) -> list[Text]:
    """The texts drawn: visible, not empty, not a tick label outside its axis's view."""
    hidden = _hidden_ticks(fig)
    return [
        t
        for t in fig.findobj(Text)
        if t.get_visible() and t.get_text().strip() and id(t) not in hidden
    ]


def smallest_text_px(fig: Figure, column_px: int = REPORT_COLUMN_PX) -> float:
    """The smallest font size among the figure's visible texts, in pixels at the size the
    report shows the figure (:func:`shown_scale`)."""
    _drawn(fig)
    sizes = [float(t.get_fontsize()) for t in _texts(fig)]
    if not sizes:
        return float("inf")
    return min(sizes) * fig.dpi / 72.0 * shown_scale(fig, column_px)


def shaded_spans(ax: Axes) -> list[tuple[float, float]]:
    """``(lo, hi)`` in data units along x of the vertical spans shaded on ``ax``."""
    spans = []
    for patch in ax.patches:
        if isinstance(patch, Rectangle) or patch.__class__.__name__ == "Polygon":
            path = patch.get_path().transformed(patch.get_patch_transform())
            xs = np.asarray(path.vertices, dtype=float)[:, 0]
            spans.append((float(xs.min()), float(xs.max())))
    return spans
