"""The report as a list of plain blocks, rendered to Markdown and HTML by separate modules.

Every cell is already a string here (see :mod:`rwp.report.formatting`), so both renderers
print the same numbers. Links name Markdown pages (``claims.md``); the HTML renderer points
them to the HTML page written beside each (``claims.html``).
"""

from __future__ import annotations

import posixpath
import re
from dataclasses import dataclass


@dataclass(frozen=True)
class Heading:
    """A section heading; ``anchor`` is its HTML id."""

    level: int
    text: str
    anchor: str = ""


@dataclass(frozen=True)
class Paragraph:
    """Running text. ``style`` is ``text``, ``note`` (small print) or ``missing``
    (an optional input that is not available)."""

    text: str
    style: str = "text"


@dataclass(frozen=True)
class Summary:
    """The few sentences a person reads first, before the verdict box (the abstract)."""

    sentences: tuple[str, ...]
    title: str = "Abstract"


@dataclass(frozen=True)
class Code:
    """Commands or file names, shown as code (a ``<pre>`` block in HTML, a fenced block in
    Markdown); ``intro`` is a line of text before them."""

    lines: tuple[str, ...]
    intro: str = ""


@dataclass(frozen=True)
class Image:
    """A PNG figure; ``path`` is relative to the results root; ``alt`` is its short title
    (the alternative text; the caption when empty)."""

    path: str
    caption: str
    alt: str = ""


@dataclass(frozen=True)
class Table:
    """A table of formatted cells.

    Optional, for HTML unless said otherwise: ``row_classes`` colour rows, ``cell_classes``
    (one tuple per row) colour cells, ``cell_titles`` and ``header_titles`` are hover texts;
    ``groups`` are ``(label, span)`` pairs over the columns, a header row above ``header``
    in HTML and a first row in Markdown.
    """

    header: tuple[str, ...]
    rows: tuple[tuple[str, ...], ...]
    caption: str = ""
    row_classes: tuple[str, ...] = ()
    css_class: str = ""
    groups: tuple[tuple[str, int], ...] = ()
    cell_classes: tuple[tuple[str, ...], ...] = ()
    cell_titles: tuple[tuple[str, ...], ...] = ()
    header_titles: tuple[str, ...] = ()
    sortable: bool = False


@dataclass(frozen=True)
class Fields:
    """Name/value pairs shown as a compact list (title, setup, reading, ...)."""

    items: tuple[tuple[str, str], ...]


@dataclass(frozen=True)
class VerdictBox:
    """The verdict box: per published result ``(label, anchor, verdict, cause, reproduces)``;
    ``anchor`` is the id of the result's section."""

    rows: tuple[tuple[str, str, str, str, str], ...]
    caption: str = ""


@dataclass(frozen=True)
class Links:
    """A list of links to files of the results tree; ``items`` are ``(text, path)`` with
    ``path`` relative to the results root (or ``#anchor`` within the page); ``inline``: on
    one line after ``intro``, not as a list."""

    items: tuple[tuple[str, str], ...]
    intro: str = ""
    inline: bool = False


@dataclass(frozen=True)
class Collapsed:
    """Blocks shown folded under a one-line ``summary`` (HTML ``<details>``; in Markdown
    the summary is a bold line before them)."""

    summary: str
    blocks: tuple[Block, ...]


Block = (
    Heading | Paragraph | Summary | Code | Image | Table | Fields | VerdictBox | Links | Collapsed
)

#: Header of the verdict box (the same in both renderers).
VERDICT_HEADER = ("Published result", "Verdict as printed", "Measured cause", "What reproduces it")
VERDICT_MARKS = {"reproduced": "✓", "not reproduced": "✗", "not applicable": "–"}


def verdict_text(verdict: object) -> str:
    """A verdict with its mark, e.g. ``✗ not reproduced``."""
    text = "" if verdict is None else str(verdict)
    mark = VERDICT_MARKS.get(text)
    return f"{mark} {text}" if mark else text


def slug(text: str) -> str:
    """An HTML id made of ``[a-z0-9-]`` from any text."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"


def relative(path: str, base: str) -> str:
    """``path`` (relative to the results root) as seen from the folder ``base``."""
    if path.startswith("#") or not base:
        return path
    return posixpath.relpath(path, base)
