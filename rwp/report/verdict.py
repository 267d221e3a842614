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
from typing import Any

import pandas as pd

from rwp.report.formatting import format_value
from rwp.report.results import Experiment, read_csv, read_json

CLAIMS_FILE = "claims.csv"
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
class Fact:
    """One number (or short measured text) of the verdict box and where it was read.

    Attributes
    ----------
    text : str
        As printed in the box (:func:`rwp.report.formatting.format_value`).
    source : str
        File relative to the results root, e.g. ``claims.csv``, ``roa/summary.json``.
    column : str
        CSV column (a cell or a count), or "" for JSON.
    row : int or None
        CSV row (0-based, header excluded) of a cell; None for a count or JSON.
    key : tuple of str or int
        JSON key path, mapping keys and list indices (JSON facts only).
    where : tuple of (str, tuple of str)
        For a count: rows of ``source`` whose ``column`` values (as text) are in the given
        sets; ``text`` is the number of such rows.
    """

    text: str
    source: str
    column: str = ""
    row: int | None = None
    key: tuple[str | int, ...] = ()
    where: tuple[tuple[str, tuple[str, ...]], ...] = ()


@dataclass(frozen=True)
class VerdictLine:
    """One line of the verdict box."""

    result: Published
    verdict: str
    cause: str
    reproduces: str
    facts: tuple[Fact, ...] = field(default=(), repr=False)


class Reader:
    """Reads the values of the verdict box from a results tree and records each as a
    :class:`Fact` (see :meth:`take`)."""

    def __init__(self, root: Path, claims: pd.DataFrame | None) -> None:
        self.root = Path(root)
        self._json: dict[str, Any] = {}
        self.claims = claims
        self.facts: list[Fact] = []
        self._frames: dict[str, pd.DataFrame | None] = {}
        self.search_stated = False  # the search's setup is spelled out once per box

    def take(self) -> tuple[Fact, ...]:
        """The facts read since the last call."""
        out, self.facts = tuple(self.facts), []
        return out

    def _frame(self, source: str) -> pd.DataFrame | None:
        if source == CLAIMS_FILE:
            return self.claims
        if source not in self._frames:
            self._frames[source] = read_csv(self.root / source)
        return self._frames[source]

    def cell(self, source: str, row: int, column: str) -> str:
        """The cell ``column`` of row ``row`` of ``source``, formatted."""
        frame = self._frame(source)
        assert frame is not None
        text = format_value(parsed(frame[column].iloc[row]), column)
        self.facts.append(Fact(text, source, column, row))
        return text

    def count(self, source: str, **where: Sequence[str]) -> str:
        """The number of rows of ``source`` whose columns take one of the given values."""
        frame = self._frame(source)
        assert frame is not None
        mask = pd.Series(True, index=frame.index)
        for column, values in where.items():
            mask &= frame[column].astype(str).isin([str(v) for v in values])
        text = str(int(mask.sum()))
        pairs = tuple((c, tuple(str(v) for v in vs)) for c, vs in where.items())
        self.facts.append(Fact(text, source, pairs[0][0] if pairs else "", None, (), pairs))
        return text

    def value(self, source: str, *key: str | int) -> Any:
        """The raw value at ``key`` (mapping keys, list indices) of the JSON file ``source``;
        None if absent. Not a fact: use :meth:`json` for a value the box prints."""
        if source not in self._json:
            self._json[source] = read_json(self.root / source, required=False)
        data: Any = self._json[source]
        for part in key:
            if isinstance(part, int) and isinstance(data, list) and -len(data) <= part < len(data):
                data = data[part]
            elif isinstance(part, str) and isinstance(data, Mapping) and part in data:
                data = data[part]
            else:
                return None
        return data

    def json(self, source: str, *key: str | int) -> str | None:
        """The value at ``key`` of the JSON file ``source``, formatted; None if absent (or
        null)."""
        data = self.value(source, *key)
        if data is None:
            return None
        column = next((str(k) for k in reversed(key) if isinstance(k, str)), "")
        text = format_value(data, column)
        self.facts.append(Fact(text, source, key=tuple(key)))
        return text


def parsed(value: Any) -> Any:
    """A cell read as text (a mixed column of claims.csv) as the number it spells, if any."""
    if isinstance(value, str):
        try:
            return float(value)
        except ValueError:
            return value
    return value


# --- helpers over claims.csv --------------------------------------------------------------


