"""The abstract, before the verdict box: at most :data:`MAX_WORDS` words in plain language.

Five sentences: does the paper replicate as printed; the headline claim (the IOC settles
110 samples before the comparators) answered in every reading; what the published curves
require against the printed numbers and what the data cannot tell (one function,
:func:`identified_set_sentence`, reads the search's identified set,
``search/identified_set.json``); the theory verdicts by kind.
Every number is a :class:`~rwp.report.sections.reader.Fact` read from a result file, beside
the printed number it is compared with, so a test can trace each one back; a sentence whose
file is absent is left out.
"""

from __future__ import annotations

import math
import re
from collections.abc import Sequence
from dataclasses import dataclass

import pandas as pd

from rwp.report.document import Block, Summary
from rwp.report.sections.common import Inputs, titles_of
from rwp.report.sections.reader import CLAIMS_FILE, Fact, Reader, parsed
from rwp.report.sections.verdict import NOT_REPRODUCED, REPRODUCED, VerdictLine

#: Longest abstract, in words.
MAX_WORDS = 150
#: The headline claim of the paper (Section 4.2 and the conclusions).
HEADLINE = "fig3_ioc_110_samples_faster"
#: The printed setup whose metrics give the printed b and bound (Fig. 3 as printed).
PRINTED_RUNS = "fig3_as_printed/metrics.csv"
#: The search's identified set, measured to its edges (:mod:`rwp.analyses.identified_set`).
IDENTIFIED = "search/identified_set.json"


@dataclass(frozen=True)
class AbstractText:
    """The abstract's sentences and the facts their numbers are read from."""

    sentences: tuple[str, ...]
    facts: tuple[Fact, ...]

    @property
    def words(self) -> int:
        return len(" ".join(self.sentences).split())


def _as_printed(read: Reader, inputs: Inputs, lines: Sequence[VerdictLine]) -> str:
    """The verdict as printed, with the one cause the printed runs share (the start beyond
    the holding limit, read from the first printed run's metrics.csv)."""
    if not lines:
        return ""
    if not any(line.verdict == NOT_REPRODUCED for line in lines):
        return "As printed, every published result evaluated holds."
    text = "As printed, the paper does not replicate"
    needed = ("x1_0_deg", "holding_limit_deg", "u_bound", "fell")
    printed = []
    for exp in inputs.experiments:
        source = f"{exp.name}/metrics.csv"
        metrics = read._frame(source) if exp.setup == "as_printed" else None
        if metrics is not None and not metrics.empty and all(c in metrics for c in needed):
            printed.append((source, metrics))
    if not printed:
        return text + "."
    source, metrics = printed[0]
    x0 = float(metrics["x1_0_deg"].iloc[0])
    hold = float(metrics["holding_limit_deg"].iloc[0])
    if abs(x0) > hold:
        text += (
            f": it starts the bar at {read.cell(source, 0, 'x1_0_deg')}, but "
            f"|u| ≤ {read.cell(source, 0, 'u_bound')} can hold it upright only within "
            f"{read.cell(source, 0, 'holding_limit_deg')}"
        )
    if all(m["fell"].astype(str).eq("True").all() for _, m in printed):
        text += ", so every printed run falls"
    return text + "."


def _headline(read: Reader) -> str:
    """The headline claim: its printed lead and the measured lead in every reading."""
    claims = read.claims
    if claims is None or "claim_id" not in claims.columns:
        return ""
    mine = claims[claims["claim_id"].astype(str) == HEADLINE]
    if mine.empty:
        return ""
    printed = read.derived("published", [_raw_published(read, int(mine.index[0]))], unit="s")
    verdicts = set(mine["verdict"].astype(str))
    holds = "holds" if REPRODUCED in verdicts else "holds in no reading"
    text = (
        f"The headline claim, that inverse optimal control settles {printed} before "
        f"Lyapunov and IDA-PBC control, {holds}"
    )
    values = mine["measured"].map(parsed)
    finite = values.map(lambda v: isinstance(v, float) and math.isfinite(v))
    readings = mine[finite & (mine["setup"].astype(str) == "reading")]
    if len(readings):
        ms = values[readings.index].astype(float)
        lo = read.derived("ms", [read.raw_cell(CLAIMS_FILE, int(ms.idxmin()), "measured")], "ms")
        hi = read.derived("ms", [read.raw_cell(CLAIMS_FILE, int(ms.idxmax()), "measured")], "ms")
        span = lo if lo == hi else f"{lo} to {hi}"
        text += f": leads of {span} where all three settle"
    recon = mine[finite & (mine["setup"].astype(str) == "reconstructed")]
    if len(recon):
        got = read.derived(
            "ms", [read.raw_cell(CLAIMS_FILE, int(recon.index[0]), "measured")], "ms"
        )
        text += f"; a search-found setup gives {got}"
    return text + "."


