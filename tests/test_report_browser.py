"""``report.html`` opened in headless Chromium: every figure loads, the claims table is there.

A copy of the report gets a small script that, after load, writes into the page how many
images there are, how many failed to decode (``naturalWidth == 0``) and how many rows the
claims table has; the page is read back with ``--dump-dom``. Without Chromium the test is
skipped locally and fails when ``CI`` is set (CI installs Debian's ``chromium``).
"""

from __future__ import annotations

import html
import json
import os
import re
import shutil
import struct
import subprocess
from pathlib import Path

import pandas as pd
import pytest
from test_report_tree import copy_of_tree

from rwp.report.render import render_report

CHECK = """
<script>
window.addEventListener("load", () => {
  const images = Array.from(document.images);
  const out = document.createElement("pre");
  out.id = "rwp-check";
  out.textContent = JSON.stringify({
    images: images.length,
    broken: images.filter((img) => !(img.complete && img.naturalWidth > 0)).length,
    widths: images.map((img) => img.naturalWidth),
    claims_rows: document.querySelectorAll("table.claims tbody tr").length,
    claims_header: Array.from(document.querySelectorAll("table.claims thead th"))
      .map((th) => th.textContent),
  });
  document.body.appendChild(out);
});
</script>
"""

FLAGS = (
    "--headless",
    "--no-sandbox",
    "--disable-gpu",
    "--disable-quic",
    "--no-first-run",
    "--disable-background-networking",
    "--disable-component-update",
    "--disable-sync",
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


def _png_width(data: bytes) -> int:
    assert data[:8] == b"\x89PNG\r\n\x1a\n"
    return struct.unpack(">I", data[16:20])[0]


def test_report_html_renders_every_figure_and_the_claims_table(tmp_path_factory, tmp_path):
    chromium = _chromium()
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    md_path, html_path = render_report(results, experiments)
    page = html_path.read_text()
    probe = tmp_path / "probe.html"
    probe.write_text(page.replace("</body>", CHECK + "</body>"))
    profile = tmp_path / "profile"
    completed = subprocess.run(
        [
            chromium,
            *FLAGS,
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
    check = json.loads(html.unescape(match.group(1)))

    links = re.findall(r"(?<!\\)\]\(([^)]+)\)", md_path.read_text())
    expected_widths = [_png_width((results / link).read_bytes()) for link in links]
    assert check["images"] == len(links) > 0
    assert check["broken"] == 0
    assert check["widths"] == expected_widths
    claims = pd.read_csv(results / "claims.csv")
    assert check["claims_rows"] == len(claims)
    assert check["claims_header"][:2] == ["claim_id", "setup"]
    assert "verdict" in check["claims_header"]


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
