"""The claims matrix: which setup reproduces which claim (claims as rows, setups as columns)."""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from dataclasses import dataclass

import pandas as pd

from rwp.report.document import Block, Heading, Paragraph, Table
from rwp.report.formatting import format_value
from rwp.report.names import column_title, typeset
from rwp.report.sections.common import (
    Inputs,
    beyond_paper,
    mark,
    missing_note,
    setup_name,
    verdict_class,
)

# --- which setup reproduces which claim -----------------------------------------------

#: Column groups of the claims matrix: (key, heading, name in the summary sentences).
MATRIX_GROUPS = (
    ("printed", "printed", "As printed"),
    ("readings", "readings", "Readings"),
    ("reconstructed", "reconstructed", "Reconstructed, found after the fact by the search"),
    ("analyses", "analyses", "Analyses"),
    ("other", "other", "Other setups"),
)
#: Group of a simulation's column, by the setup of its claims.csv rows.
GROUP_OF_SETUP = {"as_printed": "printed", "reading": "readings", "reconstructed": "reconstructed"}
#: Verdicts in the order the summary counts them; others follow in sorted order.
VERDICT_ORDER = ("reproduced", "not reproduced", "not applicable")
MATRIX_LEGEND = (
    "✓ reproduced · ✗ not reproduced · – not applicable · blank: not evaluated there. "
    "Columns are experiments (results/<experiment>/), grouped by setup; a column "
    "<analysis>:<case> is one case of an analysis. Every cell is a row of results/claims.csv."
)


@dataclass(frozen=True)
class ClaimsMatrix:
    """Verdicts of ``claims.csv`` as claims (rows) by experiments (columns).

    Attributes
    ----------
    claims : tuple of (str, str)
        ``(claim id, statement)`` per row; claims.yaml's order, then claims only in the CSV.
    columns : tuple of str
        Experiment per column (``claims.csv``'s ``experiment``), grouped as :attr:`groups`.
    groups : tuple of (str, int)
        ``(group key, number of columns)`` in :data:`MATRIX_GROUPS` order, non-empty only.
    verdicts : dict
        ``(claim id, experiment) -> verdict`` (absent: not evaluated).
    reasons : dict
        ``(claim id, experiment) -> reason``.
    """

    claims: tuple[tuple[str, str], ...]
    columns: tuple[str, ...]
    groups: tuple[tuple[str, int], ...]
    verdicts: dict[tuple[str, str], str]
    reasons: dict[tuple[str, str], str]

    def group_columns(self) -> dict[str, tuple[str, ...]]:
        """The columns of each group."""
        out, start = {}, 0
        for key, span in self.groups:
            out[key] = self.columns[start : start + span]
            start += span
        return out


def _column_group(experiment: str, setups: set[str], kinds: Mapping[str, str]) -> str:
    base = experiment.split(":", 1)[0]
    if kinds.get(base, "simulation") != "simulation":
        return "analyses"
    groups = {GROUP_OF_SETUP.get(setup, "other") for setup in setups}
    return groups.pop() if len(groups) == 1 else "other"


def claims_matrix(
    claims: pd.DataFrame,
    statements: Mapping[str, str] | None = None,
    kinds: Mapping[str, str] | None = None,
    order: Sequence[str] = (),
) -> ClaimsMatrix:
    """Build the matrix of verdicts from the rows of ``claims.csv``.

    Parameters
    ----------
    claims : DataFrame
        ``claims.csv`` (``claim_id``, ``setup``, ``experiment``, ``verdict``, ``reason``).
    statements : mapping, optional
        ``{claim id: statement}`` from ``experiments/claims.yaml``, in its order.
    kinds : mapping, optional
        ``{experiment folder: manifest kind}``; an experiment ``name:case`` whose folder is
        an analysis goes to the ``analyses`` group, simulations to the group of their setup.
    order : sequence of str
        Experiment folders in the report's order (columns follow it within a group).
    """
    statements, kinds = dict(statements or {}), dict(kinds or {})
    ids = [str(c) for c in claims["claim_id"]]
    exps = [str(e) for e in claims["experiment"]]
    setups: dict[str, set[str]] = {}
    for exp, setup in zip(exps, claims["setup"].astype(str), strict=True):
        setups.setdefault(exp, set()).add(setup)
    verdicts: dict[tuple[str, str], str] = {}
    reasons: dict[tuple[str, str], str] = {}
    for cid, exp, verdict, reason in zip(
        ids, exps, claims["verdict"].astype(str), claims["reason"], strict=True
    ):
        key = (cid, exp)
        # a pair listed twice keeps both verdicts, joined, rather than hiding one
        verdicts[key] = verdict if verdicts.get(key, verdict) == verdict else "mixed"
        reasons[key] = "; ".join(r for r in (reasons.get(key), format_value(reason)) if r)
    rank = {name: i for i, name in enumerate(order)}
    group_rank = {key: i for i, (key, _, _) in enumerate(MATRIX_GROUPS)}
    group_of = {exp: _column_group(exp, s, kinds) for exp, s in setups.items()}

    def column_key(exp: str) -> tuple[int, int, str]:
        base = exp.split(":", 1)[0]
        return (group_rank[group_of[exp]], rank.get(base, len(rank)), exp)

    columns = tuple(sorted(setups, key=column_key))
    groups: list[tuple[str, int]] = []
    for group, _, _ in MATRIX_GROUPS:
        span = sum(1 for exp in columns if group_of[exp] == group)
        if span:
            groups.append((group, span))
    listed = list(statements) + [cid for cid in dict.fromkeys(ids) if cid not in statements]
    rows = tuple((cid, statements.get(cid, "")) for cid in listed)
    return ClaimsMatrix(rows, columns, tuple(groups), verdicts, reasons)


