"""The deviations register (``experiments/deviations.yaml``): compact in the report, every
key on the claims page."""

from __future__ import annotations

from collections.abc import Sequence

from rwp.report.document import Block, Heading, Table
from rwp.report.formatting import format_value
from rwp.report.sections.common import DEVIATION_KEYS, Inputs, missing_note

#: Keys of the compact register in the report.
SUMMARY_KEYS = ("id", "where", "effect", "experiment")


def _register(
    inputs: Inputs, heading: Heading, keys: Sequence[str] | None, caption: str
) -> list[Block]:
    """The register under ``heading``: the given keys, or every key the entries have."""
    blocks: list[Block] = [heading]
    if inputs.deviations is None:
        return blocks + [missing_note("experiments/deviations.yaml does not exist")]
    if not inputs.deviations:
        return blocks + [missing_note("experiments/deviations.yaml lists no deviations")]
    if keys is None:
        present = [k for k in DEVIATION_KEYS if any(k in e for e in inputs.deviations)]
        extra = sorted({str(k) for e in inputs.deviations for k in e} - set(DEVIATION_KEYS))
        keys = present + extra
    header = tuple(keys)
    rows = tuple(tuple(format_value(e.get(k)) for k in header) for e in inputs.deviations)
    return blocks + [Table(header, rows, caption=caption, css_class="wrap")]


def deviations_section(inputs: Inputs) -> list[Block]:
    """The whole register, every key it has (the claims page)."""
    caption = (
        "Where the paper's equations, appendix, text and figures disagree, and the "
        "experiment that shows the effect."
    )
    return _register(inputs, Heading(2, "Deviations register", "deviations"), None, caption)


def deviations_summary(inputs: Inputs) -> list[Block]:
    """The register, compact: id, where, effect, experiment (the report)."""
    caption = (
        "Where the paper's equations, appendix, text and figures disagree "
        "(experiments/deviations.yaml; every field on the claims page)."
    )
    return _register(inputs, Heading(2, "Deviations found", "deviations"), SUMMARY_KEYS, caption)
