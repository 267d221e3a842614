"""The abstract, before the verdict box: at most :data:`MAX_WORDS` words in plain language.

Four sentences: does the paper replicate as printed; the headline claim (the IOC settles
110 samples before the comparators) answered in every reading; what the published curves
require against the printed numbers and what the data cannot tell (one function,
:func:`identified_set_sentence`, reads the search's files); the theory verdicts by kind.
Every number is a :class:`~rwp.report.sections.reader.Fact` read from a result file, beside
the printed number it is compared with, so a test can trace each one back; a sentence whose
file is absent is left out.
"""

from __future__ import annotations

import math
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
#: The search's identified set at the printed a (one row per unknown).
IDENTIFIED = "search/identifiability_printed_a.csv"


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
        f"The headline claim, that inverse optimal control settles {printed} before the "
        f"Lyapunov and IDA-PBC laws, {holds}"
    )
    values = mine["measured"].map(parsed)
    finite = values.map(lambda v: isinstance(v, float) and math.isfinite(v))
    readings = mine[finite & (mine["setup"].astype(str) == "reading")]
    if len(readings):
        ms = values[readings.index].astype(float)
        lo = read.derived("ms", [read.raw_cell(CLAIMS_FILE, int(ms.idxmin()), "measured")], "ms")
        hi = read.derived("ms", [read.raw_cell(CLAIMS_FILE, int(ms.idxmax()), "measured")], "ms")
        span = lo if lo == hi else f"{lo} to {hi}"
        text += f": where all three settle, the lead is {span}"
    recon = mine[finite & (mine["setup"].astype(str) == "reconstructed")]
    if len(recon):
        got = read.derived(
            "ms", [read.raw_cell(CLAIMS_FILE, int(recon.index[0]), "measured")], "ms"
        )
        text += f"; a setup found afterwards by search gives {got}"
    return text + "."


def _raw_published(read: Reader, row: int):
    return read.raw_cell(CLAIMS_FILE, row, "published")


def _identified_row(frame: pd.DataFrame, name: str) -> int | None:
    rows = frame.index[frame["parameter"].astype(str) == name]
    return int(rows[0]) if len(rows) else None


def identified_set_sentence(read: Reader) -> str:
    """What the published curves require, beside the printed numbers, and what the data
    cannot tell: read from the search's identified set (:data:`IDENTIFIED`; b·U and x₁(0)
    bracketed, b free) and the printed b and bound (:data:`PRINTED_RUNS`). "" where absent.
    """
    frame = read._frame(IDENTIFIED)
    printed = read._frame(PRINTED_RUNS)
    if frame is None or printed is None or printed.empty or "parameter" not in frame.columns:
        return ""
    bu = _identified_row(frame, "b_times_U")
    x0 = _identified_row(frame, "x1_0_deg")
    b = _identified_row(frame, "b")
    if bu is None or "b" not in printed.columns:
        return ""
    lo, hi = read.raw_cell(IDENTIFIED, bu, "lo"), read.raw_cell(IDENTIFIED, bu, "hi")
    b_printed = read.raw_cell(PRINTED_RUNS, 0, "b")
    u_printed = read.raw_cell(PRINTED_RUNS, 0, "u_bound")
    unit = read.cell(IDENTIFIED, bu, "unit", unit="") if "unit" in frame.columns else ""
    span = f"{read.cell(IDENTIFIED, bu, 'lo', unit='')}–{read.cell(IDENTIFIED, bu, 'hi', unit='')}"
    low = read.derived("ratio", [lo, b_printed, u_printed])
    high = read.derived("ratio", [hi, b_printed, u_printed])
    product = read.derived("product", [b_printed, u_printed])
    text = (
        f"The published curves need b·U, the wheel's largest push on the bar, of {span} "
        f"{unit}, {low}–{high} times the printed {product}"
    )
    if x0 is not None:
        x_lo = read.cell(IDENTIFIED, x0, "lo", unit="")
        x_hi = read.cell(IDENTIFIED, x0, "hi", unit="")
        text += f", and a start in {x_lo}–{x_hi}°"
    b_free = b is not None and "closed" in frame.columns and str(frame["closed"].iloc[b]) != "True"
    if b_free:
        text += "; the data cannot tell a larger bound from a larger b"
        text += ", nor the start within that range" if x0 is not None else ""
    return text + "."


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
        text = "Lemmas 1–2 fail only because the printed weight matrix is not symmetric"
        if _all_reproduced(read.claims, SYMMETRIC_FIX):
            text += " (with its symmetric equivalent, the same law, both hold unsaturated)"
        parts.append(text)
    if "lemma3" in failing:
        parts.append("Lemma 3 has an error in its derivation")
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
