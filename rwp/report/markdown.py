"""Render report blocks as Markdown (figures linked by paths relative to the report)."""

from __future__ import annotations

import re
from collections.abc import Callable, Sequence
from typing import Any

from rwp.report import document as doc

_SPECIAL = re.compile(r"([\\`*\[\]<>])")
_EDGE_UNDERSCORE = re.compile(r"(?<![A-Za-z0-9])_|_(?![A-Za-z0-9])")
_LINE_START = re.compile(r"^(#|[-+] )")
_ORDERED_START = re.compile(r"^(\d+)([.)] )")


def escape(text: str) -> str:
    """Text from the result files as literal Markdown: one line, no markup.

    Backslashes, backticks, asterisks, brackets and angle brackets are escaped, and
    underscores where they could start or end emphasis (not inside words such as
    ``fig2_as_printed``); a leading ``#``, list marker or number is escaped too.
    """
    text = " ".join(str(text).split())
    text = _EDGE_UNDERSCORE.sub(r"\\_", _SPECIAL.sub(r"\\\1", text))
    text = _LINE_START.sub(r"\\\1", text)
    return _ORDERED_START.sub(r"\1\\\2", text)


def _cell(text: str) -> str:
    return escape(text).replace("|", "\\|")


def _row(cells: Sequence[str]) -> str:
    return "| " + " | ".join(cells) + " |"


def _table(table: doc.Table, base: str) -> list[str]:
    lines = [f"*{_cell(table.caption)}*", ""] if table.caption else []
    lines.append(_row([_cell(h) for h in table.header]))
    lines.append("|" + "|".join("---" for _ in table.header) + "|")
    if table.groups:
        lines.append(_row([_cell(c) for g, span in table.groups for c in [g] + [""] * (span - 1)]))
    return lines + [_row([_cell(c) for c in row]) for row in table.rows]


def _verdict_box(box: doc.VerdictBox, base: str) -> list[str]:
    lines = [
        _row(list(doc.VERDICT_HEADER)),
        "|" + "|".join("---" for _ in doc.VERDICT_HEADER) + "|",
    ]
    for label, _anchor, verdict, cause, reproduces in box.rows:
        cells = [f"**{_cell(label)}**", f"**{_cell(doc.verdict_text(verdict))}**"]
        lines.append(_row(cells + [_cell(cause), _cell(reproduces)]))
    return lines + (["", f"*{_cell(box.caption)}*"] if box.caption else [])


def _paragraph(block: doc.Paragraph, base: str) -> list[str]:
    text = escape(block.text)
    return [{"missing": f"> **{text}**", "note": f"*{text}*"}.get(block.style, text)]


def _image(block: doc.Image, base: str) -> list[str]:
    alt = escape(block.alt or block.caption)
    return [f"![{alt}]({doc.relative(block.path, base)})", "", f"*{escape(block.caption)}*"]


def _links(block: doc.Links, base: str) -> list[str]:
    links = [f"[{escape(text)}]({doc.relative(path, base)})" for text, path in block.items]
    if block.inline:
        return [" ".join(filter(None, [escape(block.intro), " · ".join(links)]))]
    return ([escape(block.intro), ""] if block.intro else []) + [f"- {link}" for link in links]


def _collapsed(block: doc.Collapsed, base: str) -> list[str]:
    return [f"**{escape(block.summary)}**", "", to_markdown(block.blocks, base).rstrip()]


#: One renderer per block type.
RENDERERS: dict[type, Callable[[Any, str], list[str]]] = {
    doc.Heading: lambda b, base: ["#" * b.level + " " + escape(b.text)],
    doc.Paragraph: _paragraph,
    doc.Summary: lambda b, base: [
        (f"**{escape(b.title)}.** " if b.title else "") + escape(" ".join(b.sentences))
    ],
    doc.Code: lambda b, base: (
        ([escape(b.intro), ""] if b.intro else []) + ["```sh", *b.lines, "```"]
    ),
    doc.Image: _image,
    doc.Table: _table,
    doc.Fields: lambda b, base: [f"- **{escape(k)}**: {escape(v)}" for k, v in b.items],
    doc.VerdictBox: _verdict_box,
    doc.Links: _links,
    doc.Collapsed: _collapsed,
}


def _block(block: doc.Block, base: str = "") -> list[str]:
    render = RENDERERS.get(type(block))
    if render is None:
        raise TypeError(f"unknown block {type(block).__name__}")
    return render(block, base)


def to_markdown(blocks: Sequence[doc.Block], base: str = "") -> str:
    """A document as Markdown text, blocks separated by blank lines; links and images are
    written relative to ``base``, the document's folder inside the results root."""
    return "\n\n".join("\n".join(_block(b, base)) for b in blocks) + "\n"
