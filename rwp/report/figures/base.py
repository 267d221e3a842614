"""What a figure of the report is: a drawn figure with its caption (:class:`Comparison`),
the same rendered to file bytes (:class:`RenderedComparison`), and a kind of figure
(:class:`FigureKind`: how it is drawn and from which files), the entries of the registry
(:mod:`rwp.report.figures.registry`)."""

from __future__ import annotations

from collections.abc import Callable, Collection, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd
from matplotlib.figure import Figure

from rwp.report.results import Experiment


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


def rebuild_sentence(experiments: Sequence[Experiment]) -> str:
    """The caption's closing sentence: the specs of ``experiments`` and the command that
    rebuilds one ("" when none names its spec)."""
    specs = [str(e.manifest.get("spec_file") or "") for e in experiments]
    specs = [s for s in specs if s]
    if not specs:
        return ""
    return (
        f" Specs: {', '.join(specs)}; rebuild one with rwp run <spec>, e.g. "
        f"rwp run {specs[0]}, then rwp report."
    )


def horizon_ms(frames: Sequence[pd.DataFrame], default: float = 1000.0) -> float:
    """The longest horizon of the runs of ``frames`` (metrics.csv ``n_samples`` times
    ``Ts``) in milliseconds; ``default`` for a frame without those columns."""
    return max(
        float(m["n_samples"].iloc[0]) * float(m["Ts"].iloc[0]) * 1e3
        if {"n_samples", "Ts"} <= set(m.columns)
        else default
        for m in frames
    )
