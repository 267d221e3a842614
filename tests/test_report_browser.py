"""``report.html`` opened in headless Chromium at a desktop and a phone size: the verdict box
is inside the first viewport, every figure loads and fits the width, wide tables scroll in
their box (the page itself does not scroll sideways), the full claims table is there, and
the page stays under its weight limit.

The report is shown in a frame of the viewport's size inside a probe page whose script,
after load, writes into the probe what it measured; the probe is read back with
``--dump-dom``. Without Chromium the test is skipped
locally and fails when ``CI`` is set (CI installs Debian's ``chromium``).
"""

from __future__ import annotations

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

#: The report is shown in a frame of exactly the viewport's size (a browser window's size
#: includes its frame and has a minimum width), and measured from the page around it.
PROBE = """<!DOCTYPE html>
<html><head><meta charset="utf-8"><style>body {{ margin: 0; }} iframe {{ border: 0; }}</style>
</head><body>
<iframe id="report" width="{width}" height="{height}" srcdoc="{page}"></iframe>
<script>
document.getElementById("report").addEventListener("load", () => {{
  const doc = document.getElementById("report").contentDocument;
  const win = document.getElementById("report").contentWindow;
  const images = Array.from(doc.images);
  const box = doc.querySelector(".verdict-box");
  const rect = box ? box.getBoundingClientRect() : null;
  const out = document.createElement("pre");
  out.id = "rwp-check";
  out.textContent = JSON.stringify({{
    width: win.innerWidth,
    height: win.innerHeight,
    page_width: doc.documentElement.scrollWidth,
    box_top: rect ? rect.top : null,
    box_bottom: rect ? rect.bottom : null,
    box_lines: doc.querySelectorAll(".verdict-box .vline:not(.vhead)").length,
    images: images.length,
    broken: images.filter((img) => !(img.complete && img.naturalWidth > 0)).length,
    image_widths: images.map((img) => img.getBoundingClientRect().width),
    claims_rows: doc.querySelectorAll("table.claims tbody tr").length,
    claims_header: Array.from(doc.querySelectorAll("table.claims thead th"))
      .map((th) => th.textContent),
  }});
  document.body.appendChild(out);
}});
</script>
</body></html>
"""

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
    probe = page.with_name(f"probe-{size[0]}.html")
    text = html.escape(page.read_text(), quote=True)
    probe.write_text(PROBE.format(width=size[0], height=size[1], page=text))
    completed = subprocess.run(
        [
            chromium,
            *FLAGS,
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
    match = re.search(r'<pre id="rwp-check">(.*?)</pre>', completed.stdout, re.DOTALL)
    assert match, (
        f"no check output; chromium exit {completed.returncode}: {completed.stderr[-500:]}"
    )
    return json.loads(html.unescape(match.group(1)))


@pytest.fixture(scope="module")
def page(tmp_path_factory):
    chromium = _chromium()
    root = tmp_path_factory.mktemp("browser")
    results, experiments = copy_of_tree(tmp_path_factory, root)
    md_path, html_path = render_report(results, experiments)
    checks = {
        size: measure(chromium, html_path, size, root / f"profile-{size[0]}") for size in VIEWPORTS
    }
    return results, md_path, html_path, checks


@pytest.mark.parametrize("size", VIEWPORTS)
def test_verdict_box_is_in_the_first_viewport(page, size):
    _, _, _, checks = page
    check = checks[size]
    assert (check["width"], check["height"]) == size
    assert check["box_lines"] > 0
    assert 0 <= check["box_top"] < check["height"] / 2  # it starts in the upper half
    if size[0] >= 1000:
        assert check["box_bottom"] <= check["height"]  # all of it on a desktop screen


@pytest.mark.parametrize("size", VIEWPORTS)
def test_every_figure_loads_and_fits_the_width(page, size):
    _, md_path, _, checks = page
    check = checks[size]
    images = re.findall(r"!\[[^\]]*\]\(([^)]+)\)", md_path.read_text())
    assert check["images"] == len(images) > 0
    assert check["broken"] == 0
    assert all(0 < w <= check["width"] for w in check["image_widths"])
    assert check["page_width"] <= check["width"]  # wide tables scroll inside their box


def test_full_claims_table_and_page_weight(page):
    results, _, html_path, checks = page
    check = checks[VIEWPORTS[0]]
    claims = pd.read_csv(results / "claims.csv")
    assert check["claims_rows"] == len(claims)
    assert check["claims_header"][:2] == ["claim_id", "setup"]
    assert "verdict" in check["claims_header"]
    assert html_path.stat().st_size <= PAGE_LIMIT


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
