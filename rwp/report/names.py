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
    (re.compile(r"\bu_k\b"), "uₖ"),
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


#: A number in e-notation (``30e6``, ``1e-12``), shown as people write it.
E_NOTATION = re.compile(r"(?<![\w.])(\d+(?:\.\d+)?)e([-+]?\d+)\b")
_SUPERSCRIPT = str.maketrans("-0123456789", "⁻⁰¹²³⁴⁵⁶⁷⁸⁹")


def _people_number(match: re.Match[str]) -> str:
    """``30e6`` → ``3 × 10⁷``, ``12e3`` → ``12,000``, ``1e-12`` → ``10⁻¹²``."""
    value = float(match.group(0))
    if 1e-3 <= value < 1e6:
        return f"{value:,.6g}"
    exponent = int(f"{value:e}".split("e")[1])
    mantissa = f"{value / 10**exponent:.3g}"
    power = "10" + str(exponent).translate(_SUPERSCRIPT)
    return power if mantissa == "1" else f"{mantissa} × {power}"


def typeset(text: str) -> str:
    """``|u| <= 85`` → ``|u| ≤ 85``, ``7.6 deg`` → ``7.6°``, ``x1(0)`` → ``x₁(0)``,
    ``30e6`` → ``3 × 10⁷``."""
    for pattern, symbol in SYMBOLS:
        text = pattern.sub(symbol, text)
    return E_NOTATION.sub(_people_number, text)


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
    return f"{text}: {case_title(case)}" if case else text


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
        return case_title(case)
    return typeset(title.split(":")[0]) if title else base


#: Words of an analysis case's name (``printed_unsat_qsym``), as people read them.
CASE_WORDS = {
    "printed": "printed",
    "stabilised": "inside the limit",
    "reconstructed": "reconstructed",
    "unsat": "unsaturated",
    "qsym": "symmetric Q",
}
_CASE_Q21 = re.compile(r"^q(\d+(?:\.\d+)?e\d+)$")


def case_title(case: str) -> str:
    """An analysis case by its words: ``printed_unsat_qsym`` → ``printed start,
    unsaturated, symmetric Q``; ``q30e6`` → ``q21 = 3 × 10⁷``; other words as they are."""
    words = []
    for part in case.split("_"):
        q21 = _CASE_Q21.match(part)
        words.append(typeset(f"q21 = {q21.group(1)}") if q21 else CASE_WORDS.get(part, part))
    return ", ".join(words)


#: Files a caption names, in words; other file names and paths are left out.
FILE_WORDS = (
    (re.compile(r"\bclaims\.csv\b"), "the claims table"),
    (
        re.compile(r"\b(?:each setup's |the experiments' |the run's )?metrics\.csv\b"),
        "the runs' metrics",
    ),
    (re.compile(r"\bexperiments/claims\.yaml\b"), "the claims"),
)
_PATH = re.compile(
    r"(?:\bresults/|\bexperiments/)?\b[\w.\-]+(?:/[\w.\-*<>]+)*\.(?:ya?ml|csv|json|md|png)\b"
)
_FOLDER = re.compile(r"\bresults/[\w/]*")
_SNAKE = re.compile(r"\b[a-z][a-z0-9]*(?:_[a-z0-9]+)+\b")
_DROPPED_SENTENCE = re.compile(r"^(Rebuild|Specs?|Spec file)\b")
_EMPTY = (
    (re.compile(r"\(\s*[;,]?\s*"), "("),
    (re.compile(r"\s*[;,]\s*\)"), ")"),
    (re.compile(r"\s+\)"), ")"),
    (re.compile(r"\s*\(\s*\)"), ""),
    (re.compile(r"\s+([,;.])"), r"\1"),
    (re.compile(r"\s{2,}"), " "),
)


def for_people(text: str) -> str:
    """A caption or sentence without the names of files, specs, commands and columns:
    the sentences that only name specs or rebuild commands (``Rebuild: rwp run ...``)
    are left out, the claims and metrics files said in words, other file names and
    snake_case names dropped (they stay in the files, the linked pages and the
    Reproducibility section); numbers in e-notation as people write them; the remark
    "found after the fact" left to the terms, which define *reconstructed* once."""
    text = REMARK.sub("", typeset(text))  # the terms say once what reconstructed means
    sentences = re.split(r"(?<=[.])\s+(?=[A-Z(])", text.strip())
    out = " ".join(s for s in sentences if not _DROPPED_SENTENCE.match(s))
    for pattern, words in FILE_WORDS:
        out = pattern.sub(words, out)
    for pattern in (_PATH, _FOLDER, _SNAKE):
        out = pattern.sub("", out)
    for pattern, repl in _EMPTY:
        out = pattern.sub(repl, out)
    return out.strip()
