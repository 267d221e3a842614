"""What a figure of the report is: a drawn figure with its caption (:class:`Comparison`),
the same rendered to file bytes (:class:`RenderedComparison`), and a kind of figure
(:class:`FigureKind`: how it is drawn and from which files), the entries of the registry
(:mod:`rwp.report.figures.registry`)."""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path

from matplotlib.figure import Figure


@dataclass(frozen=True)
class Comparison:
    """A figure drawn from several result files, its caption and the experiments it shows;
    ``title`` is the figure's short title (the report's alt text)."""

    key: str
    figure: Figure
    caption: str
    experiments: tuple[str, ...]
    title: str = ""


@dataclass(frozen=True)
class RenderedComparison:
    """A figure of the registry rendered to files (``{"png": bytes, ...}``); ``digest`` is
    the digest of its inputs (:func:`rwp.report.figures.registry.comparison_digest`)."""

    key: str
    caption: str
    experiments: tuple[str, ...]
    files: dict[str, bytes] = field(repr=False)
    title: str = ""
    digest: str = ""


#: ``draw(results_root, experiments_dir, names)``: the figure, or None if not drawable.
Draw = Callable[[Path, Path | None, Collection[str] | None], Comparison | None]
#: ``inputs(results_root, experiments_dir, names)``: the files the figure is drawn from,
#: beyond the experiment folders of its ``shows`` kind (hashed for the cache; absent files
#: count as absent).
Inputs = Callable[[Path, Path | None, Collection[str] | None], Sequence[Path]]


def no_inputs(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    """No file beyond the experiment folders."""
    return ()


@dataclass(frozen=True)
class FigureKind:
    """One kind of report figure.

    Attributes
    ----------
    key : str
        File stem in ``results/figures/``.
    draw : Draw
        Draws the figure from the result files.
    shows : str or None
        Figure kind of the experiments whose folders it reads (``fig2``/``fig3``), or None.
    inputs : Inputs
        Further files it reads (claims.csv, results/search/..., results/limits/...).
    after_claims : bool
        Drawn from this run's ``claims.csv``: looked up only once the claims are written.
    needs : Inputs
        Files that must all exist for the figure to be drawn: without them it is not
        drawn at all (a figure of an analysis that did not run).
    """

    key: str
    draw: Draw
    shows: str | None = None
    inputs: Inputs = no_inputs
    after_claims: bool = False
    needs: Inputs = no_inputs
