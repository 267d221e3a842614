"""Render report blocks as Markdown (figures linked by paths relative to the report)."""

from __future__ import annotations

import posixpath
import re
from collections.abc import Sequence

from rwp.report.document import (
    Block,
    Fields,
    Heading,
    Image,
    Links,
    Paragraph,
    Table,
    VerdictBox,
)

#: Header of the verdict box (the same in HTML).
VERDICT_HEADER = ("Published result", "Verdict as printed", "Measured cause", "What reproduces it")
VERDICT_MARKS = {"reproduced": "✓", "not reproduced": "✗", "not applicable": "–"}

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


def _table(table: Table) -> list[str]:
    lines = []
    if table.caption:
        lines += [f"*{_cell(table.caption)}*", ""]
    lines.append("| " + " | ".join(_cell(h) for h in table.header) + " |")
    lines.append("|" + "|".join("---" for _ in table.header) + "|")
    if table.groups:
        cells = [cell for label, span in table.groups for cell in [label] + [""] * (span - 1)]
        lines.append("| " + " | ".join(_cell(c) for c in cells) + " |")
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in table.rows]
    return lines


def relative(path: str, base: str) -> str:
    """``path`` (relative to the results root) as seen from the folder ``base``."""
    if path.startswith("#") or not base:
        return path
    return posixpath.relpath(path, base)


def verdict_text(verdict: str) -> str:
    """A verdict with its mark, e.g. ``✗ not reproduced``."""
    mark = VERDICT_MARKS.get(verdict)
    return f"{mark} {verdict}" if mark else verdict


def _verdict_box(box: VerdictBox) -> list[str]:
    lines = []
    lines.append("| " + " | ".join(VERDICT_HEADER) + " |")
    lines.append("|" + "|".join("---" for _ in VERDICT_HEADER) + "|")
    for label, _anchor, verdict, cause, reproduces in box.rows:
        cells = (f"**{_cell(label)}**", f"**{_cell(verdict_text(verdict))}**")
        lines.append("| " + " | ".join(cells + (_cell(cause), _cell(reproduces))) + " |")
    if box.caption:
        lines += ["", f"*{_cell(box.caption)}*"]
    return lines


def _block(block: Block, base: str = "") -> list[str]:
    if isinstance(block, Heading):
        return ["#" * block.level + " " + escape(block.text)]
    if isinstance(block, Paragraph):
        text = escape(block.text)
        if block.style == "missing":
            return [f"> **{text}**"]
        if block.style == "note":
            return [f"*{text}*"]
        return [text]
    if isinstance(block, Image):
        caption = escape(block.caption)
        alt = escape(block.alt) if block.alt else caption
        return [f"![{alt}]({relative(block.path, base)})", "", f"*{caption}*"]
    if isinstance(block, Table):
        return _table(block)
    if isinstance(block, Fields):
        return [f"- **{escape(name)}**: {escape(value)}" for name, value in block.items]
    if isinstance(block, VerdictBox):
        return _verdict_box(block)
    if isinstance(block, Links):
        links = [f"[{escape(text)}]({relative(path, base)})" for text, path in block.items]
        if block.inline:
            return [" ".join(filter(None, [escape(block.intro), " · ".join(links)]))]
        head = [escape(block.intro), ""] if block.intro else []
        return head + [f"- [{escape(text)}]({relative(path, base)})" for text, path in block.items]
    raise TypeError(f"unknown block {type(block).__name__}")


def to_markdown(blocks: Sequence[Block], base: str = "") -> str:
    """A document as Markdown text, blocks separated by blank lines; links and images are
    written relative to ``base``, the document's folder inside the results root."""
    return "\n\n".join("\n".join(_block(b, base)) for b in blocks) + "\n"
