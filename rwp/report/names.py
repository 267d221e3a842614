"""Names for people: experiments (setups) and claims by their titles and statements.

The stems (``fig2_bound85``) and claim ids (``ineq12_holds_near_origin``) stay in the files
and as hover texts or link targets; the page shows what they mean.
"""

from __future__ import annotations

import re
from collections.abc import Mapping

#: Plain-text spellings of the paper's symbols and their typeset forms.
SYMBOLS = (
    (re.compile(r"<="), "≤"),
    (re.compile(r">="), "≥"),
    (re.compile(r"!="), "≠"),
    (re.compile(r"(?<=\d) ?deg\b"), "°"),
    (re.compile(r"\bx1\(0\)"), "x₁(0)"),
    (re.compile(r"\bx2\(0\)"), "x₂(0)"),
    (re.compile(r"\bx0\b"), "x₀"),
    (re.compile(r"\bx\^T\b"), "xᵀ"),
    (re.compile(r"\b1/2 "), "½ "),
)
#: A simulation's title starts with its figure ("Fig. 2, reading: ..."); within a figure's
#: table the rest names the setup.
FIGURE_PREFIX = re.compile(r"^(Fig\. \d|Appendix \d),?\s*(reading:\s*)?")
#: Parenthesised remarks a column heading leaves to its hover text.
REMARK = re.compile(r"\s*\((found after the fact[^)]*)\)")


def names_figure(title: str) -> bool:
    """Whether a title starts with its figure (``Fig. 2, reading: ...``)."""
    return FIGURE_PREFIX.match(title) is not None


def typeset(text: str) -> str:
    """``|u| <= 85`` → ``|u| ≤ 85``, ``7.6 deg`` → ``7.6°``, ``x1(0)`` → ``x₁(0)``."""
    for pattern, symbol in SYMBOLS:
        text = pattern.sub(symbol, text)
    return text


def setup_title(title: str) -> str:
    """A setup's short title inside its figure's table: ``Fig. 2, reading: |u| <= 85`` →
    ``|u| ≤ 85``; ``Fig. 2 as printed`` → ``as printed``; the "found after the fact" remark
    dropped (the glossary explains *reconstructed*)."""
    short = REMARK.sub("", FIGURE_PREFIX.sub("", title.strip())).strip(" ,:")
    return typeset(short or title)


def experiment_title(name: str, titles: Mapping[str, str], short: bool = True) -> str:
    """The title of experiment ``name`` (``name:case`` for a case of an analysis), short
    (:func:`setup_title`) or whole (typeset); the stem where no title is known."""
    base, _, case = name.partition(":")
    title = titles.get(base)
    if title is None:
        return name
    text = setup_title(title) if short else typeset(title)
    return f"{text}: {case.replace('_', ' ')}" if case else text


def claim_title(claim_id: str, statements: Mapping[str, str] | None) -> str:
    """A claim as people read it: its statement (typeset), or the id where none is known."""
    statement = (statements or {}).get(claim_id, "")
    return typeset(statement) if statement else claim_id


def column_title(name: str, titles: Mapping[str, str]) -> str:
    """A narrow column heading for experiment ``name``: its figure and short title
    (``Fig. 2 · |u| ≤ 85``) for a simulation of a figure, a case of an analysis by its
    name (``theory: unsaturated``), else the title (the name where none is known)."""
    base, _, case = name.partition(":")
    title = titles.get(base, "")
    figure = FIGURE_PREFIX.match(title)
    if figure is not None:
        return f"{figure.group(1)} · {setup_title(title)}"
    if case:
        return f"{base}: {case.replace('_', ' ')}"
    return typeset(title) if title else base
