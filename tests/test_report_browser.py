"""``report.html`` opened in headless Chromium and measured whole at a desktop and a phone
size: the summary then the verdict box on the first screen; at 1400 px the page at most
20,000 px tall, no table scrolling sideways, no row taller than 300 px, every figure loaded
and shown at 70 % of its pixel width or linked to its full file; at 390 px no sideways
scroll of the page; every link resolving to an anchor or to a file shipped beside the page
(and uploaded by CI); the full claims list on claims.html. Full-page screenshots at both
widths go to build/ (CI artifacts).

The page is shown in a frame of the viewport's size inside a probe page whose script,
after load, writes into the probe what it measured; the probe is read back with
``--dump-dom``. Without Chromium the test is skipped locally and fails when ``CI`` is set
(CI installs Debian's ``chromium``).
"""

from __future__ import annotations

import fnmatch
import html
import json
import os
import re
import shutil
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from test_report_tree import copy_of_tree

from rwp.report.render import render_report

#: Largest report.html in bytes (figures are embedded, downscaled and palette-compressed).
PAGE_LIMIT = 2_000_000
#: Viewports checked: a desktop window and a phone.
VIEWPORTS = ((1400, 900), (390, 844))

#: The page is shown in a frame of exactly the viewport's size (a browser window's size
#: includes its frame and has a minimum width), loaded from its own folder (so its relative
#: links resolve there), and measured whole from the page around it.
PROBE = r"""<!DOCTYPE html>
<html><head><meta charset="utf-8"><style>body {{ margin: 0; }} iframe {{ border: 0; }}</style>
</head><body>
<iframe id="report" width="{width}" height="{height}" src="{src}"></iframe>
<script>
// The narrowest column of text: for every table cell whose text wraps, how many of its
// average characters its widest line holds (a column squeezed to a few characters wraps
// its words one or two letters a line).
function narrowest(doc, win) {{
  let least = [1e9, ""];
  const ctx = doc.createElement("canvas").getContext("2d");
  for (const cell of doc.querySelectorAll("td, th")) {{
    const text = cell.textContent.trim().replace(/\s+/g, " ");
    const box = cell.getBoundingClientRect();
    if (text.length < {min_text} || box.width === 0 || box.height === 0) continue;
    const style = win.getComputedStyle(cell);
    ctx.font = `${{style.fontWeight}} ${{style.fontSize}} ${{style.fontFamily}}`;
    const natural = ctx.measureText(text).width;
    const range = doc.createRange();
    range.selectNodeContents(cell);
    const widest = Math.max(0, ...Array.from(range.getClientRects()).map((r) => r.width));
    if (widest >= natural - 1) continue;  // on one line
    const chars = widest / (natural / text.length);
    if (chars < least[0]) least = [chars, text.slice(0, 60)];
  }}
  return least;
}}
// The selectors of the print style sheet's rules that keep a box on one page.
function printRules(doc) {{
  const kept = [];
  for (const sheet of Array.from(doc.styleSheets)) {{
    for (const rule of Array.from(sheet.cssRules)) {{
      if (!(rule.media && rule.media.mediaText === "print")) continue;
      for (const inner of Array.from(rule.cssRules)) {{
        if (inner.style && (inner.style.breakInside === "avoid" ||
            inner.style.pageBreakInside === "avoid")) kept.push(inner.selectorText);
      }}
    }}
  }}
  return kept.join(", ");
}}
// The text a reader sees, without code elements (commands and file names belong there).
function visibleText(doc) {{
  const body = doc.body.cloneNode(true);
  body.querySelectorAll("pre, code, script, style").forEach((e) => e.remove());
  doc.body.after(body);
  body.style.position = "absolute";
  const text = body.innerText;
  body.remove();
  return text;
}}
document.getElementById("report").addEventListener("load", () => {{
  const doc = document.getElementById("report").contentDocument;
  const win = document.getElementById("report").contentWindow;
  const images = Array.from(doc.images);
  const tables = Array.from(doc.querySelectorAll("table"));
  const box = doc.querySelector(".verdict-box");
  const rect = box ? box.getBoundingClientRect() : null;
  const summary = doc.querySelector(".summary");
  const out = document.createElement("pre");
  out.id = "rwp-check";
  out.textContent = JSON.stringify({{
    width: win.innerWidth,
    height: win.innerHeight,
    page_width: doc.documentElement.scrollWidth,
    page_height: doc.documentElement.scrollHeight,
    box_top: rect ? rect.top : null,
    box_bottom: rect ? rect.bottom : null,
    summary_top: summary ? summary.getBoundingClientRect().top : null,
    summary_bottom: summary ? summary.getBoundingClientRect().bottom : null,
    box_lines: doc.querySelectorAll(".verdict-box .vline:not(.vhead)").length,
    images: images.length,
    broken: images.filter((img) => !(img.complete && img.naturalWidth > 0)).length,
    image_shown: images.map((img) => [img.naturalWidth, img.getBoundingClientRect().width,
      img.closest("a") ? img.closest("a").getAttribute("href") : ""]),
    wide_tables: tables.filter((t) => t.getBoundingClientRect().width >
      t.parentElement.clientWidth + 1).map((t) => t.caption ? t.caption.textContent : ""),
    tallest_row: Math.max(0, ...Array.from(doc.querySelectorAll("tr"))
      .map((r) => r.getBoundingClientRect().height)),
    links: Array.from(doc.querySelectorAll("a[href]")).map((a) => a.getAttribute("href")),
    ids: Array.from(doc.querySelectorAll("[id]")).map((e) => e.id),
    claims_rows: doc.querySelectorAll("table.claims tbody tr").length,
    narrowest: narrowest(doc, win),
    sections: Array.from(doc.querySelectorAll("h2")).map((h) => h.textContent),
    print_rules: printRules(doc),
    visible_text: visibleText(doc),
  }});
  document.body.appendChild(out);
}});
</script>
</body></html>
"""

