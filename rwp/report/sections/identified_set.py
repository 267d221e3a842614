"""What the data pin down: the search's identified set, said as measured.

Every number is read from ``search/identified_set.json`` (:mod:`rwp.analyses.identified_set`)
as a :class:`~rwp.report.sections.reader.Fact`. The text follows the file's rules: a range
is given with its edges' brackets (``lo in (non-tie, tie]``) or named by the rule that sets
it (fall rule, physical domain, grid limit); the set's shape is the fitted ridge; a
statement that only some ties share carries its share; the free-a search is said apart,
labelled. :func:`identified_set_section` gives the section of the report; the abstract's
sentence is :func:`rwp.report.sections.abstract.identified_set_sentence`.
"""

from __future__ import annotations

import math
import re

from rwp.report.document import Block, Heading, Paragraph
from rwp.report.formatting import format_value
from rwp.report.names import claim_title, typeset
from rwp.report.sections.common import Inputs, titles_of
from rwp.report.sections.reader import CLAIMS_FILE, Reader

SOURCE = "search/identified_set.json"
#: How each parameter reads: (name, unit after a value).
NAMES = {"x1_0_deg": ("x₁(0)", "°"), "b_times_U": ("b·U", " rad/s²"), "b": ("b", ""),
         "a": ("a", "")}  # fmt: skip
#: How each printed value a guess changes reads.
CHANGED = {"x1_0_deg": "x₁(0)", "b": "b", "U": "the bound on |u|", "q21": "q21",
           "f_variant": "f", "scaling": "the comparators' scaling"}  # fmt: skip
#: How a rule that sets an edge reads.
RULES = {
    "fall rule": "set by the fall rule (|x₁| > π/2 counts as fallen, so a start beyond 90° "
    "has fallen at k = 0)",
    "physical domain": "up to the end of its physical domain",
    "grid limit": "open: still tied where the refinement stopped",
    "in pieces": "open: a tie lies beyond the measured bracket (the set is in pieces there)",
}


def _words(text: str | None) -> str:
    """The file's free text (``x1(0) = 76 deg``, ``b U = 10.8``, ``|x1| > 90 deg``) as
    people read it."""
    text = typeset(str(text or ""))
    return re.sub(r"\|x1\|", "|x₁|", re.sub(r"\bb U\b", "b·U", text))


def _edge(read: Reader, key: str | tuple[str, ...], p: str, short: bool = False) -> str:
    """``x₁(0) 43–90°`` with each edge's bracket or rule (``key``: the edges' path;
    ``short``: the fall rule named, not spelled out)."""
    name, unit = NAMES[p]
    base = (SOURCE, *((key,) if isinstance(key, str) else key), p)
    if read.value(*base) is None:
        return ""
    lo, hi = read.json(*base, "lo", unit=""), read.json(*base, "hi", unit="")
    parts = []
    for side, word in (("lo", "lower"), ("hi", "upper")):
        cause = read.value(*base, f"{side}_cause")
        bracket = read.value(*base, f"{side}_bracket")
        if bracket is not None:
            b = read.json(*base, f"{side}_bracket", unit="")
            edge = read.json(*base, side, unit="")
            text = f"({b}, {edge}]" if side == "lo" else f"[{edge}, {b})"
            text = f"{word} edge in {text}"
            if cause == "fall rule":
                text += ", set by the fall rule" if short else ", " + RULES["fall rule"]
            parts.append(text)
        else:
            parts.append(f"{word} edge {RULES.get(str(cause), str(cause))}")
    return f"{name} {lo}–{hi}{unit} ({'; '.join(parts)})"


def _ridge(read: Reader, at: tuple[str, ...] = ()) -> str:
    base = (SOURCE, *at, "ridge")
    lin = read.value(*base, "linear")
    if not isinstance(lin, dict):
        return ""
    spread = read.value(*base, "x1_spread")
    if isinstance(spread, int | float) and spread <= 2.0:
        n = read.json(*base, "n_cells")
        return (f"the {n} tied cells sit in one spot (x₁(0) within "
                f"{read.json(*base, 'x1_spread', unit='')}°): no ridge to fit")  # fmt: skip
    slope = read.json(*base, "linear", "slope_deg_per_b_times_U", unit="")
    lo = read.json(*base, "linear", "residual_lo", unit="")
    hi = read.json(*base, "linear", "residual_hi", unit="")
    under_lo = read.json(*base, "fit", "lo", unit="")
    under_hi = read.json(*base, "fit", "hi", unit="")
    r2h = read.json(*base, "r2_holding", unit="")
    r2l = read.json(*base, "r2_linear", unit="")
    return (
        f"the ties form a ridge, not a box: x₁(0) rises with b·U by {slope}° per rad/s² "
        f"(within {lo} to {hi}° of that line; the line explains {r2l} of the variance of "
        f"x₁(0), the holding curve asin(b·U/a) {r2h}), and every tie starts at or under the "
        f"holding limit ({under_lo} to {under_hi}° from it)"
    )


