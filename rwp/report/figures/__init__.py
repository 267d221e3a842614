"""Figures of rwp, one module per kind, read from result files.

- :mod:`~rwp.report.figures.experiment`: one simulation experiment's figures in the paper's
  form (Fig. 2's three panels, Fig. 3's x1 per law, the wheel speed), written by the runner.
- The report's figures drawn from several result files, one module each, listed in the
  registry (:mod:`~rwp.report.figures.registry`, :data:`KINDS`): the key figure
  (:mod:`~rwp.report.figures.key`), Fig. 2's and Fig. 3's questions across setups
  (:mod:`~rwp.report.figures.fig2`, :mod:`~rwp.report.figures.fig3`, with the limits
  analysis's baselines, :mod:`~rwp.report.figures.baselines`), the search map
  (:mod:`~rwp.report.figures.search_map`) and the profiles of the search's unknowns
  (:mod:`~rwp.report.figures.profiles`).
- Shared parts: curves and their labels (:mod:`~rwp.report.figures.curves`), panels,
  legends and layouts (:mod:`~rwp.report.figures.panels`), the printed times
  (:mod:`~rwp.report.figures.published`), deterministic files
  (:mod:`~rwp.report.figures.files`) and the checks that a figure reads
  (:mod:`~rwp.report.figures.readability`).

A new kind of report figure is one module with a ``draw(results_root, experiments_dir,
names)`` function and one entry in :data:`KINDS`. Figures use the object-oriented API only
(``Figure()``, no pyplot state), and identical inputs give identical files.
"""

from rwp.report.figures.base import Comparison, FigureKind, RenderedComparison
from rwp.report.figures.curves import (
    BASELINE_NOTE,
    LAW_STYLES,
    OFF_AXES_NOTE,
    Y_CAPS,
    Y_PAD,
    Curve,
    band_half_width,
    build_curves,
    honest_title,
    sweep_column,
)
from rwp.report.figures.experiment import experiment_captions, experiment_figures
from rwp.report.figures.files import (
    compact_png,
    figure_bytes,
    figure_files,
    save_figure,
    write_bytes_atomic,
)
from rwp.report.figures.key import KEY_FIGURE_KEY, best_reconstruction, key_comparison
from rwp.report.figures.panels import (
    REFERENCE_ALL,
    REFERENCE_NONE,
    draw_panel,
    off_axes_note,
    references_drawn,
    y_range,
)
from rwp.report.figures.published import PublishedTime, mark_published, published_times
from rwp.report.figures.registry import (
    AFTER_CLAIMS,
    COMPARISON_KEYS,
    COMPARISON_KINDS,
    KINDS,
    cache_record,
    cache_record_path,
    cached_comparison,
    comparison,
    comparison_digest,
    comparison_figures,
    comparisons,
    rendered_comparison,
)

__all__ = [
    "AFTER_CLAIMS",
    "BASELINE_NOTE",
    "COMPARISON_KEYS",
    "COMPARISON_KINDS",
    "KEY_FIGURE_KEY",
    "KINDS",
    "LAW_STYLES",
    "OFF_AXES_NOTE",
    "REFERENCE_ALL",
    "REFERENCE_NONE",
    "Y_CAPS",
    "Y_PAD",
    "Comparison",
    "Curve",
    "FigureKind",
    "PublishedTime",
    "RenderedComparison",
    "band_half_width",
    "best_reconstruction",
    "build_curves",
    "cache_record",
    "cache_record_path",
    "cached_comparison",
    "compact_png",
    "comparison",
    "comparison_digest",
    "comparison_figures",
    "comparisons",
    "draw_panel",
    "experiment_captions",
    "experiment_figures",
    "figure_bytes",
    "figure_files",
    "honest_title",
    "key_comparison",
    "mark_published",
    "off_axes_note",
    "published_times",
    "references_drawn",
    "rendered_comparison",
    "save_figure",
    "sweep_column",
    "write_bytes_atomic",
    "y_range",
]
