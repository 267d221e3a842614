"""The verdict box: one line per published result, its verdict as printed, the measured cause
and what reproduces it.

A published result (Appendix 1, Fig. 2, Fig. 3, Lemmas 1-3, the stability claim) is a group of
claims of ``experiments/claims.yaml``, named by claim-id prefixes in :data:`PUBLISHED`. Its
verdict as printed follows the ReScience wording: *reproduced* when every claim evaluated on
the as-printed setup is reproduced, *not reproduced* when one is not, *not applicable* when
none applies. Every number in a line is a :class:`Fact`: a value read from one result file
(a cell of a CSV, a key of a JSON file, or a count of CSV rows), printed by
:mod:`rwp.report.formatting`; the sentences around the facts are fixed text. The facts travel
with the line, so a test can read each number back from its file.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field
from pathlib import Path

import pandas as pd

from rwp.report.document import Block, VerdictBox
from rwp.report.results import Experiment
from rwp.report.sections.common import Inputs, beyond_paper, missing_note
from rwp.report.sections.reader import CLAIMS_FILE, Fact, Reader
from rwp.report.sections.search import SEARCH, search_setup

#: Where the search's region is stated (once, in its own section): referred to in the box.
SEARCH_REFERENCE = " (the search: What the data can and cannot tell)"

#: ReScience verdict words, and the verdict of a result with no claim on the as-printed setup.
REPRODUCED, NOT_REPRODUCED, NOT_APPLICABLE = "reproduced", "not reproduced", "not applicable"
NOT_EVALUATED = "not evaluated"


@dataclass(frozen=True)
class Published:
    """A published result: its label, the claim-id prefixes it groups and its section anchor."""

    key: str
    label: str
    prefixes: tuple[str, ...]

    @property
    def anchor(self) -> str:
        return f"result-{self.key}"

    def owns(self, claim_id: str) -> bool:
        return claim_id.startswith(self.prefixes)


#: The published results in the order of the verdict box.
PUBLISHED = (
    Published("appendix", "Appendix 1: the MATLAB script", ("appendix_",)),
    Published("fig2", "Fig. 2: the q21 sweep of the IOC", ("fig2_",)),
    Published("fig3", "Fig. 3: IOC against Lyapunov and IDA-PBC", ("fig3_",)),
    Published("lemma1", "Lemma 1: passivity (Q, inequality (12))", ("q_", "ineq12_")),
    Published("lemma2", "Lemma 2: V decreases along the closed loop", ("lemma2_",)),
    Published("lemma3", "Lemma 3: the cost equals V at the start", ("lemma3_",)),
    Published("stability", "Stability: every law stabilises the bar", ("gas_", "wheel_speed_")),
)


@dataclass(frozen=True)
class VerdictLine:
    """One line of the verdict box."""

    result: Published
    verdict: str
    cause: str
    reproduces: str
    facts: tuple[Fact, ...] = field(default=(), repr=False)


# --- helpers over claims.csv --------------------------------------------------------------


def _rows(
    claims: pd.DataFrame, result: Published, setups: Sequence[str] | None = None
) -> pd.DataFrame:
    """The rows of ``result``'s claims (the paper's own: claims beyond the paper are
    counted apart), on the given setups where given."""
    ids = claims["claim_id"].astype(str)
    mask = ids.map(result.owns) & ~beyond_paper(claims)
    if setups is not None:
        mask &= claims["setup"].astype(str).isin(setups)
    return claims[mask]


def verdict_as_printed(claims: pd.DataFrame | None, result: Published) -> str:
    """ReScience verdict of ``result`` on the as-printed setup (see module docstring)."""
    if claims is None:
        return NOT_EVALUATED
    verdicts = set(_rows(claims, result, ["as_printed"])["verdict"].astype(str))
    if not verdicts:
        return NOT_EVALUATED
    if NOT_REPRODUCED in verdicts or verdicts - {REPRODUCED, NOT_APPLICABLE}:
        return NOT_REPRODUCED
    return REPRODUCED if REPRODUCED in verdicts else NOT_APPLICABLE


def _first_failing(claims: pd.DataFrame, result: Published, claim_id: str | None = None):
    rows = _rows(claims, result, ["as_printed"])
    rows = rows[rows["verdict"].astype(str) == NOT_REPRODUCED]
    if claim_id is not None:
        rows = rows[rows["claim_id"].astype(str) == claim_id]
    return None if rows.empty else int(rows.index[0])


def _simulation_experiments(
    claims: pd.DataFrame, result: Published, experiments: Mapping[str, Experiment]
) -> list[str]:
    names = _rows(claims, result, ["as_printed"])["experiment"].astype(str)
    return [
        n for n in dict.fromkeys(names) if n in experiments and experiments[n].kind == "simulation"
    ]


# --- causes -------------------------------------------------------------------------------

#: Measured causes of analyses' results: (claim id, sentence with ``{m}`` for the measured
#: value of its as-printed row, unit of ``{m}``), used where that row is not reproduced.
CAUSES: dict[str, tuple[tuple[str, str, str], ...]] = {
    "lemma1": (
        ("q_printed_symmetric", "the printed Q is not symmetric", ""),
        (
            "q_printed_positive_definite",
            "the smallest eigenvalue of its symmetric part is {m}, so V is indefinite",
            "",
        ),
        ("ineq12_holds", "inequality (12) fails on {m} of the checked grid", "%"),
    ),
    "lemma2": (("lemma2_v_decreases", "V = ½xᵀQx rises on {m} of the steps (printed Q)", "%"),),
    "lemma3": (
        ("lemma3_cost_equals_v0", "the accumulated cost is {m} times V(x₀) (printed Q)", ""),
    ),
    "stability": (
        (
            "gas_ioc_region",
            "the IOC stabilises {m} of the region-of-attraction grid at the printed bound",
            "%",
        ),
    ),
}
#: Rows that measure the lemma itself (claims.csv, where computed): (claim id, sentence with
#: ``{m}``, unit). Where any is present they stand for the result instead of
#: :data:`CAUSES`, whose numbers come from the falling, saturated printed run.
MEASURES: dict[str, tuple[tuple[str, str, str], ...]] = {
    "lemma2": (
        (
            "lemma2_unsaturated_printed_q",
            "with the printed Q, V rises on {m} of the steps of the unsaturated run",
            "%",
        ),
        ("lemma2_unsaturated_symmetric_q", "with its symmetric equivalent, on {m}", "%"),
    ),
    "lemma3": (
        (
            "lemma3_gap_unsaturated",
            "on the unsaturated run with the symmetric Q the cost is V(x₀) + Σβ², the gap "
            "Σβ²/V(x₀) being {m}",
            "",
        ),
        ("lemma3_kappa_star_unsaturated", "and the cost of u = κβ is least at κ* = {m}", ""),
    ),
    "stability": (
        (
            "stability_basin_share",
            "the IOC's basin is {m} of the states any admissible law can bring upright",
            "%",
        ),
    ),
}


#: The kind of a theory result's failure, said before its cause: a typo-class defect (with
#: its fix in "what reproduces it"), an error in a derivation, an impossibility.
KINDS = {
    "lemma1": "A typo-class defect: ",
    "lemma2": "A typo-class defect (the printed Q): ",
    "lemma3": "An error in the derivation: ",
    "stability": "Impossible under the bound: ",
}


def _measured(read: Reader, result: Published) -> list[str]:
    """The sentences of :data:`MEASURES` whose claims are in claims.csv."""
    claims = read.claims
    assert claims is not None
    ids = claims["claim_id"].astype(str)
    parts = []
    for claim_id, sentence, unit in MEASURES.get(result.key, ()):
        rows = claims.index[ids == claim_id]
        if len(rows):
            parts.append(sentence.format(m=read.cell(CLAIMS_FILE, int(rows[0]), "measured", unit)))
    return parts


def _holding_cause(read: Reader, experiment: str) -> str | None:
    """``x₁(0) = 76° lies beyond the holding limit 7.918° at |u| ≤ 10; the bar fell in N of
    N runs`` from the experiment's ``metrics.csv`` (None without those columns)."""
    source = f"{experiment}/metrics.csv"
    metrics = read._frame(source)
    needed = ("x1_0_deg", "holding_limit_deg", "u_bound", "fell")
    if metrics is None or metrics.empty or any(c not in metrics.columns for c in needed):
        return None
    x0 = float(metrics["x1_0_deg"].iloc[0])
    limit = float(metrics["holding_limit_deg"].iloc[0])
    fell = read.count(source, fell=["True"])
    total = str(len(metrics))
    read.facts.append(Fact(total, source, "run_id", None, (), ()))
    if abs(x0) <= limit:
        return f"the bar fell in {fell} of {total} runs"
    if read.holding_stated:  # the cause is said once, then referred to
        return f"the same cause: the bar fell in {fell} of {total} runs"
    read.holding_stated = True
    return (
        f"x₁(0) = {read.cell(source, 0, 'x1_0_deg')} lies beyond the holding limit "
        f"asin(b·U/a) = {read.cell(source, 0, 'holding_limit_deg')} at |u| ≤ "
        f"{read.cell(source, 0, 'u_bound')}: the bar fell in {fell} of {total} runs"
    )