def _conditional(read: Reader, at: tuple[str, ...] = ()) -> list[str]:
    items = read.value(SOURCE, *at, "conditional")
    out = []
    for i, item in enumerate(items if isinstance(items, list) else []):
        if not isinstance(item, dict):
            continue
        c = (SOURCE, *at, "conditional", i)
        given = _words(read.json(*c, "given"))
        p = str(item.get("parameter"))
        name, unit = NAMES.get(p, (p, ""))
        if not item.get("ties"):
            out.append(f"with {given}, no setup reaches that score")
            continue
        lo, hi = read.json(*c, "lo", unit=""), read.json(*c, "hi", unit="")
        lob, hib = read.json(*c, "lo_bracket", unit=""), read.json(*c, "hi_bracket", unit="")
        out.append(f"with {given}: {name} {lo}–{hi}{unit} (edges in ({lob}, {lo}] and "
                   f"[{hi}, {hib}))")  # fmt: skip
    return out


def _guess(read: Reader, short: bool = False) -> str:
    """The best guess and its readings (``short``: only the readings that tie)."""
    base = (SOURCE, "best_guess")
    if read.value(*base) is None:
        return ""
    pt = (*base, "point")
    score = read.json(*base, "score")
    of = read.json(SOURCE, "n_observables")
    changed = read.value(*pt, "changed") or []
    text = (
        f"Best guess, found after the fact and itself a tie (re-scored: {score} of {of}), "
        "changing as few printed values as the data force "
        f"({', '.join(CHANGED.get(str(c), str(c)) for c in changed) or 'none'}): x₁(0) = "
        f"{read.json(*pt, 'x1_0_deg', unit='')}°, b·U = {read.json(*pt, 'b_times_U', unit='')}"
        f" rad/s², q21 = {read.json(*pt, 'q21', unit='')}"
    )
    readings = read.value(*base, "readings") or []
    ways = []
    for k, r in enumerate(readings):
        if not isinstance(r, dict) or (short and not r.get("ties")):
            continue
        at = (*base, "readings", k)
        tie = "ties" if r.get("ties") else "does not tie"
        what = (
            (f"b = {read.json(*at, 'b', unit='')} with |u| ≤ {read.json(*at, 'U', unit='')}")
            if short
            else (
                f"b = {read.json(*at, 'b', unit='')} with |u| ≤ {read.json(*at, 'U', unit='')}"
                f", q21 = {read.json(*at, 'q21', unit='')}, q22 = {read.json(*at, 'q22', unit='')}"
            )
        )
        name = str(read.value(*at, "name")).replace("1/lambda^2", "1/λ²")
        held_c = read.json(*at, "wheel_peak_rpm_c_fixed")
        held_cb = read.json(*at, "wheel_peak_rpm_c_over_b_fixed")
        ways.append(
            f"{what} ({name}; re-scored {read.json(*at, 'score')}, {tie}; wheel peak "
            f"{held_c} rpm with c held, {held_cb} rpm with c/b held)"
        )
    if ways:
        text += "; its readings: " + "; ".join(ways)
    return text + "."


def _shares(read: Reader) -> str:
    n = read.json(SOURCE, "supports", "n")
    sup = read.value(SOURCE, "supports")
    if n is None or not isinstance(sup, dict):
        return ""
    parts = []
    scaling = {"ref8": "ref. [8]'s 1/b", "printed": "the printed 1/(Ts b)"}
    variant = {"paper": "eq. (6)", "appendix": "Appendix 1's f"}
    for col, words in (("scaling", scaling), ("f_variant", variant)):
        counts = sup.get(col) or {}
        for value in sorted(counts, key=lambda v: -int(counts[v])):
            parts.append(
                f"{words.get(value, value)} in {read.json(SOURCE, 'supports', col, value)}"
            )
    for col, name in (("q21", "q21 = "), ("band", "a settling band ")):
        counts = sup.get(col) or {}
        for value in sorted(counts, key=lambda v: -int(counts[v])):
            shown = format_value(float(value), "q21") if col == "q21" else _band(value)
            parts.append(f"{name}{shown} in {read.json(SOURCE, 'supports', col, value)}")
    return f"Of the {n} tied setups at the printed a: " + ", ".join(parts) + "."


