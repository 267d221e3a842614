"""Write the report: ``results/REPORT.md``, ``results/report.html`` and ``results/figures/``.

Everything is read and rendered in memory first; only then are the files written, each
through a temporary file and a rename, so a malformed input (:class:`ReportInputError`)
leaves the previous report untouched. Identical result files give identical report files.
"""

from __future__ import annotations

from pathlib import Path

from rwp.report.document import Image
from rwp.report.figures import comparisons, figure_files, write_bytes_atomic
from rwp.report.html import to_html
from rwp.report.markdown import to_markdown
from rwp.report.results import ReportInputError, load_claims, load_deviations, load_experiments
from rwp.report.sections import Inputs, build_document

MARKDOWN_NAME = "REPORT.md"
HTML_NAME = "report.html"
FIGURES_DIR = "figures"
TITLE = "rwp replication report"


def render_report(results_root: Path, experiments_dir: Path) -> tuple[Path, Path]:
    """Render the report of the results tree ``results_root``.

    Parameters
    ----------
    results_root : Path
        The results folder (``results/``): experiment folders with ``manifest.json``, and
        optionally ``claims.csv``.
    experiments_dir : Path
        The specs folder (``experiments/``), read for ``deviations.yaml`` (optional).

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
    comps = tuple(comparisons(root))
    inputs = Inputs(
        results_root=root,
        experiments=tuple(load_experiments(root)),
        claims=load_claims(root),
        deviations=load_deviations(Path(experiments_dir)),
        comparisons=comps,
        comparison_dir=FIGURES_DIR,
    )
    blocks = build_document(inputs)
    comparison_files = {}
    for comp in comps:
        for fmt, data in figure_files(comp.figure).items():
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
