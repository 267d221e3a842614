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

from rwp.folder import Folder, FolderError
from rwp.report.figures import baselines, profiles, ridge, search_map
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
    "ridge": FigureKind(ridge.KEY, ridge.ridge_figure, None, ridge.inputs, needs=ridge.needs),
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
    return all(Folder(Path(p).parent).is_file(Path(p).name) for p in needed)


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
        digest.update(_bytes(source) or b"")
    digest.update(f"{mpl.__version__}|{','.join(formats)}|{kind}".encode())
    digest.update(repr(None if names is None else sorted(names)).encode())
    if entry.shows is not None:
        for exp in load_experiments(root, names):
            if exp.kind != "simulation" or exp.figure_kind() != entry.shows:
                continue
            here = Folder(root, exp.name)  # no link followed (rwp.folder)
            for name in sorted(n for n, kind in here.entries() if kind == "file"):
                if Path(name).suffix in FIGURE_SUFFIXES or name in NOT_INPUTS:
                    continue
                digest.update(f"{exp.name}/{name}".encode())
                digest.update(here.read_bytes(name))
    extra = list(entry.inputs(root, experiments_dir, names))
    if experiments_dir is not None:
        extra.append(Path(experiments_dir) / "claims.yaml")  # the published times drawn
    for path in extra:
        digest.update(path.name.encode())
        data = _bytes(path)
        digest.update(b"absent" if data is None else data)
    return digest.hexdigest()


def _bytes(path: Path) -> bytes | None:
    """The bytes of the regular file ``path`` through the door (its last component not a
    link), None where it is absent, a link or not a regular file."""
    try:
        return Folder(path.parent).read_bytes(path.name)
    except FolderError:
        return None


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
    record holds the same :func:`comparison_digest` and every file is there with the SHA-256
    its record holds); else None (drawn again)."""
    key = COMPARISON_KEYS[kind]
    here = Folder(results_root)
    try:
        record = json.loads(here.read_bytes(f"figures/{key}.inputs.json").decode("utf-8"))
        if not isinstance(record, dict):
            return None
    except (FolderError, ValueError, RecursionError):
        return None  # absent, a link, unreadable: drawn again
    digest = comparison_digest(results_root, kind, experiments_dir, formats, names)
    if record.get("digest") != digest:
        return None
    digests = record.get("files")
    if not isinstance(digests, dict) or not all(fmt in digests for fmt in formats):
        return None  # a record without its files' digests (an older rwp): drawn again
    try:  # each file with the digest its record holds: an edited figure is drawn again
        files = {fmt: here.read_bytes(f"figures/{key}.{fmt}", digest=str(digests[fmt]))
                 for fmt in formats}  # fmt: skip
    except FolderError:
        return None
    return RenderedComparison(
        key,
        str(record.get("caption", "")),
        tuple(record.get("experiments", ())),
        files,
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
        "files": {fmt: hashlib.sha256(data).hexdigest() for fmt, data in comp.files.items()},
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