def _rows(claims: pd.DataFrame, result: Published, setups: Sequence[str] | None = None):
    ids = claims["claim_id"].astype(str)
    mask = ids.map(result.owns)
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
#: value of its as-printed row), used where that row is not reproduced.
CAUSES: dict[str, tuple[tuple[str, str], ...]] = {
    "lemma1": (
        ("q_printed_symmetric", "the printed Q is not symmetric"),
        (
            "q_printed_positive_definite",
            "the smallest eigenvalue of its symmetric part is {m}, so V is indefinite",
        ),
        ("ineq12_holds", "inequality (12) fails on a fraction {m} of the checked grid"),
    ),
    "lemma2": (
        ("lemma2_v_decreases", "V = ½xᵀQx rises on a fraction {m} of the steps (printed Q)"),
    ),
    "lemma3": (("lemma3_cost_equals_v0", "the accumulated cost is {m} times V(x₀) (printed Q)"),),
    "stability": (
        (
            "gas_ioc_region",
            "the IOC stabilises a fraction {m} of the region-of-attraction grid at the "
            "printed bound",
        ),
    ),
}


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
        return f"the bar fell in {fell} of {total} runs of {experiment}"
    return (
        f"x₁(0) = {read.cell(source, 0, 'x1_0_deg')}° lies beyond the holding limit "
        f"asin(b·U/a) = {read.cell(source, 0, 'holding_limit_deg')}° at |u| ≤ "
        f"{read.cell(source, 0, 'u_bound')}: the bar fell in {fell} of {total} runs"
    )


def _cause(read: Reader, result: Published, experiments: Mapping[str, Experiment]) -> str:
    claims = read.claims
    assert claims is not None
    parts = []
    for claim_id, sentence in CAUSES.get(result.key, ()):
        row = _first_failing(claims, result, claim_id)
        if row is not None:
            parts.append(sentence.format(m=read.cell(CLAIMS_FILE, row, "measured")))
    if not parts:
        sims = _simulation_experiments(claims, result, experiments)
        held = _holding_cause(read, sims[0]) if sims else None
        if held:
            parts.append(held)
    if not parts:
        row = _first_failing(claims, result)
        if row is None:
            return "every claim evaluated on the as-printed setup holds"
        claim_id = str(claims["claim_id"].iloc[row])
        parts.append(f"{claim_id}: {read.cell(CLAIMS_FILE, row, 'reason')}")
    return "; ".join(parts) + "."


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
    claim_id = str(claims["claim_id"].iloc[row])
    return f"{claim_id}: {read.cell(CLAIMS_FILE, row, 'reason')}."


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
    ids = sorted({str(c) for c in claims["claim_id"] if result.owns(str(c))})
    ok = read.count(CLAIMS_FILE, claim_id=ids, experiment=[experiment], verdict=[REPRODUCED])
    total = read.count(CLAIMS_FILE, claim_id=ids, experiment=[experiment])
    text = f"{experiment} reproduces {ok} of {total} claims"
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


SEARCH = "search/summary.json"


def _search_region(read: Reader, figure: str) -> str:
    """The search's tie set for ``figure`` as a region (``region`` of search/summary.json):
    how many grid points share the best score and the ranges of x₁(0) and of the bound;
    "" where the search did not write a region."""
    src, base = SEARCH, ("region", figure)
    if read.value(src, *base) is None:
        return ""
    ties = read.json(src, *base, "n_ties")
    score = read.json(src, *base, "best_score")
    of = read.json(src, *base, "n_observables")
    parts = [f"{ties} grid points reproduce {score} of {of} observables"]
    lo, hi = (read.json(src, *base, "ranges", "x1_0_deg", i) for i in (0, 1))
    if lo is not None and hi is not None:
        parts.append(f"x₁(0) {lo}–{hi}°")
    ulo, uhi = (read.json(src, *base, "ranges", "u_bound", i) for i in (0, 1))
    if ulo is not None and uhi is not None:
        unsat = read.value(src, *base, "ranges", "u_bound_unsaturated_in_ties")
        parts.append(f"|u| ≤ {ulo}–{uhi}" + (" or unbounded" if unsat else ""))
    text = "search region, found after the fact: " + ", ".join(parts)
    if not read.search_stated:
        peak = read.json(src, "region", "plausibility", "max_peak_abs_u")
        bound = read.json(src, "region", "plausibility", "printed_bound")
        rpm = read.json(src, "region", "plausibility", "max_abs_final_wheel_speed_rpm")
        if peak is not None and bound is not None:
            extra = f"; the best setup for both figures drives |u| up to {peak} (printed: {bound})"
            if rpm is not None:
                extra += f" and leaves the wheel at {rpm} rpm"
            text += extra
        read.search_stated = True
    return text


def _search_setup(read: Reader) -> str:
    """The search's best setup, from ``search/summary.json`` ("" if absent); after its first
    mention in the box, only the caveat."""
    if read.search_stated:
        return " (found after the fact)"
    src = SEARCH
    parts = []
    x0 = read.json(src, "rank1_setup", "setup_x1_0_deg")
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
        region = _search_region(read, result.key) if result.key in ("fig2", "fig3") else ""
        where = f" ({region})" if region else _search_setup(read)
        parts.append("reconstructed: " + _score_text(read, result, recon[0][0]) + where)
    return "; ".join(parts) + "."