#: Page limits at the desktop width (issue: a report a person reads).
MAX_PAGE_HEIGHT = 20_000
MAX_ROW_HEIGHT = 300
#: A figure is shown at least this share of its pixel width, or linked to its full size.
MIN_SHOWN = 0.7
#: A table cell whose text wraps must hold at least this many of its characters on its
#: widest line, at every width (no text column narrower than about six characters).
MIN_TEXT = 6
#: The report's sections, in order (the article's structure).
SECTIONS = (
    "Introduction",
    "Methods",
    "Results",
    "What the data can and cannot tell",
    "Discussion and conclusion",
    "Limitations",
    "Deviations, by consequence",
    "Reproducibility",
)
#: Internal names a reader must not meet outside code elements: snake_case ids (claim
#: ids, setup stems, column names) and file names.
INTERNAL = re.compile(r"\b[a-z][a-z0-9]*(?:_[a-z0-9]+)+\b|\b[\w-]+\.(?:csv|ya?ml|json|md|png|py)\b")
#: Where the full-page screenshots go (uploaded by CI as artifacts).
REPO = Path(__file__).resolve().parents[1]
SCREENSHOTS = REPO / "build"

FLAGS = (
    "--headless=new",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
    "--hide-scrollbars",
)


#: Where Debian's package puts the browser, if it is not on PATH.
FALLBACK = Path("/usr/bin/chromium")


def _chromium() -> str:
    found = shutil.which("chromium") or (str(FALLBACK) if FALLBACK.exists() else None)
    if found is None:
        if os.environ.get("CI"):
            pytest.fail("chromium is required in CI to check report.html")
        pytest.skip("chromium is not installed")
    return found


def measure(chromium: str, page: Path, size: tuple[int, int], profile: Path) -> dict:
    """Open ``page`` in a frame of ``size`` (:data:`PROBE`) and return what it measured."""
    probe = page.with_name(f"probe-{page.stem}-{size[0]}.html")
    probe.write_text(
        PROBE.format(width=size[0], height=size[1], src=html.escape(page.name), min_text=MIN_TEXT)
    )
    completed = subprocess.run(
        [
            chromium,
            *FLAGS,
            "--allow-file-access-from-files",
            f"--window-size={size[0] + 100},{size[1] + 300}",
            f"--user-data-dir={profile}",
            "--virtual-time-budget=10000",
            "--dump-dom",
            probe.as_uri(),
        ],
        capture_output=True,
        text=True,
        timeout=180,
        check=False,
    )
    probe.unlink()
    match = re.search(r'<pre id="rwp-check">(.*?)</pre>', completed.stdout, re.DOTALL)
    assert match, (
        f"no check output; chromium exit {completed.returncode}: {completed.stderr[-500:]}"
    )
    return json.loads(html.unescape(match.group(1)))


