"""Write the report: ``results/REPORT.md``, ``results/report.html`` and ``results/figures/``.

Everything is read and rendered in memory first; only then are the files written, each
through a temporary file and a rename, so a malformed input (:class:`ReportInputError`)
leaves the previous report untouched. Identical result files give identical report files.
The side-by-side figures, most of the rendering time, can be rendered in worker processes
while the caller does other work (:func:`start_comparisons`); the files are the same.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
from collections.abc import Collection, Sequence
from pathlib import Path

from rwp.replication import listed_names
from rwp.report.document import Image
from rwp.report.figures import (
    COMPARISON_KINDS,
    RenderedComparison,
    rendered_comparison,
    write_bytes_atomic,
)
from rwp.report.html import to_html
from rwp.report.markdown import to_markdown
from rwp.report.results import (
    ReportInputError,
    load_claim_statements,
    load_claims,
    load_deviations,
    load_experiments,
)
from rwp.report.sections import Inputs, build_document
from rwp.style import styled

MARKDOWN_NAME = "REPORT.md"
HTML_NAME = "report.html"
FIGURES_DIR = "figures"
TITLE = "rwp replication report"


class PendingComparisons:
    """The side-by-side figures of a results tree, being rendered (:func:`start_comparisons`).

    With ``jobs > 1`` and forked worker processes available, each figure kind renders in a
    worker of its own while this process goes on (e.g. with the claims check); otherwise
    :meth:`result` renders them here. Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self, results_root: Path, jobs: int = 1, names: Collection[str] | None = None
    ) -> None:
        self._root = Path(results_root)
        self._names = None if names is None else tuple(names)
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._futures: list[concurrent.futures.Future[RenderedComparison | None]] = []
        if jobs > 1:
            from rwp.runs.runner import start_method

            if start_method() == "fork":  # a spawned worker would import everything again
                self._pool = concurrent.futures.ProcessPoolExecutor(
                    max_workers=min(jobs, len(COMPARISON_KINDS)),
                    mp_context=multiprocessing.get_context("fork"),
                )
                self._futures = [
                    self._pool.submit(rendered_comparison, self._root, kind, self._names)
                    for kind in COMPARISON_KINDS
                ]

    def result(self) -> list[RenderedComparison]:
        """The rendered figures, in :data:`COMPARISON_KINDS` order (waits for the workers)."""
        if self._pool is None:
            done = [
                rendered_comparison(self._root, kind, self._names) for kind in COMPARISON_KINDS
            ]
        else:
            done = [future.result() for future in self._futures]
        return [c for c in done if c is not None]

    def close(self) -> None:
        """Stop the workers (cancelling figures not yet rendered)."""
        if self._pool is not None:
            self._pool.shutdown(wait=True, cancel_futures=True)
            self._pool = None

    def __enter__(self) -> PendingComparisons:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


def start_comparisons(
    results_root: Path, jobs: int = 1, names: Collection[str] | None = None
) -> PendingComparisons:
    """Start rendering the side-by-side figures of ``results_root`` (see
    :class:`PendingComparisons`), of the experiments ``names`` only where given."""
    return PendingComparisons(results_root, jobs, names)


@styled
def render_report(
    results_root: Path,
    experiments_dir: Path,
    *,
    rendered: Sequence[RenderedComparison] | None = None,
) -> tuple[Path, Path]:
    """Render the report of the results tree ``results_root``.

    Parameters
    ----------
    results_root : Path
        The results folder (``results/``): experiment folders with ``manifest.json``, and
        optionally ``claims.csv``.
    experiments_dir : Path
        The specs folder (``experiments/``), read for ``deviations.yaml``, for the claims'
        statements in ``claims.yaml`` (both optional) and for ``replication.yaml``: where
        it is present, only the experiments it lists are reported (:mod:`rwp.replication`).
    rendered : sequence of RenderedComparison, optional
        The side-by-side figures of this tree, already rendered
        (:meth:`PendingComparisons.result`); rendered here when not given.

    Returns
    -------
    (Path, Path)
        ``results_root/REPORT.md`` and ``results_root/report.html``.

    Raises
    ------
    ReportInputError
        A result file is malformed (the message names the file and field).
    """
    root = Path(results_root)
    if not root.is_dir():
        raise ReportInputError(f"{root}: results folder not found")
    names = listed_names(Path(experiments_dir))  # the replication's experiments only
    comps = tuple(rendered if rendered is not None else start_comparisons(root, 1, names).result())
    inputs = Inputs(
        results_root=root,
        experiments=tuple(load_experiments(root, names)),
        claims=load_claims(root),
        deviations=load_deviations(Path(experiments_dir)),
        comparisons=comps,
        comparison_dir=FIGURES_DIR,
        statements=load_claim_statements(Path(experiments_dir)),
    )
    blocks = build_document(inputs)
    comparison_files = {}
    for comp in comps:
        for fmt, data in comp.files.items():
            comparison_files[f"{FIGURES_DIR}/{comp.key}.{fmt}"] = data
    images = {}
    for block in blocks:
        if isinstance(block, Image):
            images[block.path] = (
                comparison_files.get(block.path) or (root / block.path).read_bytes()
            )
    markdown = to_markdown(blocks).encode("utf-8")
    html = to_html(blocks, images, TITLE).encode("utf-8")

    figures_dir = root / FIGURES_DIR
    for rel, data in sorted(comparison_files.items()):
        write_bytes_atomic(root / rel, data)
    if figures_dir.is_dir():
        for stale in sorted(figures_dir.glob("*_comparison.*")):
            if f"{FIGURES_DIR}/{stale.name}" not in comparison_files:
                stale.unlink()
    md_path, html_path = root / MARKDOWN_NAME, root / HTML_NAME
    write_bytes_atomic(md_path, markdown)
    write_bytes_atomic(html_path, html)
    return md_path, html_path
