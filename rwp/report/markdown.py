"""Render report blocks as Markdown (figures linked by paths relative to the report)."""

from __future__ import annotations

import re
from collections.abc import Sequence

from rwp.report.document import Block, Fields, Heading, Image, Paragraph, Table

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


def _block(block: Block) -> list[str]:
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
        return [f"![{alt}]({block.path})", "", f"*{caption}*"]
    if isinstance(block, Table):
        return _table(block)
    if isinstance(block, Fields):
        return [f"- **{escape(name)}**: {escape(value)}" for name, value in block.items]
    raise TypeError(f"unknown block {type(block).__name__}")


def to_markdown(blocks: Sequence[Block]) -> str:
    """The whole report as Markdown text, blocks separated by blank lines."""
    return "\n\n".join("\n".join(_block(b)) for b in blocks) + "\n"
