"""The registry of the report's figures drawn from several result files, and their cache.

A new kind of figure is one module with a ``draw(results_root, experiments_dir, names)``
function and one entry of :data:`KINDS`. The report renders them in :data:`KINDS` order into
``results/figures/<key>.png``; a figure whose inputs (:func:`comparison_digest`) are
unchanged since it was written is read back instead of drawn (:func:`cached_comparison`).
"""

from __future__ import annotations

import hashlib
import json
from collections.abc import Collection, Sequence
from pathlib import Path

import matplotlib as mpl
from matplotlib.figure import Figure

from rwp.report.figures import baselines, profiles, search_map
from rwp.report.figures.base import Comparison, FigureKind, RenderedComparison
from rwp.report.figures.fig2 import fig2_comparison
from rwp.report.figures.fig3 import fig3_comparison
from rwp.report.figures.files import FIGURE_SUFFIXES, figure_files
from rwp.report.figures.key import KEY_FIGURE_KEY, key_comparison
from rwp.report.results import load_experiments
from rwp.style import styled


def _claims_and_limits(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    return [Path(results_root) / "claims.csv", *baselines.inputs(results_root)]


def _limits(
    results_root: Path, experiments_dir: Path | None, names: Collection[str] | None
) -> Sequence[Path]:
    return baselines.inputs(results_root)


#: The figures of the report drawn from several experiments or an analysis, in the report's
#: order: the key figure, Fig. 2's and Fig. 3's questions across setups, the search map and
#: the profiles of the search's unknowns.
KINDS: dict[str, FigureKind] = {
    "key": FigureKind(KEY_FIGURE_KEY, key_comparison, "fig3", _claims_and_limits, True),
    "fig2": FigureKind("fig2_comparison", fig2_comparison, "fig2"),
    "fig3": FigureKind("fig3_comparison", fig3_comparison, "fig3", _limits),
    "search_map": FigureKind(
        search_map.KEY, search_map.search_map, None, search_map.inputs, needs=search_map.needs
    ),
    "profiles": FigureKind(
        profiles.KEY, profiles.profiles_figure, None, profiles.inputs, needs=profiles.needs
    ),
}
COMPARISON_KINDS = tuple(KINDS)
#: Kinds drawn from ``claims.csv`` too (the key figure's best reconstruction and its overlap
#: note): looked up and drawn only once the claims of this run are written, never earlier.
AFTER_CLAIMS = frozenset(kind for kind, entry in KINDS.items() if entry.after_claims)
#: File names of each kind in ``results/figures/`` (without the extension).
COMPARISON_KEYS = {kind: entry.key for kind, entry in KINDS.items()}
#: Files of an experiment folder that are not inputs of a figure drawn from it.
NOT_INPUTS = ("run.log",)
#: The sources a figure's look depends on: this package and the style.
SOURCES = (Path(__file__).parent, Path(__file__).parents[2] / "style.py")


def comparison(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> Comparison | None:
    """The figure of ``kind`` (:data:`KINDS`), or None if it cannot be drawn (no experiment
    or file it is drawn from). ``names``: only those experiments, where given."""
    return KINDS[kind].draw(Path(results_root), experiments_dir, names)


def drawable(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> bool:
    """Whether every file the figure of ``kind`` needs (:attr:`FigureKind.needs`) exists."""
    needed = KINDS[kind].needs(Path(results_root), experiments_dir, names)
    return all(Path(p).is_file() for p in needed)


def comparisons(
    results_root: Path,
    experiments_dir: Path | None = None,
    names: Collection[str] | None = None,
) -> list[Comparison]:
    """Every figure of :data:`KINDS` that can be drawn (see :func:`comparison`)."""
    out = [
        comparison(results_root, kind, experiments_dir, names)
        for kind in COMPARISON_KINDS
        if drawable(results_root, kind, experiments_dir, names)
    ]
    return [c for c in out if c is not None]


def _sources() -> list[Path]:
    files = []
    for source in SOURCES:
        files += sorted(source.glob("*.py")) if source.is_dir() else [source]
    return files


def comparison_digest(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None,
    formats: Sequence[str],
    names: Collection[str] | None = None,
) -> str:
    """SHA-256 of everything the figure of ``kind`` is drawn from: this package's sources
    and the style, the matplotlib version, the formats, every data file (not figures) of
    the experiments it may show, its further inputs (:attr:`FigureKind.inputs`) and the
    claims' printed times (claims.yaml)."""
    entry = KINDS[kind]
    root = Path(results_root)
    digest = hashlib.sha256()
    for source in _sources():
        digest.update(source.name.encode())
        digest.update(source.read_bytes())
    digest.update(f"{mpl.__version__}|{','.join(formats)}|{kind}".encode())
    digest.update(repr(None if names is None else sorted(names)).encode())
    if entry.shows is not None:
        for exp in load_experiments(root, names):
            if exp.kind != "simulation" or exp.figure_kind() != entry.shows:
                continue
            for path in sorted(p for p in exp.path.iterdir() if p.is_file()):
                if path.suffix in FIGURE_SUFFIXES or path.name in NOT_INPUTS:
                    continue
                digest.update(f"{exp.name}/{path.name}".encode())
                digest.update(path.read_bytes())
    extra = list(entry.inputs(root, experiments_dir, names))
    if experiments_dir is not None:
        extra.append(Path(experiments_dir) / "claims.yaml")  # the published times drawn
    for path in extra:
        digest.update(path.name.encode())
        digest.update(path.read_bytes() if path.is_file() else b"absent")
    return digest.hexdigest()


def cache_record_path(results_root: Path, key: str) -> Path:
    """Where the figure ``key``'s cache record (digest, caption) is kept."""
    return Path(results_root) / "figures" / f"{key}.inputs.json"


def cached_comparison(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None,
    formats: Sequence[str],
    names: Collection[str] | None = None,
) -> RenderedComparison | None:
    """The figure of ``kind`` as rendered earlier, if its inputs are unchanged (its cache
    record holds the same :func:`comparison_digest` and every file is there); else None."""
    key = COMPARISON_KEYS[kind]
    record_path = cache_record_path(results_root, key)
    if not record_path.is_file():
        return None
    try:
        record = json.loads(record_path.read_text(encoding="utf-8"))
    except ValueError:
        return None
    digest = comparison_digest(results_root, kind, experiments_dir, formats, names)
    files = {fmt: Path(results_root) / "figures" / f"{key}.{fmt}" for fmt in formats}
    if record.get("digest") != digest or not all(p.is_file() for p in files.values()):
        return None
    return RenderedComparison(
        key,
        str(record.get("caption", "")),
        tuple(record.get("experiments", ())),
        {fmt: path.read_bytes() for fmt, path in files.items()},
        str(record.get("title", "")),
        digest,
    )


def cache_record(comp: RenderedComparison) -> bytes:
    """The cache record of a rendered figure (read back by :func:`cached_comparison`)."""
    record = {
        "digest": comp.digest,
        "caption": comp.caption,
        "title": comp.title,
        "experiments": list(comp.experiments),
    }
    return (json.dumps(record, indent=2, sort_keys=True) + "\n").encode("utf-8")


@styled
def rendered_comparison(
    results_root: Path,
    kind: str,
    experiments_dir: Path | None = None,
    formats: Sequence[str] = ("png",),
    names: Collection[str] | None = None,
) -> RenderedComparison | None:
    """The figure of ``kind`` rendered to ``formats`` (None if not drawable); taken from the
    cache (:func:`cached_comparison`) when its inputs are unchanged, so a cached reproduce
    draws nothing.

    A module-level function of picklable arguments, so worker processes can render the
    figures at the same time.
    """
    if not drawable(results_root, kind, experiments_dir, names):
        return None
    cached = cached_comparison(results_root, kind, experiments_dir, formats, names)
    if cached is not None:
        return cached
    digest = comparison_digest(results_root, kind, experiments_dir, formats, names)
    comp = comparison(results_root, kind, experiments_dir, names)
    if comp is None:
        return None
    return RenderedComparison(
        comp.key,
        comp.caption,
        comp.experiments,
        figure_files(comp.figure, formats),
        comp.title,
        digest,
    )


def comparison_figures(results_root: Path) -> dict[str, Figure]:
    """``{key: Figure}`` of every figure of :data:`KINDS` but the key figure that can be
    drawn from ``results_root`` (see :func:`comparisons`)."""
    return {c.key: c.figure for c in comparisons(results_root) if c.key != KEY_FIGURE_KEY}
