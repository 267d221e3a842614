"""The reconstruction search in the verdict box: its best setup, from
``search/summary.json`` (the identified set is said in
:mod:`rwp.report.sections.identified_set`)."""

from __future__ import annotations

from rwp.report.sections.reader import Reader

SEARCH = "search/summary.json"


def search_setup(read: Reader) -> str:
    """The search's best setup, from ``search/summary.json`` ("" if absent); after its first
    mention in the box, only the caveat."""
    if read.search_stated:
        return " (found after the fact)"
    src = SEARCH
    parts = []
    x0 = read.json(src, "rank1_setup", "setup_x1_0_deg", unit="")
    if x0 is not None:
        parts.append(f"x₁(0) = {x0}°")
    bound = read.json(src, "rank1_setup", "setup_u_bound")
    if bound is not None:
        parts.append(f"|u| ≤ {bound}")
    band = read.json(src, "rank1_setup", "setup_band_value")
    if band is not None:
        kind = read.json(src, "rank1_setup", "setup_band_kind")
        parts.append(f"band {band}" + (f" ({kind})" if kind else ""))
    if not parts:
        return ""
    read.search_stated = True
    ties = read.json(src, "n_points_with_best_score")
    tie = f"; one of {ties} grid points with the same score" if ties is not None else ""
    return f" (found after the fact by the search: {', '.join(parts)}{tie})"