def print_to_pdf(chromium: str, page: Path, out: Path, profile: Path) -> None:
    """``page`` printed to PDF (A4, the print style sheet) by the browser."""
    subprocess.run(
        [
            chromium,
            *FLAGS,
            f"--user-data-dir={profile}",
            "--no-pdf-header-footer",
            "--virtual-time-budget=10000",
            f"--print-to-pdf={out}",
            page.as_uri(),
        ],
        capture_output=True,
        timeout=180,
        check=False,
    )


def screenshot(chromium: str, page: Path, width: int, height: int, out: Path, profile: Path):
    """A full-page screenshot of ``page`` at ``width`` (the window as tall as the page)."""
    out.parent.mkdir(parents=True, exist_ok=True)
    subprocess.run(
        [
            chromium,
            *FLAGS,
            f"--window-size={width},{height}",
            f"--user-data-dir={profile}",
            "--virtual-time-budget=10000",
            f"--screenshot={out}",
            page.as_uri(),
        ],
        capture_output=True,
        timeout=180,
        check=False,
    )


#: The pages checked: the small tree of the tests, and the replication's own results (the
#: committed results/ copied and its report rendered by this code), where present.
TREES = ("tree", "replication")


@pytest.fixture(scope="module", params=TREES)
def page(request, tmp_path_factory):
    chromium = _chromium()
    root = tmp_path_factory.mktemp(f"browser-{request.param}")
    if request.param == "tree":
        results, experiments = copy_of_tree(tmp_path_factory, root)
    else:
        if not (REPO / "results" / "claims.csv").is_file():
            pytest.skip("no committed results")
        results, experiments = root / "results", REPO / "experiments"
        shutil.copytree(REPO / "results", results, ignore=shutil.ignore_patterns("*.log"))
    md_path, html_path = render_report(results, experiments)
    checks = {
        size: measure(chromium, html_path, size, root / f"profile-{size[0]}") for size in VIEWPORTS
    }
    claims_page = measure(chromium, results / "claims.html", VIEWPORTS[0], root / "profile-claims")
    for (width, _), check in checks.items():
        screenshot(
            chromium,
            html_path,
            width,
            min(check["page_height"], 3 * MAX_PAGE_HEIGHT),
            SCREENSHOTS / f"report-{request.param}-{width}.png",
            root / f"profile-shot-{width}",
        )
    pdf = root / "report.pdf"
    print_to_pdf(chromium, html_path, pdf, root / "profile-pdf")
    return results, md_path, html_path, checks, claims_page, request.param, pdf


@pytest.mark.parametrize("size", VIEWPORTS)
def test_summary_then_verdict_box_in_the_first_viewport(page, size):
    check = page[3][size]
    assert (check["width"], check["height"]) == size
    assert check["box_lines"] > 0
    assert check["summary_bottom"] is not None
    assert 0 <= check["summary_top"] < check["height"] / 2  # the summary on the first screen
    assert 0 <= check["box_top"] - check["summary_bottom"] < 40  # the box right after it
    if size[0] >= 1000:
        assert check["box_top"] < check["height"] / 2  # on a desktop, high on the first screen


@pytest.mark.parametrize("size", VIEWPORTS)
def test_every_figure_loads_and_fits_or_links_its_full_size(page, size):
    results, md_path, html_path, checks, *_ = page
    check = checks[size]
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md_path.read_text())
    assert check["images"] == len(images) > 0
    assert check["broken"] == 0
    for natural, shown, link in check["image_shown"]:
        assert 0 < shown <= check["width"]
        if size == VIEWPORTS[0] and shown < MIN_SHOWN * natural:
            assert link and (html_path.parent / link).is_file(), (natural, shown, link)
    assert all(link and (html_path.parent / link).is_file() for *_, link in check["image_shown"])


def test_the_whole_page_fits_at_desktop_width(page):
    check = page[3][VIEWPORTS[0]]
    assert check["page_height"] <= MAX_PAGE_HEIGHT
    assert check["page_width"] <= check["width"]
    assert check["wide_tables"] == []  # no table scrolls sideways
    assert check["tallest_row"] <= MAX_ROW_HEIGHT


