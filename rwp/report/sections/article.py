"""The sections that make the report read as a replication article: the introduction, the
methods, the discussion and conclusion, the limitations and the reproducibility section.

The paper's numbers come from :mod:`rwp.paper`; the search's counts from its summary (read
as facts, as in the verdict box); the tolerances are the replication's own, fixed before any
result was seen (``experiments/claims.yaml``); setups are named by their titles.
"""

from __future__ import annotations

from rwp import paper
from rwp.report.document import Block, Code, Heading, Links, Paragraph, Table
from rwp.report.formatting import format_value
from rwp.report.names import FIGURE_PREFIX, REMARK, setup_title, typeset
from rwp.report.sections.common import (
    CLAIMS_PAGE,
    PROVENANCE_PAGE,
    Inputs,
    experiment_page,
    titles_of,
)
from rwp.report.sections.glossary import TERMS
from rwp.report.sections.reader import Reader
from rwp.report.sections.search import SEARCH


def _n(value: float) -> str:
    return format_value(value, "", "")


def introduction_section() -> list[Block]:
    """The paper and its claims, in a paragraph."""
    return [
        Heading(2, "Introduction", "introduction"),
        Paragraph(
            "The paper designs a discrete-time inverse optimal controller (IOC, eq. (33)) for "
            "a reaction wheel pendulum from a passivity argument, and claims: that the IOC "
            "stabilises the bar from a large initial angle under a saturated input; that a "
            "sweep of the weight q21 (Fig. 2) gives first-order responses below a threshold "
            "and overshoot above it, with the fastest settling near 400 ms; that the IOC "
            "settles sooner than a Lyapunov law (eq. (34)) and an IDA-PBC law (eq. (35)), "
            "by 110 samples, and without their overshoot (Fig. 3, the headline claim); that "
            "the closed loop is passive and its Lyapunov function decreases (Lemmas 1 and 2), "
            "that the cost of the law equals that function at the start (Lemma 3), and that "
            "the stability is global. This replication checks each statement with the "
            "paper's own numbers, with each other reading of the points the paper leaves "
            "open, and with setups found afterwards by a search over those readings."
        ),
    ]


def _readings_table(inputs: Inputs) -> list[Block]:
    """Every setup by its title and what it reads differently, one row per setup title
    with the results it is run for."""
    rows: dict[str, tuple[list[str], str]] = {}
    for exp in inputs.experiments:
        if exp.kind != "simulation" or exp.setup not in ("as_printed", "reading", "reconstructed"):
            continue
        reading = typeset(str(exp.manifest.get("reading") or ""))
        if exp.setup == "as_printed":
            reading = "the paper's own numbers"
        elif exp.setup == "reconstructed":
            reading = (
                "the best point of the search's main grid, found after the fact (not what the "
                "authors ran; not the best guess of What the data can and cannot tell)"
            )
        figure = FIGURE_PREFIX.match(exp.title)
        result = figure.group(1) if figure else typeset(exp.title)
        results, _ = rows.setdefault(setup_title(exp.title), ([], reading))
        results.append(result)
    if not rows:
        return []
    return [
        Table(
            ("Setup", "Run for", "What it reads differently"),
            tuple((name, ", ".join(res), reading) for name, (res, reading) in rows.items()),
            caption="The setups: the printed one, each reading of an open point, and the "
            "reconstructions.",
            css_class="cards",
        )
    ]


#: The search's identified set (how many setups it scored in all, how much a tie says).
IDENTIFIED = "search/identified_set.json"


def _search_paragraph(inputs: Inputs) -> Paragraph | None:
    """What the search tunes, against how many statements, how many setups it scores (the
    main grid, ``search/summary.json``; in all, ``search/identified_set.json``) and what a
    tie can therefore mean."""
    read = Reader(inputs.results_root, None, titles_of(inputs))
    points = read.json(SEARCH, "n_points")
    observables = read.json(SEARCH, "n_observables")
    if points is None or observables is None:
        return None
    text = (
        f"The search scores candidate setups against {observables} yes-or-no statements of "
        "Figs. 2 and 3 (claims on one measured quantity count once; a setup's score is the "
        f"number it reproduces): first a grid of {points} over the initial angle, the bound, "
        "the first row of f (eq. (6) or Appendix 1), the comparators' scaling (printed "
        "1/(Ts b) or ref. [8]'s 1/b), the q21 of Fig. 3 and the settling band (the "
        "replication's own choice); stages over b and a follow, about eight settings in all"
    )
    scored = read.json(IDENTIFIED, "evidence", "n_points_scored")
    x_res = read.json(IDENTIFIED, "edges", "x1_0_deg", "resolution", unit="")
    bu_res = read.json(IDENTIFIED, "edges", "b_times_U", "resolution", unit="")
    if scored is not None and x_res is not None and bu_res is not None:
        text += (
            "; then a refinement at the edges of the best-scoring set, each edge measured "
            f"between a setup that reaches the best score and one that does not, within "
            f"{x_res}° in the start and {bu_res} rad/s² in b·U: {scored} setups scored in all"
        )
    text += (
        ". Setups with the same score cannot be told apart by the figures (a tie): the set "
        "of setups at the best score is what the figures leave open, and the best guess "
        "within it (the fewest printed values changed) is a guess, not a finding."
    )
    if scored is not None:
        text += " How much reaching the best score says is under What the data can and cannot tell."
    return Paragraph(text)


