"""The summary a person reads in 30 seconds, before the verdict box.

Three to five sentences: does the paper replicate as printed, what reproduces the figures
and what that requires, which theory claims fail and why, what lies beyond the paper. Every
number is a :class:`~rwp.report.sections.verdict.Fact` read from a result file (as in the
verdict box), so a test can trace each one back; a sentence whose file is absent is left out.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from rwp.report.document import Block, Summary
from rwp.report.names import typeset
from rwp.report.sections.common import Inputs, titles_of
from rwp.report.sections.reader import Fact, Reader
from rwp.report.sections.search import RANGE_NAMES, REGION, joint_region
from rwp.report.sections.verdict import NOT_REPRODUCED, VerdictLine

LIMITS = "limits/summary.json"
IDENTIFIABILITY = "search/identifiability.csv"
IDENTIFIABILITY_PRINTED_A = "search/identifiability_printed_a.csv"
#: How the search says where a tied range ends.
BOUND_WORDS = {
    "closed": "closed",
    "grid edge": "open at the grid's edge",
    "physical domain": "up to the physical limit",
}
BEST_GUESS = "search/best_guess.json"
#: Results about the theory, whose failures the summary names.
THEORY = ("lemma1", "lemma2", "lemma3", "stability")
#: Where the printed setup's runs are, by result: (result key, how the sentence names it).
PRINTED_RUNS = (("fig2", "Fig. 2"), ("fig3", "Fig. 3"), ("appendix", "the appendix"))


@dataclass(frozen=True)
class SummaryText:
    """The summary's sentences and the facts their numbers are read from."""

    sentences: tuple[str, ...]
    facts: tuple[Fact, ...]


def _as_printed(read: Reader, inputs: Inputs, lines: Sequence[VerdictLine]) -> str:
    """Does the paper replicate as printed."""
    src = LIMITS
    x0 = read.json(src, "printed_x1_0_deg", unit="")
    hold = read.json(src, "printed_holding_limit_deg", unit="")
    bound = read.json(src, "printed_u_bound", unit="")
    failing = [line for line in lines if line.verdict == NOT_REPRODUCED]
    if not lines:
        return ""
    head = (
        "As printed, the paper does not replicate"
        if failing
        else "As printed, every published result evaluated holds"
    )
    if x0 is not None and hold is not None and bound is not None:
        head += f": x₁(0) = {x0}° lies beyond the {hold}° that |u| ≤ {bound} can hold upright"
    falls = []
    by_setup = {e.name: e for e in inputs.experiments if e.setup == "as_printed"}
    for name, exp in by_setup.items():
        source = f"{name}/metrics.csv"
        metrics = exp.read_csv("metrics.csv")
        if metrics is None or "fell" not in metrics.columns or metrics.empty:
            continue
        fell = read.count(source, fell=["True"])
        total = read.count(source)
        falls.append((fell, total, typeset(exp.title)))
    if falls and all(f == t for f, t, _ in falls):
        runs = ", ".join(f"{t} of {t} in {name}" for _, t, name in falls)
        head += f", and the bar falls in every run of the printed setups ({runs})"
    elif falls:
        runs = ", ".join(f"{f} of {t} in {name}" for f, t, name in falls)
        head += f"; the bar falls in {runs}"
    return head + "."


def _identified(read: Reader) -> str:
    """What the search pins down (search/identifiability_printed_a.csv, at the printed a,
    else search/identifiability.csv), where written. ``U`` alone is left out: with b free
    only the product b·U acts on the bar (its own row)."""
    printed_a = read._frame(IDENTIFIABILITY_PRINTED_A) is not None
    source = IDENTIFIABILITY_PRINTED_A if printed_a else IDENTIFIABILITY
    frame = read._frame(source)
    if frame is None or frame.empty or "parameter" not in frame.columns:
        return ""
    fixed, free = [], []
    for i, param in enumerate(frame["parameter"].astype(str)):
        if param in ("U", "q21"):  # U: only b·U acts; q21: in the best guess
            continue
        lo = read.cell(source, i, "lo", unit="")
        hi = read.cell(source, i, "hi", unit="")
        unit = read.cell(source, i, "unit", unit="") if "unit" in frame.columns else ""
        unit = "" if unit in ("—", "1") else unit
        bound = str(frame["bound"].iloc[i]) if "bound" in frame.columns else ""
        closed = str(frame["closed"].iloc[i]) == "True" if "closed" in frame.columns else True
        span = lo if lo == hi else f"{lo}–{hi}"
        known = RANGE_NAMES.get(param)
        name = known[0] if known else read.cell(source, i, "parameter")
        text = f"{name} {span}{'°' if unit in ('deg', '°') else (' ' + unit if unit else '')}"
        words = BOUND_WORDS.get(bound, bound)
        if closed:
            fixed.append(text + (f" ({words})" if words else ""))
        else:
            free.append(f"{name} ({span}, {words})" if words else f"{name} ({span})")
    where = "at the printed a, " if source == IDENTIFIABILITY_PRINTED_A else ""
    out = f"{where}the data confine " + ", ".join(fixed) if fixed else ""
    if free:
        out += (" and leave " if out else "the data leave ") + ", ".join(free) + " free"
    return out


def _point(read: Reader, name: str) -> int | None:
    """The index of the best guess's point ``name`` (search/best_guess.json), or None."""
    points = read.value(BEST_GUESS, "points")
    if not isinstance(points, list):
        return None
    return next(
        (i for i, p in enumerate(points) if isinstance(p, dict) and p.get("name") == name), None
    )


