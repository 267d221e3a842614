"""Render report blocks as one self-contained HTML page.

Figures are embedded as base64 PNG data URIs and the style sheet is inline, so the page
loads no external resource and opens offline. Links go to anchors in the page or to files of
the results tree next to it (the full tables). The verdict box comes first, then the key
figure, then the contents; at phone width the box stacks and wide tables scroll in their box.
"""

from __future__ import annotations

import base64
from collections.abc import Mapping, Sequence
from html import escape
from typing import Any

from rwp.report.document import (
    Block,
    Fields,
    Heading,
    Image,
    Links,
    Paragraph,
    Table,
    VerdictBox,
    slug,
)
from rwp.report.markdown import VERDICT_HEADER, verdict_text

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1em auto;
       max-width: 1280px; padding: 0 1em; color: #1b1b1b; line-height: 1.45; }
h1 { font-size: 1.45em; margin: 0.4em 0 0.2em; }
p.note:first-of-type { margin-top: 0.2em; } h2 { border-bottom: 1px solid #ccc; margin-top: 2em; }
h3 { margin-top: 1.6em; }
nav ul { columns: 2; }
.note { color: #555; font-size: 0.92em; }
.missing { background: #fff4e0; border-left: 4px solid #e0a030; padding: 0.4em 0.8em; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figcaption { font-size: 0.9em; color: #333; margin-top: 0.3em; }
.table-wrap { overflow-x: auto; margin: 0.8em 0 1.2em; }
table { border-collapse: collapse; font-size: 0.86em; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top; }
th { background: #f0f0f0; }
caption { caption-side: top; text-align: left; font-style: italic; padding-bottom: 0.3em; }
tr.verdict-reproduced td { background: #e3f5e1; }
tr.verdict-not-reproduced td { background: #fbe3e1; }
tr.verdict-not-applicable td { background: #eeeeee; }
td.verdict-reproduced { background: #bfe6b9; color: #14501a; }
td.verdict-not-reproduced { background: #f6c4bf; color: #7a1710; }
td.verdict-not-applicable { background: #e2e2e2; color: #555; }
table.claims-matrix td + td + td { text-align: center; font-weight: 600; min-width: 1.4em; }
table.claims-matrix tr.columns th + th + th { writing-mode: vertical-rl;
  transform: rotate(180deg); white-space: nowrap; font-weight: 500; }
table.claims-matrix tr.groups th { text-align: center; }
table.claims-matrix { font-size: 0.8em; }
table.claims-matrix td:nth-child(2) { min-width: 16em; max-width: 24em; }
.verdict-box { border: 2px solid #444; border-radius: 6px; padding: 0.4em 0.8em;
  margin: 0.6em 0 1em; background: #fafafa; }
.verdict-box .vcaption { margin: 0.2em 0 0.4em; font-size: 0.85em; color: #555; }
.vline { display: grid; grid-template-columns: 13em 8.5em 1fr 1fr; gap: 0.2em 0.8em;
  border-top: 1px solid #ddd; padding: 0.3em 0; font-size: 0.88em; }
.vline.vhead { font-weight: 600; border-top: none; color: #333; }
.vline .vword { font-weight: 700; }
.vline.verdict-not-reproduced .vword { color: #9a1d12; }
.vline.verdict-reproduced .vword { color: #1d6b24; }
.vline.verdict-not-applicable .vword { color: #555; }
ul.links { columns: 2; font-size: 0.92em; }
@media (max-width: 760px) {
  body { margin: 0.5em auto; padding: 0 0.6em; }
  h1 { font-size: 1.2em; margin: 0.3em 0; }
  .vline { grid-template-columns: 1fr auto; font-size: 0.85em; }
  .vline .vcause, .vline .vrepro { grid-column: 1 / -1; }
  .vline .vcause::before { content: "Cause: "; font-weight: 600; }
  .vline .vrepro::before { content: "Reproduced by: "; font-weight: 600; }
  .vline.vhead { display: none; }
  nav ul, ul.links { columns: 1; }
}
dl.fields { display: grid; grid-template-columns: max-content auto; gap: 0.1em 1em; }
dl.fields dt { font-weight: 600; } dl.fields dd { margin: 0; }
"""


def _attrs(cls: str = "", title: str = "", span: int = 1) -> str:
    out = f' class="{escape(cls)}"' if cls else ""
    out += f' title="{escape(title)}"' if title else ""
    return out + (f' colspan="{span}"' if span > 1 else "")


def _at(values: Sequence, i: int, default: Any = "") -> Any:
    return values[i] if i < len(values) else default


def _table(table: Table) -> str:
    cls = f' class="{escape(table.css_class)}"' if table.css_class else ""
    parts = [f'<div class="table-wrap"><table{cls}>']
    if table.caption:
        parts.append(f"<caption>{escape(table.caption)}</caption>")
    parts.append("<thead>")
    if table.groups:
        parts.append(
            '<tr class="groups">'
            + "".join(f"<th{_attrs(span=n)}>{escape(g)}</th>" for g, n in table.groups)
            + "</tr>"
        )
    header_class = ' class="columns"' if table.groups else ""
    parts.append(
        f"<tr{header_class}>"
        + "".join(
            f"<th{_attrs(title=_at(table.header_titles, j))}>{escape(h)}</th>"
            for j, h in enumerate(table.header)
        )
    )
    parts.append("</tr></thead><tbody>")
    for i, row in enumerate(table.rows):
        attr = _attrs(_at(table.row_classes, i))
        classes, titles = _at(table.cell_classes, i, ()), _at(table.cell_titles, i, ())
        cells = "".join(
            f"<td{_attrs(_at(classes, j), _at(titles, j))}>{escape(c)}</td>"
            for j, c in enumerate(row)
        )
        parts.append(f"<tr{attr}>{cells}</tr>")
    parts.append("</tbody></table></div>")
    return "\n".join(parts)


def _verdict_box(box: VerdictBox) -> str:
    head = "".join(f"<div>{escape(h)}</div>" for h in VERDICT_HEADER)
    parts = ['<section class="verdict-box" id="verdict">']
    parts.append(f'<div class="vline vhead">{head}</div>')
    for label, anchor, verdict, cause, reproduces in box.rows:
        link = f'<a href="#{escape(anchor)}">{escape(label)}</a>' if anchor else escape(label)
        parts.append(
            f'<div class="vline verdict-{slug(verdict)}"><div class="vlabel"><b>{link}</b></div>'
            f'<div class="vword">{escape(verdict_text(verdict))}</div>'
            f'<div class="vcause">{escape(cause)}</div>'
            f'<div class="vrepro">{escape(reproduces)}</div></div>'
        )
    if box.caption:
        parts.append(f'<p class="vcaption">{escape(box.caption)}</p>')
    parts.append("</section>")
    return "\n".join(parts)


def _block(block: Block, images: Mapping[str, bytes]) -> str:
    if isinstance(block, Heading):
        anchor = f' id="{escape(block.anchor)}"' if block.anchor else ""
        return f"<h{block.level}{anchor}>{escape(block.text)}</h{block.level}>"
    if isinstance(block, Paragraph):
        cls = "" if block.style == "text" else f' class="{escape(block.style)}"'
        return f"<p{cls}>{escape(block.text)}</p>"
    if isinstance(block, Image):
        data = base64.b64encode(images[block.path]).decode("ascii")
        alt = block.alt or block.caption
        return (
            f'<figure><img src="data:image/png;base64,{data}" alt="{escape(alt)}">'
            f"<figcaption>{escape(block.caption)}</figcaption></figure>"
        )
    if isinstance(block, Table):
        return _table(block)
    if isinstance(block, VerdictBox):
        return _verdict_box(block)
    if isinstance(block, Links):
        if block.inline:
            links = " · ".join(
                f'<a href="{escape(path)}">{escape(text)}</a>' for text, path in block.items
            )
            return f'<p class="note">{escape(block.intro)} {links}</p>'
        intro = f"<p>{escape(block.intro)}</p>" if block.intro else ""
        items = "".join(
            f'<li><a href="{escape(path)}">{escape(text)}</a></li>' for text, path in block.items
        )
        return f'{intro}<ul class="links">{items}</ul>'
    if isinstance(block, Fields):
        items = "".join(
            f"<dt>{escape(name)}</dt><dd>{escape(value)}</dd>" for name, value in block.items
        )
        return f'<dl class="fields">{items}</dl>'
    raise TypeError(f"unknown block {type(block).__name__}")


def _contents(blocks: Sequence[Block]) -> str:
    items = [
        f'<li><a href="#{escape(b.anchor)}">{escape(b.text)}</a></li>'
        for b in blocks
        if isinstance(b, Heading) and b.level == 2 and b.anchor
    ]
    return f"<nav><h2>Contents</h2><ul>{''.join(items)}</ul></nav>" if items else ""


def _nav_position(blocks: Sequence[Block]) -> int:
    """Index of the block the contents go before: the first section heading after the
    verdict box and the figure under it (after the title when there is no box)."""
    start = next((i for i, b in enumerate(blocks) if isinstance(b, VerdictBox)), 0)
    for i in range(start, len(blocks)):
        if isinstance(blocks[i], Heading) and blocks[i].level == 2:
            return i
    return len(blocks)


def to_html(blocks: Sequence[Block], images: Mapping[str, bytes], title: str) -> str:
    """The whole report as one HTML page; ``images`` maps each Image path to PNG bytes."""
    body = [_block(block, images) for block in blocks]
    at = _nav_position(blocks)
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body[:at])
        + "\n"
        + _contents(blocks)
        + "\n"
        + "\n".join(body[at:])
        + "\n</body>\n</html>\n"
    )