def _theory_reproduces(read: Reader, result: Published) -> str:
    """The symmetric equivalent Q's checks (claims ending ``_qsym``) and the rest."""
    claims = read.claims
    assert claims is not None
    ids = [str(c) for c in claims["claim_id"] if result.owns(str(c))]
    sym = sorted({c for c in ids if c.endswith("_qsym") or c.startswith("q_sym")})
    if not sym:
        return "no other setup evaluated."
    ok = read.count(CLAIMS_FILE, claim_id=sym, verdict=[REPRODUCED])
    total = read.count(CLAIMS_FILE, claim_id=sym)
    return f"With the symmetric equivalent Q (same law eq. (33)): {ok} of {total} checks hold."


def verdict_lines(
    results_root: Path, claims: pd.DataFrame | None, experiments: Sequence[Experiment]
) -> list[VerdictLine]:
    """One :class:`VerdictLine` per result of :data:`PUBLISHED` that claims.csv evaluates."""
    if claims is None or claims.empty:
        return []
    read = Reader(results_root, claims.reset_index(drop=True))
    by_name = {e.name: e for e in experiments}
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


# --- physical limits (beyond the paper) ---------------------------------------------------

LIMITS = "limits/summary.json"
LIMITS_RESULT = Published("limits", "Physical limits (beyond the paper)", ())
#: Verdict words of the limits line: the printed start is possible only by a swing-up (a
#: time-optimal manoeuvre was found) or not at all (none found up to the horizon).
SWING_UP_ONLY, NOT_POSSIBLE = "possible only by a swing-up", "not possible"


def limits_line(results_root: Path) -> VerdictLine | None:
    """The line on the physical limits, from ``results/limits/summary.json`` (the limits
    analysis): the fastest possible settling against the paper's law, the states that can be
    brought upright against those the paper's law brings, and whether the printed start
    (76°, |u| ≤ 10) can be made upright, and with what. None without that file."""
    read = Reader(results_root, None)
    src = LIMITS
    if read.value(src) is None:
        return None
    cause = []
    exp = read.value(src, "headline_experiment")
    law = read.value(src, "headline_controller")
    limit = read.json(src, "headline_band_limit_s")
    settle = read.json(src, "headline_settling_s")
    ratio = read.json(src, "headline_ratio_to_band_limit")
    if exp and limit is not None:
        text = f"fastest possible entry into the settling band in {exp}: {limit} s"
        if settle is not None and law:
            text += f"; the paper's {law} takes {settle} s"
            text += f" ({ratio} times the limit)" if ratio is not None else ""
        cause.append(text)
    lower = read.json(src, "roa_possible_fraction_lower")
    paper = read.json(src, "roa_paper_law_fraction")
    roa_bound = read.json(src, "roa_u_bound")
    if lower is not None and paper is not None:
        at = f" at |u| ≤ {roa_bound}" if roa_bound is not None else ""
        cause.append(
            f"of the region-of-attraction grid{at}, at least a fraction {lower} can be brought "
            f"upright, the paper's law brings {paper}"
        )
    x0 = read.json(src, "printed_x1_0_deg")
    bound = read.json(src, "printed_u_bound")
    hold = read.json(src, "printed_holding_limit_deg")
    parts = []
    if x0 is not None and bound is not None:
        head = f"x₁(0) = {x0}° with |u| ≤ {bound}"
        if hold is not None:
            head += f": beyond the holding limit {hold}°, the bar cannot be held still"
        parts.append(head)
    best = read.json(src, "printed_band_limit_s")
    if best is not None:
        text = f"a minimum-time swing-up enters the band in {best} s"
        swing_deg = read.json(src, "printed_optimal_max_abs_x1_deg")
        text += f" (through the hanging position, |x₁| up to {swing_deg}°)" if swing_deg else ""
        parts.append(text)
    upright = read.value(src, "printed_upright_by_admissible_controller")
    if upright:
        swing = read.json(src, "printed_swing_settling_s")
        rpm = read.json(src, "printed_swing_peak_wheel_speed_rpm")
        text = "a swing-up law (energy pumping, then eq. (33)) settles"
        text += f" in {swing} s" if swing is not None else ""
        text += f" with the wheel peaking at {rpm} rpm" if rpm is not None else ""
        parts.append(text)
    elif upright is not None:
        parts.append("the swing-up feedback law tried did not settle in its run")
    if not cause and not parts:
        return None
    verdict = SWING_UP_ONLY if best is not None or upright else NOT_POSSIBLE
    return VerdictLine(
        LIMITS_RESULT,
        verdict,
        ("; ".join(cause) + ".") if cause else "no law measured against the limit.",
        ("; ".join(parts) + ".") if parts else "",
        read.take(),
    )