def _guess_part(read: Reader, name: str) -> str:
    """One point of the best guess, in a few words (values read from the file)."""
    i = _point(read, name)
    if i is None:
        return ""
    at = (BEST_GUESS, "points", i)
    value = read.json(*at, "value", unit="")
    if name == "q21":
        lo, hi = read.json(*at, "lo", unit=""), read.json(*at, "hi", unit="")
        return f"q21 = {value} in Fig. 3, not the appendix's (tied {lo} to {hi})"
    if name == "comparator_relay":
        return f"the comparators as relays ({value} sign changes per second)"
    if name == "b_times_U":
        readings = read.value(*at, "readings") or []
        ways = []
        for k in range(len(readings)):
            u = read.json(*at, "readings", k, "u_bound", unit="")
            b = read.json(*at, "readings", k, "b", unit="")
            rpm = read.json(*at, "readings", k, "peak_wheel_speed_rpm")
            ways.append(f"b = {b} with |u| ≤ {u} (wheel peak {rpm})")
        return f"b·U = {value}" + (", read as " + " or ".join(ways) if ways else "")
    if name == "x1_0_deg":
        lo, hi = read.json(*at, "lo", unit=""), read.json(*at, "hi", unit="")
        return f"x₁(0) anywhere in {lo}–{hi}°"
    if name == "a":
        return f"a as printed ({value})"
    return ""


#: The order in which the summary states the best guess's points.
GUESS_ORDER = ("q21", "comparator_relay", "b_times_U", "x1_0_deg")


def _best_guess(read: Reader) -> str:
    """The stated best guess (search/best_guess.json), where written, one clause a point;
    the evidence of each point is on the search's page."""
    parts = [p for p in (_guess_part(read, name) for name in GUESS_ORDER) if p]
    return "Best guess, found after the fact: " + "; ".join(parts) + "." if parts else ""


def _figures(read: Reader) -> str:
    """What reproduces the figures, and what that requires."""
    n = read.json(REGION, "joint_points")
    score, of = read.json(REGION, "best_score"), read.json(REGION, "observables")
    if n is not None and score is not None and of is not None:
        text = (
            "The figures are reproduced only after the fact: "
            f"{n} grid point{'' if n == '1' else 's'} of the search tie for the best score, "
            f"{score} of the {of} observables of both figures"
        )
    else:
        region = joint_region(read)
        if not region:
            return ""
        text = "The figures are reproduced only after the fact, in the search's joint region: "
        text += region
    identified = _identified(read)
    text += f"; {identified}." if identified else "."
    guess = _best_guess(read)
    return f"{text} {guess}" if guess else text


def _theory(lines: Sequence[VerdictLine]) -> tuple[str, tuple[Fact, ...]]:
    """Which theory claims fail, and why (the first measured cause of each)."""
    failing = [
        line for line in lines if line.result.key in THEORY and line.verdict == NOT_REPRODUCED
    ]
    if not failing:
        return "", ()
    names = [line.result.label.split(":")[0] for line in failing]
    listed = ", ".join(names[:-1]) + " and " + names[-1] if len(names) > 1 else names[0]
    return f"The theory fails as printed: {listed} (the box below gives each measured cause).", ()


def _beyond(read: Reader) -> str:
    """What lies beyond the paper: the time-optimal limits and the swing-up."""
    src = LIMITS
    if read.value(src) is None:
        return ""
    parts = []
    limit = read.json(src, "headline_band_limit_s")
    settle = read.json(src, "headline_settling_s")
    law = read.value(src, "headline_controller")
    if limit is not None and settle is not None and law:
        parts.append(
            f"the fastest settling found for any law within the bound is {limit}, where the "
            f"paper's {law} takes {settle}"
        )
    best = read.json(src, "printed_band_limit_s")
    swing = (
        read.json(src, "printed_swing_settling_s")
        if read.value(src, "printed_upright_by_admissible_controller")
        else None
    )
    if best is not None:
        text = f"from the printed start only a swing-up works, in {best} at best"
        text += f" and {swing} with a swing-up law" if swing is not None else ""
        parts.append(text)
    return ("Beyond the paper: " + "; ".join(parts) + ".") if parts else ""


def summary_text(
    inputs: Inputs, lines: Sequence[VerdictLine], limits: VerdictLine | None = None
) -> SummaryText:
    """The summary's sentences and their facts (see the module docstring)."""
    read = Reader(inputs.results_root, inputs.claims, titles_of(inputs))
    sentences = []
    for build in (
        lambda: _as_printed(read, inputs, lines),
        lambda: _figures(read),
    ):
        text = build()
        if text:
            sentences.append(text)
    facts = list(read.take())
    theory, theory_facts = _theory(lines)
    if theory:
        sentences.append(theory)
        facts += theory_facts
    beyond = _beyond(read)
    if beyond:
        sentences.append(beyond)
    facts += read.take()
    return SummaryText(tuple(sentences), tuple(facts))


def summary_section(
    inputs: Inputs, lines: Sequence[VerdictLine], limits: VerdictLine | None = None
) -> list[Block]:
    """The summary block (nothing where no sentence can be said)."""
    text = summary_text(inputs, lines, limits)
    return [Summary(text.sentences)] if text.sentences else []