def _raw_published(read: Reader, row: int):
    return read.raw_cell(CLAIMS_FILE, row, "published")


def _conditional_at(read: Reader, at: tuple[str, ...], x0: float) -> int | None:
    """The index of the conditional interval of b·U at the printed start ``x0`` (the other
    unknowns free) under ``at`` of :data:`IDENTIFIED`; None where the file has none."""
    items = read.value(IDENTIFIED, *at, "conditional")
    for i, item in enumerate(items if isinstance(items, list) else []):
        given = str(item.get("given", "")) if isinstance(item, dict) else ""
        found = _START.match(given)
        if (
            item.get("parameter") == "b_times_U"
            and found
            and math.isclose(float(found.group(1)), x0)
            and " b = " not in given
        ):
            return i
    return None


_START = re.compile(r"x1\(0\) = ([-+]?\d+(?:\.\d+)?) deg")


def _span(read: Reader, *key: str | int, unit: str = "") -> str:
    """``lo–hi`` of an edge or interval at ``key`` of :data:`IDENTIFIED` (one value where
    both read the same)."""
    lo = read.json(IDENTIFIED, *key, "lo", unit="")
    hi = read.json(IDENTIFIED, *key, "hi", unit="")
    return (f"{lo}{unit}" if lo == hi else f"{lo}–{hi}{unit}") if lo and hi else ""


def _times(read: Reader, key: tuple[str | int, ...], printed: Sequence) -> str:
    """``a–b`` times the printed value: the ratios of the edges at ``key`` to the product of
    the ``printed`` operands (raw cells)."""
    lo = read.derived("ratio", [read.raw_json(IDENTIFIED, *key, "lo"), *printed])
    hi = read.derived("ratio", [read.raw_json(IDENTIFIED, *key, "hi"), *printed])
    return lo if lo == hi else f"{lo}–{hi}"


def identified_set_sentence(read: Reader) -> str:
    """What the published curves require, beside the printed numbers, and what the data
    cannot tell, read from the search's identified set (:data:`IDENTIFIED`, fields in
    :mod:`rwp.analyses.identified_set`) and the printed b, bound and start
    (:data:`PRINTED_RUNS`): the b·U and start of the settings that reproduce the most
    statements; at the printed start, the best score there and its b·U; how b·U splits
    between b and the bound (the readings of the best guess, the edges of b). "" where a
    file is absent."""
    printed = read._frame(PRINTED_RUNS)
    edges = read.value(IDENTIFIED, "edges")
    if printed is None or printed.empty or not isinstance(edges, dict):
        return ""
    if not {"b", "u_bound", "x1_0_deg"} <= set(printed.columns) or "b_times_U" not in edges:
        return ""
    b0, u0 = read.raw_cell(PRINTED_RUNS, 0, "b"), read.raw_cell(PRINTED_RUNS, 0, "u_bound")
    level = read.json(IDENTIFIED, "level")
    of = read.json(IDENTIFIED, "n_observables")
    text = (
        f"The best settings at the printed a ({level} of {of} published statements) need b·U, "
        f"the wheel's push limit, of {_span(read, 'edges', 'b_times_U')} rad/s², "
        f"{_times(read, ('edges', 'b_times_U'), [b0, u0])} times the printed "
        f"{read.derived('product', [b0, u0])}"
    )
    if "x1_0_deg" in edges:
        text += f", and a start of {_span(read, 'edges', 'x1_0_deg', unit='°')}"
    text += _at_printed_start(read, float(printed["x1_0_deg"].iloc[0]))
    return text + "." + _split(read, b0)


