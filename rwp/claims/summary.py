"""The claims table in a few lines: verdicts per setup and in total, the paper's claims
apart from the claims beyond the paper (column ``beyond_paper``), for ``rwp check`` and
``rwp reproduce``."""

from __future__ import annotations

import pandas as pd


def _beyond(table: pd.DataFrame) -> pd.Series:
    if "beyond_paper" not in table.columns:
        return pd.Series(False, index=table.index)
    return table["beyond_paper"].map(lambda v: v is True or str(v) == "True").astype(bool)


def _counts(frame: pd.DataFrame) -> str:
    totals = frame["verdict"].value_counts()
    return ", ".join(f"{int(n)} {v}" for v, n in totals.items()) or "none"


def claims_summary(table: pd.DataFrame) -> str:
    """Counts of verdicts of the paper's claims per setup and in total, then, on a line of
    their own, those of the claims beyond the paper (never added to the paper's totals)."""
    beyond = _beyond(table)
    paper, extra = table[~beyond], table[beyond]
    lines = ["claims summary (verdicts per setup):"]
    if len(paper):
        grid = paper.groupby(["setup", "verdict"]).size().unstack(fill_value=0)
        for setup, row in grid.iterrows():
            counts = ", ".join(f"{int(row[v])} {v}" for v in grid.columns if row[v])
            lines.append(f"  {setup}: {counts}")
    lines.append(f"  total: {_counts(paper)}")
    if len(extra):
        lines.append(f"  beyond the paper (counted apart): {_counts(extra)}")
    return "\n".join(lines)