def methods_section(inputs: Inputs) -> list[Block]:
    """The model and its discretisation, the laws, the settling rule and tolerances, the
    readings, the search, and the terms."""
    lyap, ida = paper.LYAPUNOV_GAINS, paper.IDAPBC_GAINS
    (q11, q12), (q21, q22) = paper.APPENDIX_Q
    blocks: list[Block] = [
        Heading(2, "Methods", "methods"),
        Heading(3, "Model and discretisation", "methods-model"),
        Paragraph(
            "The plant is eq. (2): x₁' = x₂, x₂' = a sin x₁ − b u, with x₁ the bar's angle from "
            f"upright, a = {_n(paper.A)} (rad/s)² and b = {_n(paper.B)} rad/s² per unit of u "
            f"(Section 4); the wheel speeds up as θ'' = c u with c = {_n(paper.C)}, taken "
            "from ref. [8] (see Limitations). The laws act on the paper's discrete model, the "
            f"forward Euler step eq. (4) with Ts = {format_value(paper.TS, '', 's')}, which "
            "is also what is simulated; each run is repeated on the continuous plant under "
            "the same sampled input, and the differences are listed on each setup's page."
        ),
        Heading(3, "The laws", "methods-laws"),
        Paragraph(
            f"The IOC, eq. (33), with the weight matrix of Appendix 1 (q11 = {_n(q11)}, "
            f"q12 = {_n(q12)}, q21 = {_n(q21)}, q22 = {_n(q22)}); the Lyapunov law eq. (34) "
            f"(k1 = {_n(lyap['k1'])}, k2 = {_n(lyap['k2'])}) and the IDA-PBC law eq. (35) "
            f"(j1 = {_n(ida['j1'])}, α = {_n(ida['alpha'])}, r2 = {_n(ida['r2'])}), both "
            "scaled by 1/(Ts b) as printed. Every input is saturated at |u| ≤ U, with "
            f"U = {_n(paper.U_BOUND)} as printed, from x₁(0) = {_n(paper.X1_0_DEG)}° at rest, "
            f"for N = {_n(paper.APPENDIX_N)} samples. Baselines the paper does not have: a "
            "linear-quadratic regulator, a nonlinear model-predictive controller and the "
            "fastest entry into the settling band any input within the bound allows."
        ),
        Heading(3, "Settling rule and tolerances", "methods-settling"),
        Paragraph(
            "A run settles at the first sample after which |x₁| stays inside the settling "
            "band to the run's last sample, the bar at rest there; the band is 2 % of "
            "|x₁(0)| unless a setup says otherwise. A run whose bar passes horizontal has "
            "fallen and never settles. Times are compared in whole samples. Each claim's "
            "tolerance was fixed from the paper's wording before any result was seen: "
            '±10 % for a value read off a figure ("about"), ±10 samples for a count, '
            '1 % of |x₁(0)| for "no overshoot" and for curves that "overlap"; theory '
            "statements are exact, except Lemma 3's infinite sum (1 %). A verdict that "
            "flips under a reasonable change of the band, a tolerance or the horizon is "
            "marked fragile (⚠)."
        ),
        Heading(3, "The readings", "methods-readings"),
        Paragraph(
            "Where the paper can be read more than one way, each reading is a setup of its "
            "own, run in full; the verdict as printed uses only the paper's own numbers."
        ),
        *_readings_table(inputs),
        Heading(3, "The reconstruction search", "methods-search"),
    ]
    search = _search_paragraph(inputs)
    if search is not None:
        blocks.append(search)
    blocks.append(Heading(3, "Terms", "terms"))
    blocks.append(
        Table(
            ("Term", "Meaning"),
            tuple((k, v) for k, v in TERMS),
            caption="The terms of the tables, once.",
            css_class="cards",
        )
    )
    return blocks


