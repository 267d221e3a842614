"""The terms the report uses, explained once."""

from __future__ import annotations

from rwp.report.document import Block, Fields, Heading

TERMS = (
    (
        "as printed",
        "the paper's own numbers: x₁(0) = 76°, |u| ≤ 10, Ts = 1 ms, the gains and equations "
        "as printed.",
    ),
    (
        "setup",
        "one experiment's choice of everything the paper leaves open; a column of the tables "
        "(its folder name shows on hover).",
    ),
    (
        "reading",
        "a setup that reads one ambiguous point of the paper another way, e.g. x₁(0) = 7.6° "
        "(a misplaced decimal point) or |u| ≤ 85.",
    ),
    (
        "reconstructed",
        "a setup found after the fact by the search over the readings: evidence of what the "
        "authors may have run, not a replication.",
    ),
    (
        "fragile ⚠",
        "a verdict that flips under a reasonable change of one of the replication's arbitrary "
        "choices (band, tolerance, horizon).",
    ),
    (
        "printed-sensitive †",
        "a verdict that flips when one of the paper's printed parameters changes (Ts halved "
        "or divided by ten): a finding about the paper, not about the replication.",
    ),
    (
        "non-discriminating °",
        "a claim with the same verdict in every setup: it does not tell the setups apart.",
    ),
    ("observable", "one measured quantity of the search's score; the claims on it count once."),
)


def glossary_section() -> list[Block]:
    """The terms, once."""
    return [Heading(2, "Terms", "terms"), Fields(TERMS)]
