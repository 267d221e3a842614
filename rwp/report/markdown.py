"""Render report blocks as Markdown (figures linked by paths relative to the report)."""

from __future__ import annotations

from collections.abc import Sequence

from rwp.report.document import Block, Fields, Heading, Image, Paragraph, Table


def _cell(text: str) -> str:
    return " ".join(text.replace("|", "\\|").split())


def _table(table: Table) -> list[str]:
    lines = []
    if table.caption:
        lines += [f"*{_cell(table.caption)}*", ""]
    lines.append("| " + " | ".join(_cell(h) for h in table.header) + " |")
    lines.append("|" + "|".join("---" for _ in table.header) + "|")
    lines += ["| " + " | ".join(_cell(c) for c in row) + " |" for row in table.rows]
    return lines


def _block(block: Block) -> list[str]:
    if isinstance(block, Heading):
        return ["#" * block.level + " " + block.text]
    if isinstance(block, Paragraph):
        if block.style == "missing":
            return [f"> **{block.text}**"]
        if block.style == "note":
            return [f"*{block.text}*"]
        return [block.text]
    if isinstance(block, Image):
        alt = _cell(block.caption).replace("[", "(").replace("]", ")")
        return [f"![{alt}]({block.path})", "", f"*{_cell(block.caption)}*"]
    if isinstance(block, Table):
        return _table(block)
    if isinstance(block, Fields):
        return [f"- **{name}**: {_cell(value)}" for name, value in block.items]
    raise TypeError(f"unknown block {type(block).__name__}")


def to_markdown(blocks: Sequence[Block]) -> str:
    """The whole report as Markdown text, blocks separated by blank lines."""
    return "\n\n".join("\n".join(_block(b)) for b in blocks) + "\n"
