"""The documents of the report, assembled from the section kinds: the report a person
reads (REPORT.md, report.html), the claims page, the provenance page and one page per
experiment."""

from __future__ import annotations

from dataclasses import replace

from rwp.report.document import Block, Heading, Image, Links, Paragraph, Table
from rwp.report.formatting import frame_table
from rwp.report.names import for_people
from rwp.report.results import Experiment
from rwp.report.sections.abstract import abstract_section
from rwp.report.sections.article import (
    discussion_section,
    introduction_section,
    limitations_section,
    methods_section,
    reproducibility_section,
)
from rwp.report.sections.claims import claims_section
from rwp.report.sections.common import (
    MAX_ROWS,
    PAPER,
    REFERENCE_COLUMNS,
    REPORT_PAGE,
    Inputs,
    capped,
    titles_of,
)
from rwp.report.sections.deviations import deviations_section, deviations_summary
from rwp.report.sections.experiments import analysis_section, simulation_section
from rwp.report.sections.glossary import glossary_section
from rwp.report.sections.headline import headline_line
from rwp.report.sections.identified_set import identified_set_section
from rwp.report.sections.limits import limits_line, limits_section
from rwp.report.sections.matrix import matrix_section
from rwp.report.sections.provenance import provenance_section
from rwp.report.sections.published import (
    key_figure_section,
    other_figures_section,
    results_sections,
)
from rwp.report.sections.verdict import verdict_lines, verdict_section

TITLE = "Replication report: discrete-time inverse optimal control for a reaction wheel pendulum"
BACK = Links((("back to the report", REPORT_PAGE),))


def header_blocks() -> list[Block]:
    return [Heading(1, TITLE, "top"), Paragraph(f"Paper: {PAPER}", style="note")]


#: The search's figures, shown under "What the data can and cannot tell".
SEARCH_FIGURES = ("identified_ridge", "search_map", "profiles")


def data_tell_section(inputs: Inputs) -> list[Block]:
    """What the data can and cannot tell: the search's identified set
    (:func:`~rwp.report.sections.identified_set.identified_set_section`, its own heading
    dropped) and its figures."""
    told = [b for b in identified_set_section(inputs) if not isinstance(b, Heading)]
    figures = [
        Image(f"{inputs.comparison_dir}/{c.key}.png", c.caption, c.title)
        for c in inputs.comparisons
        if c.key in SEARCH_FIGURES
    ]
    if not told and not figures:
        return []
    return [Heading(2, "What the data can and cannot tell", "identified-set"), *told, *figures]


def _other_figures(inputs: Inputs) -> list[Block]:
    """Figures across setups that no result section shows and that are not the search's."""
    blocks = other_figures_section(inputs)
    rest = [
        b for b in blocks[1:] if not any(f"/{k}." in getattr(b, "path", "") for k in SEARCH_FIGURES)
    ]
    return blocks[:1] + rest if rest else []


def build_report(inputs: Inputs) -> list[Block]:
    """REPORT.md and report.html, as a replication article: the abstract, the verdict box
    (the headline claim first), the key figure, the introduction, the methods, one result
    a section (and the physical limits), what the data can and cannot tell, the
    discussion and conclusion, the limitations, the deviations by consequence and the
    reproducibility section (commands, provenance, every file) last."""
    lines = verdict_lines(inputs.results_root, inputs.claims, inputs.experiments)
    titles = titles_of(inputs)
    limits = limits_line(inputs.results_root, titles)
    headline = headline_line(inputs.results_root, inputs.claims, titles)
    results: list[Block] = results_sections(inputs, lines) + limits_section(inputs)
    blocks = (
        header_blocks()
        + abstract_section(inputs, lines)
        + verdict_section(inputs, lines, limits, first=[headline] if headline else [])
        + key_figure_section(inputs)
        + introduction_section()
        + methods_section(inputs)
        + ([Heading(2, "Results", "results")] + results if results else [])
        + _other_figures(inputs)
        + data_tell_section(inputs)
        + discussion_section()
        + limitations_section()
        + deviations_summary(inputs)
        + reproducibility_section(inputs)
    )
    return [_for_people(b) for b in blocks]


def _for_people(block: Block) -> Block:
    """Captions and notes of the report without file, spec and column names
    (:func:`rwp.report.names.for_people`): those are in the Reproducibility section."""
    if isinstance(block, Image | Table) and block.caption:
        return replace(block, caption=for_people(block.caption))
    if isinstance(block, Paragraph) and block.style == "note":
        return replace(block, text=for_people(block.text))
    return block


def build_claims_document(inputs: Inputs) -> list[Block]:
    """claims.md: the claims matrix, the full claims table and the deviations register."""
    head: list[Block] = [Heading(1, "Claims: every evaluation", "claims-top"), BACK]
    return (
        head
        + matrix_section(inputs)
        + claims_section(inputs)
        + glossary_section()
        + deviations_section(inputs)
    )


def build_provenance_document(inputs: Inputs) -> list[Block]:
    """provenance.md."""
    return [Heading(1, "Provenance", "provenance-top"), BACK, *provenance_section(inputs)]


def build_experiment_document(inputs: Inputs, exp: Experiment) -> list[Block]:
    """The experiment's page (:func:`experiment_page`): header, figures, full metrics,
    reference, claims."""
    head: list[Block] = [BACK]
    if exp.kind != "simulation":
        return head + analysis_section(inputs, exp)
    metrics = exp.metrics()
    blocks = head + simulation_section(inputs, exp, metrics)
    if metrics is not None and any(c.startswith("ref_") for c in metrics.columns):
        cols = ("run_id", "controller", "q21", "x1_0_deg", "u_bound") + REFERENCE_COLUMNS
        blocks.append(Heading(4, "Continuous-time reference", "reference"))
        blocks.append(
            frame_table(
                metrics,
                cols,
                caption="Discrete run against the continuous plant under the same sampled "
                "controller (ref_*), differences (ref_d_*) and max state differences."
                + capped(metrics, f"{exp.name}/metrics.csv"),
                max_rows=MAX_ROWS,
            )
        )
    return blocks
