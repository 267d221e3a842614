"""The report of the committed results is one a person reads: REPORT.md at most about 400
lines with no table wider than about 10 columns, report.html at most about 2 MB, and the
verdict box first in both."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from rwp.report.render import render_report

ROOT = Path(__file__).resolve().parents[1]
MAX_LINES = 400
MAX_COLUMNS = 10
MAX_HTML_BYTES = 2_000_000


@pytest.fixture(scope="module")
def committed(tmp_path_factory):
    if not (ROOT / "results" / "claims.csv").is_file():
        pytest.skip("no committed results")
    copy = tmp_path_factory.mktemp("size") / "results"
    shutil.copytree(ROOT / "results", copy)
    md_path, html_path = render_report(copy, ROOT / "experiments")
    return md_path.read_text(), html_path


def table_widths(markdown: str) -> list[int]:
    """Columns of every Markdown table (counted on its header separator row)."""
    return [
        line.count("|") - 1 for line in markdown.splitlines() if re.match(r"^\|(---\|)+$", line)
    ]


def test_report_md_is_short_with_narrow_tables(committed):
    md, _ = committed
    assert len(md.splitlines()) <= MAX_LINES
    widths = table_widths(md)
    assert widths and max(widths) <= MAX_COLUMNS


def test_report_html_is_light_and_starts_with_the_verdict(committed):
    md, html_path = committed
    assert html_path.stat().st_size <= MAX_HTML_BYTES
    page = html_path.read_text()
    assert page.index('class="verdict-box"') < page.index("<h2")
    assert page.index('class="summary"') < page.index('class="verdict-box"')
    assert md.split("\n\n")[3].startswith("| Published result |")


def test_table_widths_counts_columns():
    assert table_widths("| a | b |\n|---|---|\n| 1 | 2 |\n\ntext | x |") == [2]
