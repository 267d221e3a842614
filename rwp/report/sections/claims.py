"""The claims list: every row of claims.csv, on its page (claims.md, claims.html)."""

from __future__ import annotations

import pandas as pd

from rwp.report.document import Block, Heading, Table, verdict_text
from rwp.report.formatting import format_value
from rwp.report.names import column_title
from rwp.report.results import setup_rank
from rwp.report.sections.common import (
    Inputs,
    beyond_paper,
    claim_name,
    missing_note,
    setup_name,
    titles_of,
    verdict_class,
)
from rwp.report.sections.reader import parsed

# --- claims -------------------------------------------------------------------------------


#: Columns of claims.csv shown beside the claim, the setup and the reason, where present.
SHOWN_COLUMNS = (
    "published",
    "measured",
    "verdict",
    "margin",
    "robustness",
    "flipped_by",
    "printed_ts_sensitive",
    "beyond_paper",
)


def claims_table(
    inputs: Inputs, claims: pd.DataFrame, caption: str = "", css_class: str = "claims"
) -> Table:
    """Rows of claims.csv, one line each: the claim by its statement (its id as hover text),
    the setup by its title, the columns of :data:`SHOWN_COLUMNS` present, the reason
    (wrapping); sortable and filterable in HTML."""
    columns = [c for c in SHOWN_COLUMNS if c in claims.columns]
    header = ("claim", "setup", *columns, "reason")
    rows, tips = [], []
    titles = titles_of(inputs)
    for rec in claims.itertuples(index=False):
        row = rec._asdict()
        cells = [
            verdict_text(format_value(row[c]))
            if c == "verdict"
            else format_value(parsed(row[c]), "" if c == "measured" else c)
            for c in columns
        ]
        rows.append(
            (
                claim_name(inputs, str(row["claim_id"])),
                column_title(str(row["experiment"]), titles) if row["experiment"] else row["setup"],
                *cells,
                format_value(row["reason"]),
            )
        )
        hover = f"{setup_name(inputs, str(row['experiment']), short=False)} ({row['experiment']})"
        tips.append((str(row["claim_id"]), hover, *([""] * len(columns)), ""))
    return Table(
        header,
        tuple(rows),
        caption=caption,
        row_classes=tuple(verdict_class(v) for v in claims["verdict"]),
        css_class=css_class,
        cell_titles=tuple(tips),
        sortable=True,
    )


def verdict_counts(inputs: Inputs) -> Table:
    """Verdicts (rows) per setup (columns), claims beyond the paper in a column apart."""
    claims = inputs.claims
    assert claims is not None
    apart = beyond_paper(claims)
    groups = [
        (str(s), claims[(claims["setup"].astype(str) == s) & ~apart])
        for s in sorted(set(claims.loc[~apart, "setup"].astype(str)), key=setup_rank)
    ]
    if apart.any():
        groups.append(("beyond the paper", claims[apart]))
    verdicts = sorted(set(claims["verdict"].astype(str)))
    rows = tuple(
        (
            verdict_text(v),
            *(format_value(int((g["verdict"].astype(str) == v).sum())) for _, g in groups),
        )
        for v in verdicts
    )
    header = ("verdict", *(SETUP_LABELS.get(name, name) for name, _ in groups))
    return Table(header, rows, caption="Verdicts per setup (counts of rows of claims.csv).")


#: Column headings of the setups in the counts.
SETUP_LABELS = {"as_printed": "as printed", "reading": "readings", "reconstructed": "reconstructed"}


def claims_section(inputs: Inputs) -> list[Block]:
    """The claims table (``results/claims.csv``), rows coloured by verdict."""
    blocks: list[Block] = [Heading(2, "Every claim", "claims")]
    if inputs.claims is None:
        return blocks + [
            missing_note("results/claims.csv has not been written (it is written by rwp check)")
        ]
    if not len(inputs.claims):
        return blocks + [missing_note("results/claims.csv holds no claims")]
    blocks.append(verdict_counts(inputs))
    blocks.append(
        claims_table(
            inputs,
            inputs.claims,
            "Published against measured, per claim and setup (hover a claim for its id, a "
            "setup for its folder; click a heading to sort).",
        )
    )
    return blocks


def claims_for(inputs: Inputs, name: str) -> list[Block]:
    """The rows of claims.csv an experiment decides (its page)."""
    if inputs.claims is None or "experiment" not in inputs.claims.columns:
        return []
    mine = inputs.claims[inputs.claims["experiment"].astype(str) == name]
    if not len(mine):
        return []
    caption = f"Claims decided by {name} (rows of the claims table)."
    return [
        claims_table(inputs, mine.reset_index(drop=True), caption, css_class="claims-of-experiment")
    ]
