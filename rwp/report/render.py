"""Write the report: ``results/REPORT.md``, ``results/report.html`` and ``results/figures/``.

Every page is written twice, as Markdown and as HTML beside it (``claims.md`` and
``claims.html``, ``figures/<experiment>.md`` and ``.html``), so the links of report.html
resolve to files shipped with it. report.html embeds its figures; the other HTML pages link
theirs (the experiments' PNG files in the results tree).

Everything is read and rendered in memory first; only then are the files written, each
through the results folder's door (:mod:`rwp.folder`: a temporary file and a rename, no
link followed on the way: a linked ``figures/`` is refused, never written through), so a
malformed input (:class:`ReportInputError`) leaves the previous report untouched. Only
verified files are embedded (:func:`rwp.runs.store.embedded_bytes`). A stale page or figure
is deleted only if the previous report's record lists it as written by the report itself
(``written`` in ``figures/report.inputs.json``). Identical result files give identical report files.
The side-by-side figures, most of the rendering time, can be rendered in worker processes
while the caller does other work (:func:`start_comparisons`); the files are the same.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
from collections.abc import Collection, Mapping, Sequence
from pathlib import Path
from typing import Any

from rwp.folder import Folder
from rwp.replication import listed_names
from rwp.report.document import Image
from rwp.report.figures import (
    AFTER_CLAIMS,
    COMPARISON_KEYS,
    COMPARISON_KINDS,
    RenderedComparison,
    cache_record,
    cache_record_path,
    cached_comparison,
    compact_png,
    rendered_comparison,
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
from rwp.report.sections import (
    Inputs,
    build_claims_document,
    build_experiment_document,
    build_provenance_document,
    build_report,
    experiment_page,
)
from rwp.runs import derived
from rwp.runs.provenance import replication_problems
from rwp.runs.store import RunError, embedded_bytes
from rwp.style import styled

MARKDOWN_NAME = "REPORT.md"
HTML_NAME = "report.html"
CLAIMS_NAME = "claims.md"
PROVENANCE_NAME = "provenance.md"
#: The HTML twin of each Markdown page (report.html for REPORT.md).
TWINS = {MARKDOWN_NAME: HTML_NAME}
FIGURES_DIR = "figures"
TITLE = "rwp replication report"


class PendingComparisons:
    """The figures of a results tree drawn from several experiments (the key figure and the
    side-by-side figures), being rendered (:func:`start_comparisons`).

    A figure whose inputs are unchanged since it was last written is read back from
    ``results/figures/`` (:func:`rwp.report.figures.cached_comparison`) and not drawn. With
    ``jobs > 1`` and forked worker processes available, each other figure renders in a
    worker of its own while this process goes on (e.g. with the claims check); otherwise
    :meth:`result` renders them here. Use as a context manager, or call :meth:`close`.
    """

    def __init__(
        self,
        results_root: Path,
        jobs: int = 1,
        experiments_dir: Path | None = None,
        formats: Sequence[str] = ("png",),
        names: Collection[str] | None = None,
    ) -> None:
        self._root = Path(results_root)
        self._names = None if names is None else tuple(names)
        self._experiments = Path(experiments_dir) if experiments_dir is not None else None
        self._formats = tuple(formats)
        self._pool: concurrent.futures.ProcessPoolExecutor | None = None
        self._futures: dict[str, concurrent.futures.Future[RenderedComparison | None]] = {}
        # A figure drawn from claims.csv (AFTER_CLAIMS) waits for result(): the claims of this
        # run may not be written yet, and the file there now may be an earlier run's.
        self._cached = {
            kind: None
            if kind in AFTER_CLAIMS
            else cached_comparison(self._root, kind, self._experiments, self._formats, self._names)
            for kind in COMPARISON_KINDS
        }
        missing = [
            kind
            for kind in COMPARISON_KINDS
            if self._cached[kind] is None and kind not in AFTER_CLAIMS
        ]
        if jobs > 1 and missing:
            from rwp.runs.runner import start_method

            if start_method() == "fork":  # a spawned worker would import everything again
                self._pool = concurrent.futures.ProcessPoolExecutor(
                    max_workers=min(jobs, len(missing)),
                    mp_context=multiprocessing.get_context("fork"),
                )
                self._futures = {
                    kind: self._pool.submit(
                        rendered_comparison,
                        self._root,
                        kind,
                        self._experiments,
                        self._formats,
                        self._names,
                    )
                    for kind in missing
                }

    def result(self) -> list[RenderedComparison]:
        """The rendered figures, in :data:`COMPARISON_KINDS` order (waits for the workers).

        Call it once this run's ``claims.csv`` is written: the figures drawn from it
        (:data:`rwp.report.figures.AFTER_CLAIMS`) are looked up and drawn here."""
        done: list[RenderedComparison | None] = []
        for kind in COMPARISON_KINDS:
            cached = self._cached[kind]
            if kind in AFTER_CLAIMS:
                cached = cached_comparison(
                    self._root, kind, self._experiments, self._formats, self._names
                )
            if cached is not None:
                done.append(cached)
            elif kind in self._futures:
                done.append(self._futures[kind].result())
            else:
                done.append(
                    rendered_comparison(
                        self._root, kind, self._experiments, self._formats, self._names
                    )
                )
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


def html_twin(rel: str) -> str:
    """The HTML page written beside the Markdown page ``rel``."""
    return TWINS.get(rel, rel[: -len(".md")] + ".html")


def start_comparisons(
    results_root: Path,
    jobs: int = 1,
    experiments_dir: Path | None = None,
    formats: Sequence[str] = ("png",),
    *,
    names: Collection[str] | None = None,
) -> PendingComparisons:
    """Start rendering the report's figures of ``results_root`` (see
    :class:`PendingComparisons`); ``formats`` adds ``svg`` where asked for; ``names``: of
    those experiments only, where given."""
    return PendingComparisons(results_root, jobs, experiments_dir, formats, names)


@styled
def render_report(
    results_root: Path,
    experiments_dir: Path,
    *,
    rendered: Sequence[RenderedComparison] | None = None,
    formats: Sequence[str] = ("png",),
    names: Collection[str] | None = None,
    env: Mapping[str, Any] | None = None,
) -> tuple[Path, Path]:
    """Render the report of the results tree ``results_root``.

    Beside it, ``figures/report.inputs.json`` records the digest of its inputs and of every
    file it wrote (:mod:`rwp.runs.derived`), by which a later run that would write the same
    files keeps them instead.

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
        The report's figures of this tree, already rendered
        (:meth:`PendingComparisons.result`); rendered (or read from the cache) here when
        not given.
    formats : sequence of str
        Formats of the report's figures when rendered here: ``png``, and ``svg`` and
        ``pdf`` where asked (``rwp.spec.schema.FIGURE_FORMATS``).
    names : collection of str, optional
        Report only these experiments (e.g. the replication's); every one where not given.
    env : mapping, optional
        :func:`rwp.runs.derived.environment_key` (code hash, package and Python versions),
        taken here where not given.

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
    if not Folder(root).is_dir():
        raise ReportInputError(f"{root}: results folder not found")
    if names is None:  # the replication's experiments only
        names = listed_names(Path(experiments_dir))
    foreign = replication_problems(root, Path(experiments_dir), list(names or ()))  # foreign
    if foreign:
        raise ReportInputError(foreign[0])
    digest = derived.report_digest(
        root, Path(experiments_dir), formats=formats, names=names, env=env
    )
    experiments = tuple(load_experiments(root, names))  # every input read and checked first
    claims = load_claims(root)
    deviations = load_deviations(Path(experiments_dir))
    statements = load_claim_statements(Path(experiments_dir))
    if rendered is None:
        pending = start_comparisons(root, 1, Path(experiments_dir), formats, names=names)
        rendered = pending.result()
    inputs = Inputs(
        results_root=root,
        experiments=experiments,
        claims=claims,
        deviations=deviations,
        comparisons=tuple(rendered),
        comparison_dir=FIGURES_DIR,
        statements=statements,
    )
    comps = tuple(rendered)  # the rendered figures (inputs.comparisons holds them too)
    report = build_report(inputs)
    documents: dict[str, tuple[list, str]] = {
        MARKDOWN_NAME: (report, ""),
        CLAIMS_NAME: (build_claims_document(inputs), ""),
        PROVENANCE_NAME: (build_provenance_document(inputs), ""),
    }
    for exp in inputs.experiments:
        documents[experiment_page(exp.name)] = (
            build_experiment_document(inputs, exp),
            FIGURES_DIR,
        )
    comparison_files = {}
    for comp in comps:
        for fmt, data in comp.files.items():
            comparison_files[f"{FIGURES_DIR}/{comp.key}.{fmt}"] = data
    records = {
        cache_record_path(root, comp.key).relative_to(root).as_posix(): cache_record(comp)
        for comp in comps
    }
    # report.html embeds the report's figures (compacted), each linked to its full file
    images = {}
    for block in report:
        if isinstance(block, Image):
            data = comparison_files.get(block.path) or _embedded(root, block.path)
            images[block.path] = compact_png(data)
    texts = {
        rel: to_markdown(blocks, base).encode("utf-8") for rel, (blocks, base) in documents.items()
    }
    pages = {
        html_twin(rel): to_html(
            blocks, images if rel == MARKDOWN_NAME else {}, TITLE, base, rel == MARKDOWN_NAME
        ).encode("utf-8")
        for rel, (blocks, base) in documents.items()
    }
    for rel, (blocks, _) in documents.items():
        for block in blocks:
            if isinstance(block, Image) and block.path not in comparison_files:
                _embedded(root, block.path, f"{root / rel}: figure {block.path}")

    here = Folder(root)
    written = {**comparison_files, **records}
    for rel, data in sorted(written.items()):
        if not (here.is_file(rel) and here.read_bytes(rel) == data):
            here.write_bytes(rel, data)
    ours = {*pages, *texts, *written}
    previous = derived.read_record(root, derived.REPORT_RECORD) or {}
    listed = previous.get("written")
    if not isinstance(listed, list):  # a record of an older rwp: its outputs of our kinds
        keys = tuple(f"{FIGURES_DIR}/{k}" for k in COMPARISON_KEYS.values())
        outputs = previous.get("outputs")
        listed = [rel for rel in (outputs if isinstance(outputs, dict) else {})
                  if isinstance(rel, str) and (rel.startswith(keys)
                                               or rel.endswith((".md", ".html")))]  # fmt: skip
    for rel in sorted(listed):
        # only what the previous report wrote itself, in its own folder, never a link's
        if isinstance(rel, str) and rel.startswith(f"{FIGURES_DIR}/") and rel not in ours:
            here.remove(rel)
    for rel, data in {**texts, **pages}.items():
        if rel not in (MARKDOWN_NAME, HTML_NAME):
            here.write_bytes(rel, data)
    md_path, html_path = root / MARKDOWN_NAME, root / HTML_NAME
    here.write_bytes(MARKDOWN_NAME, texts[MARKDOWN_NAME])
    here.write_bytes(HTML_NAME, pages[HTML_NAME])
    outputs = set(ours)
    for folder in derived.REPORT_FOLDERS:  # with any file of another's left there
        outputs.update(derived.folder_files(root, folder))
    outputs.discard(derived.REPORT_RECORD)
    derived.write_record(root, derived.REPORT_RECORD, digest, outputs, written=sorted(ours))
    return md_path, html_path


def _embedded(root: Path, relative: str, what: str | None = None) -> bytes:
    """The verified bytes of a file the report embeds or links (:func:`embedded_bytes`);
    refused with one line (:class:`ReportInputError`)."""
    try:
        return embedded_bytes(root, relative)
    except RunError as exc:
        raise ReportInputError(f"{what}: {exc}" if what else str(exc)) from None
