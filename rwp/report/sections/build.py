"""The documents of the report, assembled from the section kinds: the report a person
reads (REPORT.md, report.html), the claims page, the provenance page and one page per
experiment."""

from __future__ import annotations

from rwp.report.document import Block, Heading, Links, Paragraph
from rwp.report.formatting import frame_table
from rwp.report.results import Experiment
from rwp.report.sections.claims import claims_section
from rwp.report.sections.common import (
    CLAIMS_PAGE,
    MAX_ROWS,
    PAPER,
    PROVENANCE_PAGE,
    REFERENCE_COLUMNS,
    REPORT_PAGE,
    Inputs,
    capped,
    experiment_page,
    titles_of,
)
from rwp.report.sections.deviations import deviations_section, deviations_summary
from rwp.report.sections.experiments import analysis_section, simulation_section
from rwp.report.sections.glossary import glossary_section
from rwp.report.sections.identified_set import identified_set_section
from rwp.report.sections.limits import limits_line, limits_section
from rwp.report.sections.matrix import matrix_section
from rwp.report.sections.provenance import provenance_section
from rwp.report.sections.published import (
    key_figure_section,
    other_figures_section,
    results_sections,
)
from rwp.report.sections.summary import summary_section
from rwp.report.sections.verdict import verdict_lines, verdict_section

TITLE = "Replication report: discrete-time inverse optimal control for a reaction wheel pendulum"
BACK = Links((("back to the report", REPORT_PAGE),))


def files_section(inputs: Inputs) -> list[Block]:
    """Links to every full table: claims, each experiment's page, provenance."""
    blocks: list[Block] = [Heading(2, "Full tables and files", "files")]
    items = [("Every claim: each row of claims.csv, the matrix, the deviations", CLAIMS_PAGE)]
    if inputs.claims is not None:
        items.append(("claims.csv (the data)", "claims.csv"))
    items.append(("Provenance: spec and code hashes, versions", PROVENANCE_PAGE))
    for exp in inputs.experiments:
        items.append((exp.title, experiment_page(exp.name)))
    blocks.append(Links(tuple(items)))
    return blocks


def header_blocks() -> list[Block]:
    return [Heading(1, TITLE, "top"), Paragraph(f"Paper: {PAPER}", style="note")]


def build_report(inputs: Inputs) -> list[Block]:
    """REPORT.md and report.html: the summary, the verdict box, the key figure, the
    glossary, one section per published result, the limits, the figures across setups, the
    deviations and links to the full tables."""
    lines = verdict_lines(inputs.results_root, inputs.claims, inputs.experiments)
    limits = limits_line(inputs.results_root, titles_of(inputs))
    return (
        header_blocks()
        + summary_section(inputs, lines, limits)
        + verdict_section(inputs, lines, limits)
        + key_figure_section(inputs)
        + glossary_section()
        + results_sections(inputs, lines)
        + identified_set_section(inputs)
        + limits_section(inputs)
        + other_figures_section(inputs)
        + deviations_summary(inputs)
        + files_section(inputs)
    )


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
