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


def _lead(read: Reader, row: int, value: object) -> str:
    """A measured lead in ms, or the reason in a few words where none was measured."""
    if isinstance(value, float) and math.isfinite(value):
        return read.derived("ms", [read.raw_cell(CLAIMS_FILE, row, "measured")], "ms")
    verdict = str(read.claims.loc[row, "verdict"]) if read.claims is not None else ""
    return "not applicable" if verdict == "not applicable" else "no lead: a law does not settle"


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
    parts = []
    for kind in ("reading", "reconstructed"):
        rows = mine[mine["setup"].astype(str) == kind]
        for row in rows.index:
            lead = _lead(read, int(row), parsed(rows.loc[row, "measured"]))
            parts.append(f"{read.title(str(rows.loc[row, 'experiment']))}: {lead}")
    reproduces = "Measured lead of the IOC: " + "; ".join(parts) + "." if parts else ""
    return VerdictLine(HEADLINE_RESULT, verdict, cause, reproduces, read.take())