def _cause(read: Reader, result: Published, experiments: Mapping[str, Experiment]) -> str:
    claims = read.claims
    assert claims is not None
    parts = _measured(read, result)
    for claim_id, sentence, unit in () if parts else CAUSES.get(result.key, ()):
        row = _first_failing(claims, result, claim_id)
        if row is not None:
            parts.append(sentence.format(m=read.cell(CLAIMS_FILE, row, "measured", unit)))
    if not parts:
        sims = _simulation_experiments(claims, result, experiments)
        held = _holding_cause(read, sims[0]) if sims else None
        if held:
            parts.append(held)
    if not parts:
        row = _first_failing(claims, result)
        if row is None:
            return "every claim evaluated on the as-printed setup holds"
        parts.append(read.cell(CLAIMS_FILE, row, "reason").rstrip("."))
    kind = KINDS.get(result.key, "")
    return kind + "; ".join(parts) + "."


def _held_cause(read: Reader, result: Published, verdict: str) -> str:
    """The cause line of a result reproduced (or not applicable) as printed."""
    claims = read.claims
    assert claims is not None
    rows = _rows(claims, result, ["as_printed"])
    if verdict == REPRODUCED:
        ids = sorted(set(rows["claim_id"].astype(str)))
        n = read.count(CLAIMS_FILE, claim_id=ids, setup=["as_printed"], verdict=[REPRODUCED])
        return f"{n} of its claims evaluated on the as-printed setup hold."
    row = int(rows.index[0]) if not rows.empty else None
    if row is None:
        return "no claim evaluated on the as-printed setup."
    return read.cell(CLAIMS_FILE, row, "reason")


