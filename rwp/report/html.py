"""Render report blocks as one self-contained HTML page.

In the report itself the figures are embedded as base64 PNG data URIs (each linked to its
full-size file, which a click opens) and the style sheet and the small table script are
inline, so the page loads no external resource and opens offline. Other pages (the claims,
provenance and experiment pages) link their figures by relative paths. Links to a Markdown
page of the report go to its HTML twin written beside it (``claims.md`` → ``claims.html``).
At 1400 px every table fits the width; at phone width the box stacks and a wide table
scrolls inside its box, never the page.
"""

from __future__ import annotations

import base64
from collections.abc import Callable, Mapping, Sequence
from html import escape
from typing import Any

from rwp.report import document as doc

#: The report's Markdown page and its HTML twin.
PAGE_NAMES = {"REPORT.md": "report.html"}

CSS = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 1em auto;
       max-width: 1280px; padding: 0 1em; color: #1b1b1b; line-height: 1.45; }
h1 { font-size: 1.45em; margin: 0.4em 0 0.2em; }
h2 { border-bottom: 1px solid #ccc; margin-top: 2em; } h3 { margin-top: 1.6em; }
nav ul { columns: 2; }
.note { color: #555; font-size: 0.92em; }
.summary { font-size: 1.05em; background: #f4f7fb; border-left: 4px solid #3b6ea8;
  padding: 0.5em 0.9em; margin: 0.6em 0; }
.summary p { margin: 0.25em 0; }
.summary .abstract-title { font-weight: 700; margin: 0.1em 0; font-size: 0.9em;
  text-transform: uppercase; letter-spacing: 0.05em; color: #3b6ea8; }
pre.code { background: #f6f6f6; border: 1px solid #ddd; padding: 0.5em 0.8em;
  overflow-x: auto; font-size: 0.85em; }
table.cards { table-layout: auto; width: 100%; }
table.deviations { table-layout: fixed; }
table.deviations th:nth-child(1) { width: 10em; } table.deviations th:nth-child(2) { width: 16%; }
table.deviations th:nth-child(4) { width: 14%; }
.missing { background: #fff4e0; border-left: 4px solid #e0a030; padding: 0.4em 0.8em; }
figure { margin: 1.2em 0; } figure img { max-width: 100%; height: auto; border: 1px solid #ddd; }
figure a { display: block; }
figcaption { font-size: 0.9em; color: #333; margin-top: 0.3em; }
.table-wrap { overflow-x: auto; margin: 0.8em 0 1.2em; }
table { border-collapse: collapse; font-size: 0.86em; max-width: 100%; }
th, td { border: 1px solid #ccc; padding: 0.25em 0.5em; text-align: left; vertical-align: top;
  overflow-wrap: anywhere; }
th { background: #f0f0f0; }
caption { caption-side: top; text-align: left; font-style: italic; padding-bottom: 0.3em; }
tr.verdict-reproduced td { background: #e3f5e1; }
tr.verdict-not-reproduced td { background: #fbe3e1; }
tr.verdict-not-applicable td { background: #eeeeee; }
td.verdict-reproduced { background: #bfe6b9; color: #14501a; }
td.verdict-not-reproduced { background: #f6c4bf; color: #7a1710; }
td.verdict-not-applicable { background: #e2e2e2; color: #555; }
table.result { table-layout: fixed; width: 100%; }
table.result td:first-child, table.result th:first-child { width: 28%; }
table.result td:nth-child(2), table.result th:nth-child(2) { width: 9%; }
table.claims-matrix td + td { text-align: center; font-weight: 600; }
table.claims-matrix tr.columns th + th { writing-mode: vertical-rl;
  transform: rotate(180deg); font-weight: 500; max-height: 16em; }
table.claims-matrix tr.groups th { text-align: center; }
table.claims-matrix { font-size: 0.72em; }
table.claims-matrix td:first-child { min-width: 18em; max-width: 26em; }
table.claims, table.claims-of-experiment { table-layout: fixed; width: 100%; font-size: 0.8em; }
table.claims td, table.claims-of-experiment td { line-height: 1.3; }
table.claims th:first-child, table.claims-of-experiment th:first-child { width: 22%; }
table.claims th:nth-child(2), table.claims-of-experiment th:nth-child(2) { width: 12%; }
table.claims th:nth-child(5), table.claims-of-experiment th:nth-child(5) { width: 9%; }
table.claims th:last-child, table.claims-of-experiment th:last-child { width: 28%; }
table.sortable th { cursor: pointer; }
input.filter { margin: 0.3em 0; padding: 0.2em 0.4em; width: 22em; max-width: 100%; }
.verdict-box { border: 2px solid #444; border-radius: 6px; padding: 0.4em 0.8em;
  margin: 0.6em 0 1em; background: #fafafa; }
.verdict-box .vcaption { margin: 0.2em 0 0.4em; font-size: 0.85em; color: #555; }
.vline { display: grid; grid-template-columns: 12em 8em 1fr 1fr; gap: 0.2em 0.8em;
  border-top: 1px solid #ddd; padding: 0.3em 0; font-size: 0.86em; }
.vline.vhead { font-weight: 600; border-top: none; color: #333; }
.vline .vword { font-weight: 700; }
.vline.verdict-not-reproduced .vword { color: #9a1d12; }
.vline.verdict-reproduced .vword { color: #1d6b24; }
.vline.verdict-not-applicable .vword { color: #555; }
ul.links { columns: 2; font-size: 0.92em; }
details > summary { cursor: pointer; font-weight: 600; margin: 0.6em 0; }
dl.fields { display: grid; grid-template-columns: max-content auto; gap: 0.1em 1em; }
dl.fields dt { font-weight: 600; } dl.fields dd { margin: 0; }
@media (max-width: 760px) {
  body { margin: 0.5em auto; padding: 0 0.6em; }
  h1 { font-size: 1.2em; margin: 0.3em 0; }
  .summary { font-size: 0.95em; padding: 0.4em 0.6em; }
  .vline { grid-template-columns: 1fr auto; font-size: 0.85em; }
  .vline .vcause, .vline .vrepro { grid-column: 1 / -1; }
  .vline .vcause::before { content: "Cause: "; font-weight: 600; }
  .vline .vrepro::before { content: "Reproduced by: "; font-weight: 600; }
  .vline.vhead { display: none; }
  nav ul, ul.links { columns: 1; }
  dl.fields { grid-template-columns: 1fr; }
  /* A table reads as one card per row: each cell under its column's heading, so no text
     column is narrower than its words; only the claims matrix scrolls, in its box. */
  table:not(.claims-matrix), table:not(.claims-matrix) > tbody,
  table:not(.claims-matrix) > tbody > tr { display: block; width: auto !important; }
  table:not(.claims-matrix) > caption { display: block; }
  table:not(.claims-matrix) > thead { display: none; }
  table:not(.claims-matrix) > tbody > tr { border: 1px solid #bbb; border-radius: 4px;
    margin: 0.5em 0; }
  table:not(.claims-matrix) > tbody > tr > td { display: grid; width: auto !important;
    grid-template-columns: minmax(6.5em, 38%) minmax(0, 1fr); gap: 0 0.6em; border: none;
    border-top: 1px solid #e4e4e4; overflow-wrap: break-word; }
  table:not(.claims-matrix) > tbody > tr > td::before { content: attr(data-label);
    font-weight: 600; color: #444; }
  table:not(.claims-matrix) > tbody > tr > td:first-child { display: block;
    font-weight: 600; border-top: none; }
  table:not(.claims-matrix) > tbody > tr > td:first-child::before { content: none; }
  table:not(.claims-matrix) > tbody > tr > td:empty { display: none; }
  table.claims-matrix { display: block; }
  .table-wrap:has(table.claims-matrix) { border: 1px dashed #999; }
}
@page { size: A4; margin: 14mm 12mm; }
@media print {
  body { max-width: none; margin: 0; padding: 0; font-size: 9.5pt; color: #000; }
  nav, input.filter { display: none; }
  a { color: inherit; text-decoration: none; }
  h2, h3, h4, caption, .abstract-title { break-after: avoid; page-break-after: avoid; }
  figure, figure img, tr, .vline, pre, .summary, dl.fields { break-inside: avoid;
    page-break-inside: avoid; }
  thead { display: table-header-group; }
  .table-wrap { overflow: visible; }
  table { font-size: 7.5pt; }
  figure img { max-height: 22cm; object-fit: contain; }
}
"""

#: Sorting (click a heading) and filtering (type in the box) of the tables marked sortable;
#: plain DOM calls, inline, so the page needs no network.
SCRIPT = """
document.querySelectorAll("table.sortable").forEach((table) => {
  const body = table.tBodies[0];
  const input = document.createElement("input");
  input.className = "filter"; input.type = "search";
  input.placeholder = "Filter rows (claim, setup, verdict, reason)";
  table.parentElement.before(input);
  input.addEventListener("input", () => {
    const words = input.value.toLowerCase().split(/\\s+/).filter(Boolean);
    for (const row of body.rows) {
      const text = row.textContent.toLowerCase() + " " +
        Array.from(row.cells).map((c) => c.title.toLowerCase()).join(" ");
      row.hidden = !words.every((w) => text.includes(w));
    }
  });
  table.tHead.querySelectorAll("tr:last-child th").forEach((th, col) => {
    th.title = (th.title ? th.title + " · " : "") + "click to sort";
    th.addEventListener("click", () => {
      const up = th.dataset.sort !== "up";
      th.dataset.sort = up ? "up" : "down";
      const key = (row) => row.cells[col].textContent.trim();
      const rows = Array.from(body.rows).sort((a, b) =>
        key(a).localeCompare(key(b), undefined, { numeric: true }) * (up ? 1 : -1));
      rows.forEach((row) => body.appendChild(row));
    });
  });
});
"""


def page_link(path: str) -> str:
    """The target of a link in HTML: a Markdown page of the report goes to its HTML twin."""
    head, hash_, anchor = path.partition("#")
    name = head.rsplit("/", 1)[-1]
    if name in PAGE_NAMES:
        head = head[: len(head) - len(name)] + PAGE_NAMES[name]
    elif head.endswith(".md"):
        head = head[:-3] + ".html"
    return head + hash_ + anchor


def _attrs(cls: str = "", title: str = "", span: int = 1) -> str:
    out = f' class="{escape(cls)}"' if cls else ""
    out += f' title="{escape(title)}"' if title else ""
    return out + (f' colspan="{span}"' if span > 1 else "")


def _at(values: Sequence[Any], i: int, default: Any = "") -> Any:
    return values[i] if i < len(values) else default


class _Page:
    """What the blocks of one page are rendered with: the embedded images and the page's
    folder inside the results root."""

    def __init__(self, images: Mapping[str, bytes], base: str) -> None:
        self.images, self.base = images, base

    def href(self, path: str) -> str:
        return escape(page_link(doc.relative(path, self.base)))


def _label(table: doc.Table, j: int) -> str:
    """A cell's column heading, shown beside it where a narrow screen stacks the table's
    rows as cards (not in the claims matrix, which scrolls in its box instead)."""
    if "claims-matrix" in table.css_class:
        return ""
    return f' data-label="{escape(_at(table.header, j))}"'


def _table(table: doc.Table, page: _Page) -> str:
    classes = " ".join(c for c in (table.css_class, "sortable" if table.sortable else "") if c)
    parts = [f'<div class="table-wrap"><table{_attrs(classes)}>']
    if table.caption:
        parts.append(f"<caption>{escape(table.caption)}</caption>")
    parts.append("<thead>")
    if table.groups:
        cells = "".join(f"<th{_attrs(span=n)}>{escape(g)}</th>" for g, n in table.groups)
        parts.append(f'<tr class="groups">{cells}</tr>')
    heads = "".join(
        f"<th{_attrs(title=_at(table.header_titles, j))}>{escape(h)}</th>"
        for j, h in enumerate(table.header)
    )
    row_class = _attrs("columns" if table.groups else "")
    parts.append(f"<tr{row_class}>{heads}</tr></thead><tbody>")
    for i, row in enumerate(table.rows):
        classes_, titles = _at(table.cell_classes, i, ()), _at(table.cell_titles, i, ())
        cells = "".join(
            f"<td{_attrs(_at(classes_, j), _at(titles, j))}{_label(table, j)}>{escape(c)}</td>"
            for j, c in enumerate(row)
        )
        parts.append(f"<tr{_attrs(_at(table.row_classes, i))}>{cells}</tr>")
    parts.append("</tbody></table></div>")
    return "\n".join(parts)


def _verdict_box(box: doc.VerdictBox, page: _Page) -> str:
    head = "".join(f"<div>{escape(h)}</div>" for h in doc.VERDICT_HEADER)
    parts = ['<section class="verdict-box" id="verdict">', f'<div class="vline vhead">{head}</div>']
    for label, anchor, verdict, cause, reproduces in box.rows:
        link = f'<a href="#{escape(anchor)}">{escape(label)}</a>' if anchor else escape(label)
        parts.append(
            f'<div class="vline verdict-{doc.slug(verdict)}">'
            f'<div class="vlabel"><b>{link}</b></div>'
            f'<div class="vword">{escape(doc.verdict_text(verdict))}</div>'
            f'<div class="vcause">{escape(cause)}</div>'
            f'<div class="vrepro">{escape(reproduces)}</div></div>'
        )
    if box.caption:
        parts.append(f'<p class="vcaption">{escape(box.caption)}</p>')
    return "\n".join(parts + ["</section>"])


def _image(block: doc.Image, page: _Page) -> str:
    """A figure; a click opens its full-size file (embedded here where the page has it)."""
    data = page.images.get(block.path)
    src = (
        f"data:image/png;base64,{base64.b64encode(data).decode('ascii')}"
        if data is not None
        else page.href(block.path)
    )
    alt = escape(block.alt or block.caption)
    return (
        f'<figure><a href="{page.href(block.path)}" title="full size">'
        f'<img src="{src}" alt="{alt}"></a>'
        f"<figcaption>{escape(block.caption)}</figcaption></figure>"
    )


def _links(block: doc.Links, page: _Page) -> str:
    links = [f'<a href="{page.href(p)}">{escape(t)}</a>' for t, p in block.items]
    if block.inline:
        return f'<p class="note">{escape(block.intro)} {" · ".join(links)}</p>'
    intro = f"<p>{escape(block.intro)}</p>" if block.intro else ""
    return f'{intro}<ul class="links">{"".join(f"<li>{a}</li>" for a in links)}</ul>'


def _heading(block: doc.Heading, page: _Page) -> str:
    anchor = f' id="{escape(block.anchor)}"' if block.anchor else ""
    return f"<h{block.level}{anchor}>{escape(block.text)}</h{block.level}>"


def _paragraph(block: doc.Paragraph, page: _Page) -> str:
    return f"<p{_attrs('' if block.style == 'text' else block.style)}>{escape(block.text)}</p>"


def _summary(block: doc.Summary, page: _Page) -> str:
    title = f'<p class="abstract-title">{escape(block.title)}</p>' if block.title else ""
    body = "<p>" + " ".join(escape(s) for s in block.sentences) + "</p>"
    return f'<section class="summary" id="summary">{title}{body}</section>'


def _code(block: doc.Code, page: _Page) -> str:
    intro = f"<p>{escape(block.intro)}</p>" if block.intro else ""
    return f'{intro}<pre class="code"><code>{escape(chr(10).join(block.lines))}</code></pre>'


def _fields(block: doc.Fields, page: _Page) -> str:
    items = "".join(f"<dt>{escape(k)}</dt><dd>{escape(v)}</dd>" for k, v in block.items)
    return f'<dl class="fields">{items}</dl>'


def _collapsed(block: doc.Collapsed, page: _Page) -> str:
    inner = "\n".join(_block(b, page) for b in block.blocks)
    return f"<details><summary>{escape(block.summary)}</summary>\n{inner}\n</details>"


#: One renderer per block type.
RENDERERS: dict[type, Callable[[Any, _Page], str]] = {
    doc.Heading: _heading,
    doc.Paragraph: _paragraph,
    doc.Summary: _summary,
    doc.Code: _code,
    doc.Image: _image,
    doc.Table: _table,
    doc.Fields: _fields,
    doc.VerdictBox: _verdict_box,
    doc.Links: _links,
    doc.Collapsed: _collapsed,
}


def _block(block: doc.Block, page: _Page) -> str:
    render = RENDERERS.get(type(block))
    if render is None:
        raise TypeError(f"unknown block {type(block).__name__}")
    return render(block, page)


def _contents(blocks: Sequence[doc.Block]) -> str:
    items = [
        f'<li><a href="#{escape(b.anchor)}">{escape(b.text)}</a></li>'
        for b in blocks
        if isinstance(b, doc.Heading) and b.level == 2 and b.anchor
    ]
    return f"<nav><h2>Contents</h2><ul>{''.join(items)}</ul></nav>" if items else ""


def _nav_position(blocks: Sequence[doc.Block]) -> int:
    """Index of the block the contents go before: the first section heading after the
    verdict box and the figure under it (after the title when there is no box)."""
    start = next((i for i, b in enumerate(blocks) if isinstance(b, doc.VerdictBox)), 0)
    for i in range(start, len(blocks)):
        block = blocks[i]
        if isinstance(block, doc.Heading) and block.level == 2:
            return i
    return len(blocks)


def to_html(
    blocks: Sequence[doc.Block],
    images: Mapping[str, bytes],
    title: str,
    base: str = "",
    contents: bool = True,
) -> str:
    """The document as one HTML page; ``images`` maps Image paths to the PNG bytes embedded
    (others are linked relative to ``base``, the page's folder in the results root);
    ``contents``: a table of contents after the verdict box."""
    page = _Page(images, base)
    body = [_block(block, page) for block in blocks]
    at = _nav_position(blocks) if contents else len(blocks)
    nav = _contents(blocks) if contents else ""
    script = (
        f"<script>{SCRIPT}</script>\n"
        if any(isinstance(b, doc.Table) and b.sortable for b in blocks)
        else ""
    )
    return (
        '<!DOCTYPE html>\n<html lang="en">\n<head>\n<meta charset="utf-8">\n'
        '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
        f"<title>{escape(title)}</title>\n<style>{CSS}</style>\n</head>\n<body>\n"
        + "\n".join(body[:at])
        + "\n"
        + nav
        + "\n"
        + "\n".join(body[at:])
        + "\n"
        + script
        + "</body>\n</html>\n"
    )
