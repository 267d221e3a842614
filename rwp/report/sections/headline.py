"""The headline claim's line of the verdict box: the IOC settles 110 samples (110 ms) before
the faster of the Lyapunov and IDA-PBC laws (Section 4.2 and the conclusions), its verdict
as printed and its measured lead in every other setup, each read from claims.csv."""

from __future__ import annotations

import math
from collections.abc import Mapping
from pathlib import Path

import pandas as pd

from rwp.report.sections.reader import CLAIMS_FILE, Reader, parsed
from rwp.report.sections.verdict import Published, VerdictLine, verdict_as_printed

#: The claim the paper leads with.
HEADLINE_CLAIM = "fig3_ioc_110_samples_faster"
HEADLINE_RESULT = Published(
    "fig3", "Headline: the IOC settles 110 samples before Lyapunov and IDA-PBC", (HEADLINE_CLAIM,)
)


def headline_line(
    results_root: Path, claims: pd.DataFrame | None, titles: Mapping[str, str] | None = None
) -> VerdictLine | None:
    """The headline claim's line (None where claims.csv does not evaluate it)."""
    if claims is None or "claim_id" not in claims.columns:
        return None
    read = Reader(results_root, claims.reset_index(drop=True), titles)
    assert read.claims is not None
    mine = read.claims[read.claims["claim_id"].astype(str) == HEADLINE_CLAIM]
    if mine.empty:
        return None
    verdict = verdict_as_printed(read.claims, HEADLINE_RESULT)
    printed = mine[mine["setup"].astype(str) == "as_printed"]
    cause = (
        read.cell(CLAIMS_FILE, int(printed.index[0]), "reason")
        if len(printed)
        else "not evaluated on the printed setup."
    )
    leads, unsettled, inapplicable, found = [], [], [], []
    for row in mine.index:
        setup = str(mine.loc[row, "setup"])
        if setup == "as_printed":
            continue
        title = read.title(str(mine.loc[row, "experiment"]))
        value = parsed(mine.loc[row, "measured"])
        if isinstance(value, float) and math.isfinite(value):
            lead = read.derived("ms", [read.raw_cell(CLAIMS_FILE, int(row), "measured")], "ms")
            if setup == "reconstructed":
                found.append(lead)
            else:
                leads.append(f"{lead} at {title}")
        elif str(mine.loc[row, "verdict"]) == "not applicable":
            inapplicable.append(title)
        else:
            unsettled.append(title)
    parts = []
    if leads:
        parts.append("the IOC's lead in the readings: " + "; ".join(leads))
    if unsettled:
        parts.append("none where a law does not settle (" + "; ".join(unsettled) + ")")
    if inapplicable:
        parts.append("not applicable (" + "; ".join(inapplicable) + ")")
    if found:
        parts.append("reconstructed: " + "; ".join(found))
    reproduces = ("; ".join(parts) + ".") if parts else ""
    reproduces = reproduces[:1].upper() + reproduces[1:]
    return VerdictLine(HEADLINE_RESULT, verdict, cause, reproduces, read.take())