# --- what reproduces it -------------------------------------------------------------------


def _experiment_scores(claims: pd.DataFrame, result: Published) -> list[tuple[str, str, int, int]]:
    """``(experiment, setup, reproduced, evaluated)`` per experiment outside the as-printed
    setup, best first (ties: reconstructed after readings, then by name)."""
    rows = _rows(claims, result, ["reading", "reconstructed"])
    out = []
    for (exp, setup), group in rows.groupby(
        [rows["experiment"].astype(str), rows["setup"].astype(str)], sort=True
    ):
        verdicts = group["verdict"].astype(str)
        out.append((str(exp), str(setup), int((verdicts == REPRODUCED).sum()), len(group)))
    return sorted(out, key=lambda s: (-s[2], s[1] == "reconstructed", s[0]))


def _score_text(read: Reader, result: Published, experiment: str) -> str:
    claims = read.claims
    assert claims is not None
    ids = sorted(set(_rows(claims, result)["claim_id"].astype(str)))
    ok = read.count(CLAIMS_FILE, claim_id=ids, experiment=[experiment], verdict=[REPRODUCED])
    total = read.count(CLAIMS_FILE, claim_id=ids, experiment=[experiment])
    title = read.title(experiment)
    who = "the reconstruction" if title == "reconstructed" else title
    text = f"{who} reproduces {ok} of {total} claims"
    if "robustness" in claims.columns:
        mine = claims[claims["claim_id"].astype(str).isin(ids)]
        mine = mine[mine["experiment"].astype(str) == experiment]
        if (mine["robustness"].astype(str) == "fragile").any():
            fragile = read.count(
                CLAIMS_FILE,
                claim_id=ids,
                experiment=[experiment],
                verdict=[REPRODUCED],
                robustness=["fragile"],
            )
            text += f", {fragile} of them fragile"
    return text