def test_the_page_does_not_scroll_sideways_on_a_phone(page):
    check = page[3][VIEWPORTS[1]]
    assert check["page_width"] <= check["width"]


def test_every_link_resolves_where_the_report_is_read(page):
    results, _, html_path, checks, claims_page, *_ = page
    for check, where in ((checks[VIEWPORTS[0]], html_path), (claims_page, results / "claims.html")):
        assert check["links"]
        for link in check["links"]:
            target, _, anchor = link.partition("#")
            if not target:
                assert anchor in check["ids"], link
                continue
            assert not target.endswith(".md"), link  # Markdown pages are not shipped
            assert "://" not in target, link  # nothing off the results tree
            assert (where.parent / target).resolve().is_file(), link


def test_ci_uploads_what_the_links_need(page):
    results, _, _, checks, *_ = page
    workflow = (
        Path(__file__).resolve().parents[1] / ".github" / "workflows" / "ci.yml"
    ).read_text()
    globs = re.findall(r"^\s+results/(\S+)$", workflow, re.MULTILINE)
    for link in checks[VIEWPORTS[0]]["links"]:
        target = link.partition("#")[0]
        if target:
            assert any(fnmatch.fnmatch(target, g) for g in globs), target
    assert "build/report-*.png" in workflow


def test_screenshots_of_the_whole_page_are_saved(page):
    for width, _ in VIEWPORTS:
        shot = SCREENSHOTS / f"report-{page[5]}-{width}.png"
        assert shot.is_file() and shot.stat().st_size > 0


def test_full_claims_list_on_its_page_sortable_one_line_per_row(page):
    results, _, html_path, _, claims_page, *_ = page
    claims = pd.read_csv(results / "claims.csv")
    assert claims_page["claims_rows"] == len(claims)
    assert claims_page["wide_tables"] == []
    assert claims_page["tallest_row"] <= MAX_ROW_HEIGHT
    text = (results / "claims.html").read_text()
    assert 'class="claims sortable"' in text and "<script>" in text
    assert "http" not in text.split("<script>", 1)[1]  # the script loads nothing
    assert html_path.stat().st_size <= PAGE_LIMIT


@pytest.mark.parametrize("size", VIEWPORTS)
def test_no_text_column_is_narrower_than_a_few_characters(page, size):
    least, text = page[3][size]["narrowest"]
    assert least >= MIN_TEXT, (size, least, text)


@pytest.mark.parametrize("size", VIEWPORTS)
def test_no_internal_name_in_the_text_a_reader_sees(page, size):
    """Claim ids, setup stems, column and file names only in code elements (the
    Reproducibility section), hover texts and link targets."""
    found = sorted(set(INTERNAL.findall(page[3][size]["visible_text"])))
    assert found == [], found


def test_the_article_has_its_sections_in_order(page):
    results, md_path, *_ = page
    if page[5] == "tree":
        pytest.skip("the small tree has no search, no limits")
    sections = page[3][VIEWPORTS[0]]["sections"]
    present = [s for s in sections if s in SECTIONS]
    assert present == list(SECTIONS), sections
    assert sections[-1] == "Reproducibility"  # last
    md = md_path.read_text()
    assert [h for h in re.findall(r"^## (.*)$", md, re.M) if h in SECTIONS] == list(SECTIONS)


def test_the_page_prints_to_pdf_with_figures_and_rows_kept_whole(page):
    pdf = page[6]
    data = pdf.read_bytes()
    assert data.startswith(b"%PDF")
    assert len(re.findall(rb"/Type\s*/Page\b", data)) >= 2  # an article, paginated
    kept = page[3][VIEWPORTS[0]]["print_rules"]
    for selector in ("figure", "tr", "pre"):
        assert re.search(rf"(^|[ ,]){selector}($|[ ,])", kept), (selector, kept)


def test_missing_chromium_skips_locally_and_fails_in_ci(monkeypatch, tmp_path):
    import test_report_browser as module

    monkeypatch.setattr(module.shutil, "which", lambda name: None)
    monkeypatch.setattr(module, "FALLBACK", tmp_path / "no-chromium")
    monkeypatch.delenv("CI", raising=False)
    with pytest.raises(pytest.skip.Exception):
        module._chromium()
    monkeypatch.setenv("CI", "true")
    with pytest.raises(pytest.fail.Exception, match="chromium is required in CI"):
        module._chromium()