def _band(value: str) -> str:
    """``relative 0.02`` → ``2 % of |x₁(0)|``, ``absolute 0.02`` → ``of 0.02 rad``."""
    kind, _, number = value.partition(" ")
    try:
        x = float(number)
    except ValueError:
        return value
    return (
        f"of {format_value(x * 100, '', '')} % of |x₁(0)|"
        if kind == "relative"
        else (f"of {format_value(x, '', '')} rad")
    )


def _evidence(read: Reader) -> str:
    base = (SOURCE, "evidence")
    if read.value(*base) is None:
        return ""
    share = read.json(*base, "share_tied", unit="%")
    n = read.json(*base, "n_points_scored")
    mean = read.json(*base, "random_point_score", "mean", unit="")
    printed = read.json(*base, "printed_point_score")
    of = read.json(SOURCE, "n_observables")
    return (
        f"How much a tie says: {share} of the {n} setups scored at the printed a tie; a "
        f"point of the main grid drawn at random scores {mean} of {of} on average, the "
        f"printed point {printed}; the search tunes about eight settings, one of them the "
        "replication's own settling band, against these yes/no statements."
    )


def _free_a(read: Reader) -> str:
    base = (SOURCE, "free_a")
    if read.value(*base) is None:
        return ""
    level = read.json(*base, "level")
    of = read.json(SOURCE, "n_observables")
    text = (
        f"The free-a search, apart (a is printed; this moves it): {level} of {of} only at a "
        f"{read.json(*base, 'a_lo', unit='')}–{read.json(*base, 'a_hi', unit='')} (the lower "
        f"edge above {read.json(*base, 'a_lo_bracket', unit='')}, the upper below "
        f"{read.json(*base, 'a_hi_bracket', unit='')})"
    )
    if read.value(*base, "knife_edge"):
        text += ", a knife edge in a"
    x1 = _edge(read, "edges_free_a", "x1_0_deg")
    bu = _edge(read, "edges_free_a", "b_times_U")
    return text + (f"; there {x1}, {bu}" if x1 and bu else "") + "."


def _below(read: Reader, short: bool = False) -> str:
    """The set at the coarse stages' best, where a refined cell beat it (``short``: the
    first conditional interval only)."""
    at = ("level_below",)
    if read.value(SOURCE, *at) is None:
        return ""
    level = read.json(SOURCE, *at, "level")
    of = read.json(SOURCE, "n_observables")
    params = ("x1_0_deg", "b_times_U", "b")
    edges = [t for t in (_edge(read, (*at, "edges"), p, short) for p in params) if t]
    text = (f"At {level} of {of} (the best of the coarse stages, which the refinement beat), "
            "the set at the printed a is wider: " + "; ".join(edges))  # fmt: skip
    ridge = _ridge(read, at)
    cond = _conditional(read, at)[: 1 if short else None]
    return text + ("; " + ridge if ridge else "") + ("; " + "; ".join(cond) if cond else "") + "."


def _fall(read: Reader, where: tuple[str, ...] = ()) -> str:
    """The fall rule varied, at the best (``where``: or at the set below it)."""
    at = (SOURCE, *where, "fall_rule")
    if read.value(*at) is None:
        return ""
    hi = read.json(*at, "x1_0_hi", "hi", unit="")
    hib = read.json(*at, "x1_0_hi", "hi_bracket", unit="")
    head = "The fall rule is the replication's choice" if not where else "At the coarse best"
    text = (
        f"{head} ({_words(read.json(*at, 'rule'))}); scored with "
        f"{_words(read.json(*at, 'alternative'))} instead, at {read.json(*at, 'level')} of "
        f"{read.json(SOURCE, 'n_observables')}: {read.json(*at, 'n_still_tied')} of the "
        f"{read.json(*at, 'n_tie_cells_rule')} tied cells still tie, "
        f"{read.json(*at, 'n_tie_cells')} tie under it"
    )
    if hi is not None:
        text += (
            f", and the upper edge of x₁(0) is in [{hi}, {hib})" if hib else f", x₁(0) up to {hi}°"
        )
    return text + "."