def _at_printed_start(read: Reader, x0: float) -> str:
    """From the printed start ``x0``: the b·U that ties there, at the best level or (where
    none does) the most statements any setting reproduces there, at the level below."""
    for at in ((), ("level_below",)):
        i = _conditional_at(read, at, x0)
        if i is None or read.value(IDENTIFIED, *at, "level") is None:
            continue
        key = (*at, "conditional", i)
        if not read.value(IDENTIFIED, *key, "ties"):
            continue
        start = read.cell(PRINTED_RUNS, 0, "x1_0_deg")
        level = read.json(IDENTIFIED, *at, "level")
        most = "at most " if at else ""
        return f"; from {start}, {most}{level} hold, with {_span(read, *key)} rad/s²"
    return ""


def _split(read: Reader, b0: Sequence) -> str:
    """How b·U splits between b and the bound, from the best guess's readings at the
    printed b (re-scored): a tie with the guess's weights, the split is not told; a tie
    only with q21, q22 rescaled by 1/λ², it is not told if the weights follow b (with
    them unscaled, b is bounded below: the edges of b, said in the report's section)."""
    readings = read.value(IDENTIFIED, "best_guess", "readings")
    q_guess = read.value(IDENTIFIED, "best_guess", "point", "q21")
    if not isinstance(readings, list) or q_guess is None:
        return ""
    at_b0 = [
        r for r in readings if isinstance(r, dict) and math.isclose(float(r.get("b", 0)), b0[0])
    ]
    plain = [r for r in at_b0 if math.isclose(float(r.get("q21", 0)), float(q_guess))]
    scaled = [r for r in at_b0 if r not in plain]
    text = " The data cannot split b·U between b and the bound"
    if any(r.get("ties") for r in plain):
        return text + "."
    if any(r.get("ties") for r in scaled) and plain:
        return text + " if q21, q22 scale with b."
    return ""


#: The checks that show the fix of Lemmas 1-2 (the symmetric equivalent of the printed Q):
#: where all are reproduced, the abstract says the lemmas hold with it.
SYMMETRIC_FIX = ("q_sym_equivalent_exists", "ineq12_holds_qsym", "lemma2_unsaturated_symmetric_q")


def _all_reproduced(claims: pd.DataFrame | None, ids: Sequence[str]) -> bool:
    if claims is None:
        return False
    rows = claims[claims["claim_id"].astype(str).isin(ids)]
    return set(rows["claim_id"].astype(str)) == set(ids) and bool(
        (rows["verdict"].astype(str) == REPRODUCED).all()
    )


def _theory(read: Reader, lines: Sequence[VerdictLine]) -> str:
    """The theory verdicts by the kind of failure (a typo-class defect with its fix, an
    error in a derivation, an impossibility), where not reproduced as printed."""
    failing = {line.result.key for line in lines if line.verdict == NOT_REPRODUCED}
    parts = []
    if {"lemma1", "lemma2"} <= failing:
        text = "Lemmas 1–2 fail only because the printed weight matrix is asymmetric"
        if _all_reproduced(read.claims, SYMMETRIC_FIX):
            text += " (its symmetric equivalent satisfies both unsaturated)"
        parts.append(text)
    if "lemma3" in failing:
        parts.append("Lemma 3's derivation errs")
    if "stability" in failing:
        parts.append("global stability is impossible under the bound")
    return ("; ".join(parts) + ".") if parts else ""


def abstract_text(inputs: Inputs, lines: Sequence[VerdictLine]) -> AbstractText:
    """The abstract's sentences and their facts (see the module docstring)."""
    read = Reader(inputs.results_root, inputs.claims, titles_of(inputs))
    if read.claims is not None:
        read.claims = read.claims.reset_index(drop=True)
    sentences = [
        s
        for s in (
            _as_printed(read, inputs, lines),
            _headline(read),
            identified_set_sentence(read),
        )
        if s
    ]
    theory = _theory(read, lines)
    if theory:
        sentences.append(theory[:1].upper() + theory[1:])
    return AbstractText(tuple(sentences), read.take())


def abstract_section(inputs: Inputs, lines: Sequence[VerdictLine]) -> list[Block]:
    """The abstract block (nothing where no sentence can be said)."""
    text = abstract_text(inputs, lines)
    return [Summary(text.sentences)] if text.sentences else []
