"""The report as a list of plain blocks, rendered to Markdown and HTML by separate modules.

Every cell is already a string here (see :mod:`rwp.report.formatting`), so both renderers
print the same numbers.
"""

from __future__ import annotations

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


Block = Heading | Paragraph | Image | Table | Fields | VerdictBox | Links


def slug(text: str) -> str:
    """An HTML id made of ``[a-z0-9-]`` from any text."""
    return re.sub(r"[^a-z0-9]+", "-", text.lower()).strip("-") or "section"
