"""A small report for one experiment (``rwp report SPEC_OR_DIR``): its figures and tables.

For a user's own experiment (``runs/<stem>/``) as much as for one of the replication: the
same sections as in the replication report (:func:`rwp.report.sections.simulation_section`,
:func:`~rwp.report.sections.analysis_section`), without claims, deviations or comparisons.
It is written beside the experiment's folder, as ``<stem>-REPORT.md`` and
``<stem>-report.html``, so the folder rwp wrote stays as it was; or, for a results folder
given with ``--out``, into that folder (the Markdown's figure links then lead back to the
experiment's folder; the HTML embeds its figures).
"""

from __future__ import annotations

import dataclasses
import os
import posixpath
from pathlib import Path

from rwp.folder import Folder
from rwp.report.document import Block, Collapsed, Heading, Image, Links, Paragraph
from rwp.report.html import to_html
from rwp.report.markdown import to_markdown
from rwp.report.results import Experiment, ReportInputError, read_json
from rwp.report.sections import Inputs, analysis_section, simulation_section


def experiment_folder(target: Path, out: Path | None = None) -> Path:
    """The results folder of ``target``: the folder itself, or for a spec file
    ``<out>/<stem>/`` (``out`` by default where ``rwp run`` writes that spec)."""
    target = Path(target)
    if target.is_dir():
        return target
    if not target.is_file():
        raise ReportInputError(f"{target}: no such spec file or results folder")
    if target.suffix.lower() not in (".yaml", ".yml"):
        raise ReportInputError(f"{target}: not a spec (.yaml) nor a results folder")
    if out is None:
        from rwp.replication import default_out

        out = default_out([target])
    return Path(out) / target.stem


def render_single(
    target: Path, out: Path | None = None, report_dir: Path | None = None
) -> tuple[Path, Path]:
    """Write the report of one experiment; returns the Markdown and HTML paths.

    Parameters
    ----------
    target
        The experiment's spec or its results folder.
    out
        For a spec: the results folder it was run into (default: where ``rwp run`` writes it).
    report_dir
        Where the two files go (made if missing); default: beside the experiment's folder.

    Raises
    ------
    ReportInputError
        No results for the experiment (run it first), or a malformed result file.
    """
    folder = experiment_folder(Path(target), out)
    manifest = read_json(folder / "manifest.json", required=False)
    if manifest is None:
        raise ReportInputError(f"{folder}: no results (manifest.json) there; run the spec first")
    exp = Experiment(folder.name, folder, manifest)
    root = folder.parent
    inputs = Inputs(
        results_root=root, experiments=(exp,), claims=None, deviations=None, comparisons=()
    )
    section = simulation_section if exp.kind == "simulation" else analysis_section
    blocks: list[Block] = [
        Heading(1, f"rwp experiment report: {exp.title}", "top"),
        Paragraph(
            f"One experiment, {exp.name}, from {folder}: its figures and tables. It is not "
            "judged against the paper's claims here (see the replication report).",
            style="note",
        ),
        *section(inputs, exp),
    ]
    # only digested figures of the experiment, read through the door (rwp.folder)
    images = {b.path: _verified(exp, root, b.path) for b in blocks if isinstance(b, Image)}
    where = root if report_dir is None else Path(report_dir)
    md_path = where / f"{exp.name}-REPORT.md"
    html_path = where / f"{exp.name}-report.html"
    here = Folder(where)
    if where != root:
        here.mkdir("")
        back = os.path.relpath(root.resolve(), where.resolve()).replace(os.sep, "/")
        markdown = to_markdown([_rebased(b, back) for b in blocks])
    else:
        markdown = to_markdown(blocks)
    here.write_bytes(md_path.name, markdown.encode("utf-8"))
    here.write_bytes(html_path.name, to_html(blocks, images, f"rwp: {exp.name}").encode("utf-8"))
    return md_path, html_path


def _rebased(block: Block, prefix: str) -> Block:
    """``block`` with its file links (relative to the results root) seen from a folder
    whose way to the root is ``prefix``; anchors (``#...``) stay as they are."""

    def move(path: str) -> str:
        return path if path.startswith("#") else posixpath.normpath(posixpath.join(prefix, path))

    if isinstance(block, Image):
        return dataclasses.replace(block, path=move(block.path))
    if isinstance(block, Links):
        return dataclasses.replace(block, items=tuple((t, move(p)) for t, p in block.items))
    if isinstance(block, Collapsed):
        return dataclasses.replace(block, blocks=tuple(_rebased(b, prefix) for b in block.blocks))
    return block


def _verified(exp: Experiment, root: Path, relative: str) -> bytes:
    """The bytes of the figure ``relative`` (to ``root``) of ``exp``, verified against its
    manifest (:meth:`rwp.report.results.Experiment.read_bytes`)."""
    prefix = f"{exp.path.name}/"
    if not relative.startswith(prefix):
        raise ReportInputError(f"{root / relative}: not a file of {exp.path}; not embedded")
    return exp.read_bytes(relative.removeprefix(prefix))
