"""The reconstruction search in the verdict box and the summary: the joint region (both
figures at once; ``search/region.json`` where written, else ``region`` of
``search/summary.json``), each figure alone, the best setup."""

from __future__ import annotations

from collections.abc import Mapping

from rwp.report.sections.reader import Reader

SEARCH = "search/summary.json"
#: The joint region of the search (both figures at once), where the search writes it.
REGION = "search/region.json"
#: How a parameter of the region reads: (name before the range, unit after it).
RANGE_NAMES = {
    "x1_0_deg": ("x₁(0)", "°"),
    "u_bound": ("|u| ≤", ""),
    "U": ("|u| ≤", ""),
    "b_times_U": ("b·U", ""),
    "b": ("b", ""),
    "a": ("a", ""),
    "q21": ("q21", ""),
}


def _points(n: str) -> str:
    return f"{n} grid point{'' if n == '1' else 's'}"


def _ranges(read: Reader, source: str, *base: str) -> list[str]:
    """``x₁(0) 44–80°``, ``|u| ≤ 55–85``: the numeric ranges of a region (one value where
    the ends meet), in :data:`RANGE_NAMES` order."""
    ranges = read.value(source, *base)
    if not isinstance(ranges, Mapping):
        return []
    out = []
    for param, (name, unit) in RANGE_NAMES.items():
        pair = ranges.get(param)
        if not (isinstance(pair, list) and len(pair) == 2):
            continue
        if not all(isinstance(v, int | float) and not isinstance(v, bool) for v in pair):
            continue
        lo = read.json(source, *base, param, 0, unit="")
        if pair[0] == pair[1]:
            out.append(f"{name} {lo}{unit}")
        else:
            hi = read.json(source, *base, param, 1, unit="")
            out.append(f"{name} {lo}–{hi}{unit}")
    return out


def _counts(read: Reader, region: str) -> tuple[str, str, str] | None:
    """``(ties, best score, observables)`` of ``region.<region>`` of search/summary.json,
    formatted; None where absent."""
    base = ("region", region)
    if read.value(SEARCH, *base) is None:
        return None
    n = read.json(SEARCH, *base, "n_ties")
    score = read.json(SEARCH, *base, "best_score")
    of = read.json(SEARCH, *base, "n_observables")
    return None if n is None or score is None or of is None else (n, score, of)


def joint_region(read: Reader) -> str:
    """The search's joint region (both figures at once; the one the reconstruction comes
    from): ``search/region.json`` where written, else ``region.joint`` of
    ``search/summary.json``; "" where neither is."""
    if read.value(REGION) is not None:
        n = read.json(REGION, "joint_points")
        of = read.json(REGION, "observables")
        if n is None:
            return ""
        text = f"{_points(n)} tie for the best score over the {of} observables of both figures"
        ranges = _ranges(read, REGION, "ranges")
        return text + (": " + ", ".join(ranges) if ranges else "")
    counts = _counts(read, "joint")
    if counts is None:
        return ""
    n, score, of = counts
    text = f"{_points(n)} reproduce {score} of the {of} observables of both figures"
    ranges = _ranges(read, SEARCH, "region", "joint", "ranges")
    return text + (": " + ", ".join(ranges) if ranges else "")


def _figure_alone(read: Reader, figure: str) -> str:
    """How many grid points reproduce ``figure`` alone at its best (``fig2_points`` of
    region.json, or ``region.<figure>`` of summary.json); "" where not written."""
    if read.value(REGION) is not None:
        n = read.json(REGION, f"{figure}_points")
        return f"{_points(n)} tie for {figure.replace('fig', 'Fig. ')} alone" if n else ""
    counts = _counts(read, figure)
    if counts is None:
        return ""
    n, score, of = counts
    return f"{figure.replace('fig', 'Fig. ')} alone: {_points(n)} reproduce {score} of its {of}"


def search_region(read: Reader, figure: str) -> str:
    """The joint region, said once per box, and why the reconstruction's count of claims
    differs from the region's count of observables."""
    region = joint_region(read)
    if not region:
        return ""
    alone = _figure_alone(read, figure)
    why = (
        "the reconstruction is the joint region's best point for both figures at once, so "
        "it may miss a claim one figure alone keeps; the claims on one measured quantity "
        "count as one observable"
    )
    if read.search_stated:
        return "; ".join(p for p in (alone, why) if p)
    read.search_stated = True
    text = "joint search region, found after the fact: " + region
    peak = read.json(SEARCH, "region", "plausibility", "max_peak_abs_u", unit="")
    bound = read.json(SEARCH, "region", "plausibility", "printed_bound", unit="")
    rpm = read.json(SEARCH, "region", "plausibility", "max_abs_final_wheel_speed_rpm")
    if peak is not None and bound is not None:
        text += f"; its best setup drives |u| up to {peak} (printed: {bound})"
        if rpm is not None:
            text += f" and leaves the wheel at {rpm}"
    return "; ".join(p for p in (text, alone, why) if p)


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