def _reproduces(read: Reader, result: Published) -> str:
    claims = read.claims
    assert claims is not None
    scores = _experiment_scores(claims, result)
    if result.key in ("lemma1", "lemma2", "lemma3"):
        return _theory_reproduces(read, result)
    if not scores:
        return "no other setup evaluated"
    parts = []
    readings = [s for s in scores if s[1] == "reading"]
    recon = [s for s in scores if s[1] == "reconstructed"]
    if readings:
        parts.append("best reading: " + _score_text(read, result, readings[0][0]))
    if recon:
        where = SEARCH_REFERENCE if result.key in ("fig2", "fig3") and read.value(SEARCH) else ""
        if where:  # the search is referred to: not spelled out further down the box
            read.search_stated = True
        where = where or ("" if read.search_stated else search_setup(read))
        parts.append("reconstructed: " + _score_text(read, result, recon[0][0]) + where)
    return "; ".join(parts) + "."


def _theory_reproduces(read: Reader, result: Published) -> str:
    """The symmetric equivalent Q's checks (claims ending ``_qsym``) and the rest."""
    claims = read.claims
    assert claims is not None
    ids = [str(c) for c in _rows(claims, result)["claim_id"]]
    sym = sorted({c for c in ids if c.endswith("_qsym") or c.startswith("q_sym")})
    if not sym:
        return "no other setup evaluated."
    ok = read.count(CLAIMS_FILE, claim_id=sym, verdict=[REPRODUCED])
    total = read.count(CLAIMS_FILE, claim_id=sym)
    fix = (
        "a symmetric positive definite Q with the printed second row (q12 = q21), which "
        "gives the same law eq. (33)"
    )
    if int(ok) == 0:  # the matrix is not the cause: no reading of Q reproduces the result
        return f"Nothing evaluated: with {fix}, none of its {total} checks holds."
    return f"The fix: {fix}; with it {ok} of {total} checks hold."


def verdict_lines(
    results_root: Path, claims: pd.DataFrame | None, experiments: Sequence[Experiment]
) -> list[VerdictLine]:
    """One :class:`VerdictLine` per result of :data:`PUBLISHED` that claims.csv evaluates."""
    if claims is None or claims.empty:
        return []
    by_name = {e.name: e for e in experiments}
    read = Reader(
        results_root, claims.reset_index(drop=True), {e.name: e.title for e in experiments}
    )
    lines = []
    for result in PUBLISHED:
        if _rows(read.claims, result).empty:
            continue
        verdict = verdict_as_printed(read.claims, result)
        if verdict == NOT_REPRODUCED:
            cause = _cause(read, result, by_name)
        else:
            cause = _held_cause(read, result, verdict)
        reproduces = _reproduces(read, result)
        lines.append(VerdictLine(result, verdict, cause, reproduces, read.take()))
    return lines


# --- lines apart: claims beyond the paper, verdicts sensitive to the printed Ts ------------