def discussion_section() -> list[Block]:
    """What the results mean, and the conclusion."""
    return [
        Heading(2, "Discussion and conclusion", "discussion"),
        Paragraph(
            "The figures cannot come from the printed numbers: the printed bound cannot hold "
            "the bar at the printed start (the holding limit of the verdict box), and every "
            "verdict as printed follows from that one cause. What the figures pin down, at "
            "the printed a, is one small spot of settings far from the printed ones: a smaller "
            "start and several times the printed actuator authority b·U; how that authority "
            "splits between b and the bound they cannot tell where the weights q21, q22 are "
            "rescaled with b (What the data can and cannot tell). Read another way, with a start "
            "inside the holding limit or with a larger bound, the Fig. 2 sweep and most of "
            "Fig. 3 reproduce, but the headline claim does not: where the three laws settle, "
            "they settle within a few samples of each other, because all three saturate and "
            "the comparators chatter at the bound. Only the reconstruction, found afterwards "
            "by the search, comes near the printed lead, and it still misses its tolerance."
        ),
        Paragraph(
            "The theory verdicts are of three kinds. The printed weight matrix is not "
            "symmetric, a typo-class defect with a fix that changes nothing else: its "
            "symmetric equivalent gives the same law, and with it Lemma 1 holds and the "
            "Lyapunov function decreases on the unsaturated run. Lemma 3's identity between "
            "the cost and the Lyapunov function at the start fails for every weight matrix by "
            "a sum its derivation drops: an error in the derivation. Global stability is "
            "impossible under any bounded input, since no admissible input holds the bar "
            "beyond the holding limit."
        ),
        Paragraph(
            "Conclusion: the IOC law eq. (33) regulates the bar where the bound allows, close "
            "to the fastest any admissible input allows (Physical limits), but the paper's "
            "comparative "
            "claim is supported neither by its printed setup nor by any reading tested, and "
            "its figures require an actuator several times stronger than printed."
        ),
    ]


def limitations_section() -> list[Block]:
    """What the replication could not have, and what stands in for it."""
    items = (
        "The published figure images are not available to the replication (only the text, "
        "its equations and the appendix are), so no curve is compared point by point. "
        "What stands in for them are the numbers the text reads off the figures, each a "
        "claim with a tolerance fixed before any run; the replication's own figures are "
        "drawn in the paper's form for a reader to compare with the printed ones.",
        f"The wheel constant c = {_n(paper.C)} is not printed in the paper; it is taken from "
        "ref. [8]. Only the wheel speeds depend on it, no verdict on the bar does.",
        "The search measures each edge of the set at the best score to a stated resolution; "
        "an edge set by a rule (the fall rule, the physical domain) is the rule's, not the "
        "data's, and where the set is in pieces a setup beyond a measured edge may still "
        "reach its score. It tunes only the settings named under Methods; every other "
        "printed number (the gains, Ts, c) is held. Its best guess is one point of that set.",
        "The fastest settling any admissible input allows is a local optimum of a nonlinear "
        "solver, an upper bound on the true limit.",
        "The settling band, the tolerances and the horizon are the replication's choices; "
        "the verdicts that flip under a reasonable change of them are marked fragile.",
    )
    return [Heading(2, "Limitations", "limitations")] + [Paragraph(t) for t in items]


#: The commands that rebuild every number and figure of the report.
COMMANDS = (
    "make reproduce                          # every spec, the claims, the report",
    ".venv/bin/rwp reproduce --out results --force   # every experiment again",
    ".venv/bin/rwp check --out results       # the claims gate against the expected file",
    ".venv/bin/rwp report --out results      # REPORT.md and report.html",
    ".venv/bin/rwp run experiments/fig3_as_printed.yaml   # one setup",
)


def reproducibility_section(inputs: Inputs) -> list[Block]:
    """Commands, provenance and every file behind the report (last)."""
    blocks: list[Block] = [
        Heading(2, "Reproducibility", "files"),
        Code(
            COMMANDS,
            "Every number and figure of this report is read from the result files the "
            "following commands write (the specs are in experiments/, the results in results/):",
        ),
    ]
    items = [("Every claim: each row of the claims table, the matrix, the deviations", CLAIMS_PAGE)]
    if inputs.claims is not None:
        items.append(("The claims table (CSV)", "claims.csv"))
    items.append(("Provenance: spec and code hashes, versions", PROVENANCE_PAGE))
    for exp in inputs.experiments:
        items.append((REMARK.sub("", typeset(exp.title)), experiment_page(exp.name)))
    blocks.append(Links(tuple(items)))
    return blocks
