"""Report: figures in the paper's form and the Markdown/HTML report, read from result files."""

from rwp.report.figures import (
    comparison_figures,
    experiment_captions,
    experiment_figures,
    save_figure,
)
from rwp.report.render import render_report
from rwp.report.results import ReportInputError

__all__ = [
    "ReportInputError",
    "comparison_figures",
    "experiment_captions",
    "experiment_figures",
    "render_report",
    "save_figure",
]