BEYOND_RESULT = Published("beyond", "Claims beyond the paper (counted apart)", ())
PRINTED_TS_RESULT = Published("printed-ts", "The paper's own Ts and gain scaling", ())
#: Values of a boolean column of claims.csv as read back as text.
TRUE, FALSE = ("True", "true", "1"), ("False", "false", "0")


def beyond_line(results_root: Path, claims: pd.DataFrame | None) -> VerdictLine | None:
    """The claims that are not the paper's own (``beyond_paper``), counted apart from every
    total of the box; None where claims.csv has no such claim."""
    if claims is None or "beyond_paper" not in claims.columns:
        return None
    read = Reader(results_root, claims.reset_index(drop=True))
    apart = read.claims[beyond_paper(read.claims)] if read.claims is not None else None
    if apart is None or apart.empty:
        return None
    n = read.count(CLAIMS_FILE, beyond_paper=TRUE)
    ok = read.count(CLAIMS_FILE, beyond_paper=TRUE, verdict=[REPRODUCED])
    return VerdictLine(
        BEYOND_RESULT,
        "counted apart",
        f"{n} evaluation{'' if str(n) == '1' else 's'} of claims the paper does not make; "
        "none of them is in the totals above.",
        f"{ok} of them reproduced.",
        read.take(),
    )


def printed_ts_line(results_root: Path, claims: pd.DataFrame | None) -> VerdictLine | None:
    """How many verdicts flip at the paper's own printed parameters (Ts/2, Ts/10, the
    printed gain scaling; column ``printed_ts_sensitive``), apart from the replication's
    arbitrary choices; None without that column."""
    if claims is None or "printed_ts_sensitive" not in claims.columns:
        return None
    read = Reader(results_root, claims.reset_index(drop=True))
    tested = read.count(CLAIMS_FILE, printed_ts_sensitive=TRUE + FALSE)
    if tested == "0":
        return None
    flips = read.count(CLAIMS_FILE, printed_ts_sensitive=TRUE)
    return VerdictLine(
        PRINTED_TS_RESULT,
        "sensitive" if flips != "0" else "insensitive",
        f"{flips} of {tested} verdicts tested flip at the paper's printed parameters changed "
        "as Ts/2, Ts/10 or the printed gain scaling.",
        "These are the paper's own parameters, apart from the replication's arbitrary "
        "choices (the fragile marks).",
        read.take(),
    )


VERDICT_NOTE = (
    "Verdict as printed: on the paper's own numbers (x₁(0), |u| bound, gains and equations as "
    "printed); reproduced only if every claim of the result holds there. Every number in this "
    "box is read from the result files (listed under Reproducibility); each result's section "
    "below compares published and measured per setup."
)


def verdict_section(
    inputs: Inputs,
    lines: Sequence[VerdictLine] | None = None,
    limits: VerdictLine | None = None,
    first: Sequence[VerdictLine] = (),
) -> list[Block]:
    """The verdict box: the lines ``first`` (the headline claim), the published results'
    lines, the limits line and the lines apart (:func:`beyond_line`,
    :func:`printed_ts_line`)."""
    if lines is None:
        lines = verdict_lines(inputs.results_root, inputs.claims, inputs.experiments)
    extra = [
        line
        for line in (
            limits,
            printed_ts_line(inputs.results_root, inputs.claims),
            beyond_line(inputs.results_root, inputs.claims),
        )
        if line is not None
    ]
    if not lines and not extra:
        return [missing_note("results/claims.csv (written by rwp check): no verdict to show")]
    apart = (BEYOND_RESULT.key, PRINTED_TS_RESULT.key)  # no section of their own
    rows = tuple(
        (
            line.result.label,
            "" if line.result.key in apart else line.result.anchor,
            line.verdict,
            line.cause,
            line.reproduces,
        )
        for line in [*first, *lines, *extra]
    )
    return [VerdictBox(rows, VERDICT_NOTE)]
