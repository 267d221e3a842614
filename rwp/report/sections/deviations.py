"""The deviations register (``experiments/deviations.yaml``): compact in the report, every
key on the claims page."""

from __future__ import annotations

from collections.abc import Sequence

from rwp.claims.deviations import CONSEQUENCES
from rwp.report.document import Block, Heading, Table
from rwp.report.formatting import format_value
from rwp.report.names import column_title, for_people, typeset
from rwp.report.sections.common import DEVIATION_KEYS, Inputs, missing_note, titles_of


def _register(
    inputs: Inputs, heading: Heading, keys: Sequence[str] | None, caption: str
) -> list[Block]:
    """The register under ``heading``: the given keys, or every key the entries have."""
    blocks: list[Block] = [heading]
    if inputs.deviations is None:
        return blocks + [missing_note("experiments/deviations.yaml does not exist")]
    if not inputs.deviations:
        return blocks + [missing_note("experiments/deviations.yaml lists no deviations")]
    if keys is None:  # every key; the consequence orders the rows
        present = [k for k in DEVIATION_KEYS if any(k in e for e in inputs.deviations)]
        shown = set(DEVIATION_KEYS) | {"consequence"}
        extra = sorted({str(k) for e in inputs.deviations for k in e} - shown)
        keys = present + extra
    header = tuple(keys)
    entries = by_consequence(inputs.deviations)
    rows = tuple(tuple(format_value(e.get(k)) for k in header) for e in entries)
    return blocks + [Table(header, rows, caption=caption, css_class="wrap")]


def deviations_section(inputs: Inputs) -> list[Block]:
    """The whole register, every key it has (the claims page)."""
    caption = (
        "Where the paper's equations, appendix, text and figures disagree, and the "
        "experiment that shows the effect; those that change a verdict first, then how a "
        "claim is read, a measured number, the wording."
    )
    return _register(inputs, Heading(2, "Deviations register", "deviations"), None, caption)


#: What a deviation changes, in words, most consequential first (``consequence`` of
#: experiments/deviations.yaml; :data:`rwp.claims.deviations.CONSEQUENCES`).
CONSEQUENCE_WORDS = {
    "verdict": "a verdict",
    "reading": "how a claim is read",
    "number": "a measured number only",
    "wording": "the wording only",
    "unstated": "not stated",
}


def by_consequence(entries: Sequence[dict]) -> list[dict]:
    """The entries, most consequential first (the register's order within a kind)."""
    rank = {k: i for i, k in enumerate(CONSEQUENCES)}
    return sorted(entries, key=lambda e: rank.get(str(e.get("consequence", "unstated")), 99))


def deviations_summary(inputs: Inputs) -> list[Block]:
    """The register, compact and by consequence: what it changes, where, its effect and
    the setup that shows it (the report; the id as hover text)."""
    blocks: list[Block] = [Heading(2, "Deviations, by consequence", "deviations")]
    if not inputs.deviations:
        what = "does not exist" if inputs.deviations is None else "lists no deviations"
        return blocks + [missing_note(f"experiments/deviations.yaml {what}")]
    titles = titles_of(inputs)
    rows, hover = [], []
    for entry in by_consequence(inputs.deviations):
        consequence = str(entry.get("consequence", "unstated"))
        rows.append(
            (
                CONSEQUENCE_WORDS.get(consequence, consequence),
                typeset(format_value(entry.get("where"))),
                for_people(format_value(entry.get("effect"))),
                column_title(str(entry.get("experiment", "")), titles),
            )
        )
        hover.append((str(entry.get("id", "")), "", "", str(entry.get("experiment", ""))))
    caption = (
        "Where the paper's equations, appendix, text and figures disagree, most "
        "consequential first: those that change a verdict, then how a claim is read, a "
        "measured number, the wording (every field on the claims page)."
    )
    table = Table(
        ("What it changes", "Where", "Effect", "Shown by"),
        tuple(rows),
        caption=caption,
        css_class="cards deviations",
        cell_titles=tuple(hover),
    )
    return blocks + [table]