def _count_phrase(counts: Mapping[str, int]) -> str:
    """``"3 reproduced, 2 not reproduced"``: reproduced always, other verdicts where any."""
    ordered = ["reproduced"] + [v for v in VERDICT_ORDER[1:] if counts.get(v)]
    ordered += sorted(v for v in counts if v not in VERDICT_ORDER and counts[v])
    return ", ".join(f"{counts.get(v, 0)} {v}" for v in ordered)


def matrix_sentences(matrix: ClaimsMatrix) -> list[str]:
    """One sentence per column group with its counts, and one on the claims no
    experiment reproduces (every number counted from the matrix, i.e. claims.csv)."""
    names = {key: name for key, _, name in MATRIX_GROUPS}
    out = []
    for key, cols in matrix.group_columns().items():
        cells = [(cid, exp) for cid, _ in matrix.claims for exp in cols]
        verdicts = [matrix.verdicts[c] for c in cells if c in matrix.verdicts]
        counts = {v: verdicts.count(v) for v in dict.fromkeys(verdicts)}
        evaluated = {cid for cid, exp in cells if (cid, exp) in matrix.verdicts}
        held = {cid for cid, exp in cells if matrix.verdicts.get((cid, exp)) == "reproduced"}
        n_exp = f"{len(cols)} experiment{'s' if len(cols) != 1 else ''}"
        out.append(
            f"{names[key]} ({n_exp}): of {len(verdicts)} evaluations, {_count_phrase(counts)}; "
            f"{len(held)} of the {len(evaluated)} claims evaluated there are reproduced by at "
            "least one experiment of the group."
        )
    evaluated = {cid for cid, _ in matrix.verdicts}
    nowhere = [
        cid
        for cid, _ in matrix.claims
        if cid in evaluated
        and not any(matrix.verdicts.get((cid, exp)) == "reproduced" for exp in matrix.columns)
    ]
    if nowhere:
        out.append(
            f"Reproduced by no setup ({len(nowhere)} of {len(evaluated)} claims evaluated): "
            + ", ".join(nowhere)
            + "."
        )
    else:
        out.append(f"Each of the {len(evaluated)} claims evaluated is reproduced somewhere.")
    return out


def matrix_section(inputs: Inputs) -> list[Block]:
    """Which setup reproduces which claim: the verdicts of claims.csv as a matrix, a
    legend, and a sentence of counts per group of setups."""
    blocks: list[Block] = [Heading(2, "Which setup reproduces which claim", "claims-matrix")]
    if inputs.claims is None or not len(inputs.claims):
        return blocks + [missing_note("results/claims.csv (written by rwp check)")]
    kinds = {exp.name: exp.kind for exp in inputs.experiments}
    titles = {exp.name: exp.title for exp in inputs.experiments}
    matrix = claims_matrix(
        inputs.claims, inputs.statements, kinds, [e.name for e in inputs.experiments]
    )
    headings = {key: heading for key, heading, _ in MATRIX_GROUPS}
    rows, classes, hover = [], [], []
    for cid, statement in matrix.claims:
        verdicts = [matrix.verdicts.get((cid, exp)) for exp in matrix.columns]
        rows.append((typeset(statement) if statement else cid, *(mark(v) for v in verdicts)))
        classes.append(("", *(verdict_class(v) if v else "" for v in verdicts)))
        hover.append(
            (
                cid,
                *(
                    f"{exp}: {v} — {matrix.reasons.get((cid, exp), '')}" if v else ""
                    for exp, v in zip(matrix.columns, verdicts, strict=True)
                ),
            )
        )
    header_titles = ("", *(f"{setup_name(inputs, e, short=False)} ({e})" for e in matrix.columns))
    blocks.append(
        Table(
            ("claim", *(column_title(e, titles) for e in matrix.columns)),
            tuple(rows),
            caption="Verdict per claim (rows) and setup (columns), from results/claims.csv; "
            "hover a claim for its id, a heading for its setup, a cell for its reason.",
            css_class="claims-matrix",
            groups=(("", 1), *((headings[k], n) for k, n in matrix.groups)),
            cell_classes=tuple(classes),
            cell_titles=tuple(hover),
            header_titles=header_titles,
        )
    )
    blocks.append(Paragraph(MATRIX_LEGEND, style="note"))
    apart = beyond_paper(inputs.claims)
    if apart.any():  # the paper's own claims counted, those beyond it apart
        own = claims_matrix(
            inputs.claims[~apart], inputs.statements, kinds, [e.name for e in inputs.experiments]
        )
        blocks += [Paragraph(text) for text in matrix_sentences(own)]
        n = int(apart.sum())
        ok = int((inputs.claims.loc[apart, "verdict"].astype(str) == "reproduced").sum())
        blocks.append(
            Paragraph(
                f"Beyond the paper, counted apart from the totals above: {n} evaluations, "
                f"{ok} reproduced."
            )
        )
    else:
        blocks += [Paragraph(text) for text in matrix_sentences(matrix)]
    return blocks