def _knife(read: Reader, inputs: Inputs) -> str:
    """The claims that pass at the best guess within 5 % of their pass/fail edge, by their
    statements, the measured value beside the published one (claims.csv ``published``)."""
    items = read.value(SOURCE, "knife_edges")
    if not isinstance(items, list) or not items:
        return ""
    at = (SOURCE, "knife_edges")
    claims = read.claims
    parts = []
    for i, item in enumerate(items):
        claim = str(item.get("claim", "")) if isinstance(item, dict) else ""
        published = ""
        if claims is not None and "published" in claims.columns:
            rows = [k for k, c in enumerate(claims["claim_id"].astype(str)) if c == claim]
            published = read.cell(CLAIMS_FILE, rows[0], "published") if rows else ""
        unit = "s" if re.search(r"\d s\b", published) else ""
        value = read.json(*at, i, "value", unit=unit)
        statement = claim_title(claim, inputs.statements).rstrip(".")
        parts.append(f"“{statement}”: {value}" + (f" against {published}" if published else ""))
    return (
        "Knife edges at the best guess (a claim that passes within 5 % of its tolerance "
        "from the pass/fail edge): " + "; ".join(parts) + "."
    )


#: The search's main grid (its best point is the reconstructed setups' source).
MAIN = "search/summary.json"


def _reconstruction(read: Reader) -> str:
    """Which point the reconstructed setups of the Results are: the main grid's rank 1
    (``rank1_setup`` of :data:`MAIN`), beside the best guess."""
    x0 = read.json(MAIN, "rank1_setup", "setup_x1_0_deg", unit="")
    bound = read.json(MAIN, "rank1_setup", "setup_u_bound", unit="")
    score = read.json(MAIN, "best_score")
    if x0 is None or bound is None or score is None:
        return ""
    return (
        "The setups called reconstructed in the Results are the best point of the search's "
        f"main grid, before the refinement: x₁(0) = {x0}° and |u| ≤ {bound} with the printed "
        f"b, which reproduces {score} of {read.json(SOURCE, 'n_observables')}; a point of "
        "the wider set, not the best guess."
    )


def _resolutions(read: Reader) -> str:
    """``x₁(0) 1°, b·U 1 rad/s², b a ratio of 1.1``: each edge's resolution as read from
    the file (ln of a ratio for b, given as the ratio)."""
    parts = []
    for p in ("x1_0_deg", "b_times_U", "b"):
        res = read.value(SOURCE, "edges", p, "resolution")
        if not isinstance(res, int | float):
            continue
        name, unit = NAMES[p]
        if p == "b":
            parts.append(f"{name} a ratio of {format_value(math.exp(res), '', '')}")
        else:
            parts.append(f"{name} {read.json(SOURCE, 'edges', p, 'resolution', unit='')}{unit}")
    return ", ".join(parts)


def identified_set_section(inputs: Inputs) -> list[Block]:
    """The section on the identified set (nothing without ``search/identified_set.json``)."""
    read = Reader(inputs.results_root, inputs.claims, titles_of(inputs))
    if read.value(SOURCE) is None:
        return []
    blocks: list[Block] = [Heading(2, "What the data pin down: the identified set",
                                   "identified-set")]  # fmt: skip
    level, of = read.json(SOURCE, "level"), read.json(SOURCE, "n_observables")
    edges = [t for t in (_edge(read, "edges", p) for p in ("x1_0_deg", "b_times_U", "b")) if t]
    first = (
        f"Found after the fact by the search, not what the authors ran. At the printed a, "
        f"the best score is {level} of {of}; each edge is measured to a tie and a non-tie "
        f"within its resolution ({_resolutions(read)}) or named by the rule that sets it: "
        + "; ".join(edges)
        + "."
    )
    rest = [t[0].upper() + t[1:] + "." for t in (_ridge(read), "; ".join(_conditional(read))) if t]
    # one paragraph a subject: the best level; the level below; the fall rule; the best
    # guess and the reconstructed setups; how much a tie says; the free-a search and the
    # knife edges
    groups = (
        (first, *rest),
        (_below(read),),
        (_fall(read), _fall(read, ("level_below",))),
        (_guess(read), _reconstruction(read)),
        (_shares(read), _evidence(read)),
        (_free_a(read), _knife(read, inputs)),
    )
    for group in groups:
        text = " ".join(t for t in group if t)
        if text:
            blocks.append(Paragraph(text))
    return blocks
