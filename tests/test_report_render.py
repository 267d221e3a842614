"""The report rendered on a results tree in the contract's layout."""

from __future__ import annotations

import base64
import hashlib
import json
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
from test_report_tree import copy_of_tree

from rwp.report.render import render_report, start_comparisons
from rwp.report.results import ReportInputError

LINK = re.compile(r"(?<!\\)\]\(([^)]+)\)")
#: Markdown escapes of the report, undone for comparing text (pipes stay escaped, so
#: table rows still split on unescaped pipes).
ESCAPED = re.compile(r"\\([\\`*_\[\]<>#.)+-])")


def unescape(md: str) -> str:
    return ESCAPED.sub(r"\1", md)


@pytest.fixture(scope="module")
def rendered(tmp_path_factory):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path_factory.mktemp("render"))
    md_path, html_path = render_report(results, experiments)
    return results, experiments, unescape(md_path.read_text()), html_path.read_text()


def _section(md: str, heading: str) -> str:
    """Text from ``heading`` up to the next heading of the same or higher level."""
    level = heading.split(" ")[0]
    start = md.index(heading + "\n")
    rest = md[start + len(heading) :]
    ends = [m.start() for m in re.finditer(rf"^#{{1,{len(level)}}} ", rest, re.MULTILINE)]
    return rest[: ends[0]] if ends else rest


def test_paths_returned_and_comparison_figures_written(rendered):
    results, _, _, _ = rendered
    assert (results / "REPORT.md").is_file() and (results / "report.html").is_file()
    for key in ("fig2_comparison", "fig3_comparison"):
        for ext in ("png", "svg"):
            assert (results / "figures" / f"{key}.{ext}").stat().st_size > 0
    assert "<dc:date>" not in (results / "figures" / "fig2_comparison.svg").read_text()
    assert (results / "REPORT.md").stat().st_mode & 0o044 == 0o044  # readable by all


def test_markdown_links_resolve_to_files_in_the_tree(rendered):
    results, _, md, _ = rendered
    links = LINK.findall(md)
    assert links
    for link in links:
        assert not link.startswith(("/", "http:", "https:")), link
        assert (results / link).is_file(), link


def test_markdown_shows_every_manifest_figure(rendered):
    results, _, md, _ = rendered
    links = set(LINK.findall(md))
    expected = {"figures/fig2_comparison.png", "figures/fig3_comparison.png"}
    for manifest in results.glob("*/manifest.json"):
        for entry in json.loads(manifest.read_text())["figures"]:
            expected.add(f"{manifest.parent.name}/{entry['file']}")
    assert links == expected


def test_html_loads_nothing_from_outside(rendered):
    _, _, _, html = rendered
    srcs = re.findall(r'\bsrc="([^"]*)"', html)
    hrefs = re.findall(r'\bhref="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    assert hrefs and all(h.startswith("#") for h in hrefs)
    ids = set(re.findall(r'\bid="([^"]*)"', html))
    assert {h[1:] for h in hrefs} <= ids
    for banned in ("<link", "<script", "@import", "url(", "<iframe"):
        assert banned not in html


def test_html_embeds_the_figure_files_byte_for_byte(rendered):
    results, _, md, html = rendered
    embedded = {
        base64.b64decode(s) for s in re.findall(r'src="data:image/png;base64,([^"]*)"', html)
    }
    on_disk = {(results / link).read_bytes() for link in LINK.findall(md)}
    assert embedded == on_disk


def test_what_was_run_lists_every_experiment_with_setup_and_reading(rendered):
    results, _, md, _ = rendered
    section = _section(md, "## What was run")
    for manifest in results.glob("*/manifest.json"):
        data = json.loads(manifest.read_text())
        row = next(line for line in section.splitlines() if line.startswith(f"| {data['name']} |"))
        assert data["title"] in row
        if data["reading"]:
            assert data["reading"] in row
    assert "Description of fig3_reconstructed." in md


def test_metrics_tables_carry_the_numbers_of_metrics_csv(rendered):
    results, _, md, _ = rendered
    section = _section(md, "### Fig3 reconstructed")
    metrics = pd.read_csv(results / "fig3_reconstructed" / "metrics.csv")
    for _, run in metrics.iterrows():
        row = next(ln for ln in section.splitlines() if ln.startswith(f"| {run.run_id} |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert run.controller in cells
        st = run.settling_time_s
        assert (f"{st:.4g}" if st != float("inf") else "did not settle") in cells
        assert f"{run.overshoot_pct:.4g}" in cells
        assert ("yes" if run.fell else "no") in cells
    # the runs that fell at 76 deg never settle, and say so
    printed = _section(md, "### Fig2 as printed")
    assert printed.count("did not settle") >= 3


def test_metrics_only_experiment_has_a_table_and_no_figure(rendered):
    _, _, md, _ = rendered
    section = _section(md, "### Bound sweep")
    assert "| run_id | controller |" in section
    assert "![" not in section


def test_claims_table_is_claims_csv_coloured_by_verdict(rendered):
    results, _, md, html = rendered
    claims = pd.read_csv(results / "claims.csv")
    section = _section(md, "## Claims")
    for _, claim in claims.iterrows():
        row = next(
            ln
            for ln in section.splitlines()
            if ln.startswith(f"| {claim.claim_id} | {claim.setup} |")
        )
        for value in (claim.published, str(claim.measured), claim.verdict, claim.reason):
            assert str(value) in row
    # once in the claims table, once next to fig3_reconstructed, which decides it
    assert html.count('<tr class="verdict-reproduced">') == 2
    assert '<tr class="verdict-not-reproduced">' in html
    assert '<tr class="verdict-not-applicable">' in html
    assert 'table class="claims"' in html


def test_claims_decided_by_an_experiment_are_shown_next_to_it(rendered):
    _, _, md, _ = rendered
    analysis = _section(md, "### Discretisation study")
    assert "theory.q_symmetric" in analysis
    assert "fig3.ioc_settling" in _section(md, "### Fig3 as printed")


def test_deviations_register_renders_every_key(rendered):
    _, _, md, html = rendered
    section = _section(md, "## Deviations register")
    header = next(ln for ln in section.splitlines() if ln.startswith("| id |"))
    assert [c.strip() for c in header.strip("|").split("|")] == [
        "id",
        "where",
        "paper_says",
        "other_says",
        "effect",
        "experiment",
        "note",
    ]
    assert "fxk(1) = Ts a x2 + x1 \\| typo" in section  # a pipe in a cell is escaped
    assert "an extra key" in html


def test_reference_comparison_only_where_the_reference_ran(rendered):
    _, _, md, _ = rendered
    section = _section(md, "## Continuous-time reference")
    assert "*fig2_as_printed.*" in section and "*fig3_as_printed.*" in section
    assert "fig2_small_angle" not in section
    assert "ref_max_abs_dx1" in section


def test_analysis_tables_figures_and_summary(rendered):
    results, _, md, _ = rendered
    section = _section(md, "### Discretisation study")
    assert "*Observed order of the Euler error.*" in section
    # alt text: the short title; the caption follows the image
    assert "![Discretisation study: order](ts_study/order.png)\n\n*Error against Ts.*" in section
    table = pd.read_csv(results / "ts_study" / "order.csv")
    assert f"| {table.Ts[1]:.4g} | {table.max_abs_dx1[1]:.4g} | 1 |" in section
    assert "| observed_order | 1 |" in section


def test_provenance_per_experiment_and_package_versions(rendered):
    _, _, md, _ = rendered
    section = _section(md, "## Provenance")
    table = next(ln for ln in section.splitlines() if ln.startswith("| experiment |"))
    header = [c.strip() for c in table.strip("|").split("|")]
    assert header[:4] == ["experiment", "spec_file", "spec_sha256", "code_hash"]
    assert "inputs.fig2_as_printed/metrics.csv" in header  # differs between experiments
    spec_digest = hashlib.sha256(b"fig3_as_printed").hexdigest()
    assert f"| fig3_as_printed | experiments/fig3_as_printed.yaml | {spec_digest[:12]} |" in section
    # records equal everywhere are shown once
    assert "| commit | 0123456789ab |" in section
    assert "| numpy | 2.4.0 |" in section and "| numba | — |" in section
    assert "| system | Linux |" in section


def test_rendering_is_deterministic(rendered, tmp_path):
    results, experiments, md, html = rendered
    figure = (results / "figures" / "fig2_comparison.svg").read_bytes()
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    md2, html2 = render_report(copy, experiments)
    assert unescape(md2.read_text()) == md
    assert html2.read_text() == html
    assert (copy / "figures" / "fig2_comparison.svg").read_bytes() == figure


def test_comparisons_rendered_in_workers_give_the_same_report(rendered, tmp_path):
    results, experiments, md, html = rendered
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    with start_comparisons(copy, jobs=2) as pending:
        parallel = pending.result()
    serial = start_comparisons(copy).result()
    assert (
        [c.key for c in parallel]
        == [c.key for c in serial]
        == [
            "fig2_comparison",
            "fig3_comparison",
        ]
    )
    assert [c.files for c in parallel] == [c.files for c in serial]
    md2, html2 = render_report(copy, experiments, rendered=parallel)
    assert unescape(md2.read_text()) == md
    assert html2.read_text() == html


def test_missing_optional_inputs_render_as_not_available(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path, claims=False, deviations=False)
    shutil.rmtree(results / "figures", ignore_errors=True)
    md = unescape(render_report(results, experiments)[0].read_text())
    assert "Not available: results/claims.csv has not been written" in _section(md, "## Claims")
    assert "Not available: experiments/deviations.yaml does not exist" in md


def test_empty_results_folder_renders(tmp_path):
    md = unescape(render_report(tmp_path, tmp_path)[0].read_text())
    assert "Not available: no experiment folder with a manifest.json" in md
    assert "Not available: no experiment ran the continuous-time reference" in md


def test_bad_input_fails_with_one_line_and_keeps_the_old_report(rendered, tmp_path):
    results, experiments, _, _ = rendered
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    bad = tmp_path / "experiments"
    bad.mkdir()
    (bad / "deviations.yaml").write_text("- just a string\n")
    before = {p: p.read_bytes() for p in copy.rglob("*") if p.is_file()}
    with pytest.raises(ReportInputError, match=r"deviations.yaml: entry 0 must be a mapping"):
        render_report(copy, bad)
    after = {p: p.read_bytes() for p in copy.rglob("*") if p.is_file()}
    assert after == before


def test_a_listed_figure_that_is_missing_names_the_manifest(rendered, tmp_path):
    results, experiments, _, _ = rendered
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    (copy / "fig3_as_printed" / "wheel_speed.png").unlink()
    with pytest.raises(ReportInputError, match=r"fig3_as_printed/manifest.json: figures\[1\]"):
        render_report(copy, experiments)
    assert not list(Path(copy).rglob("*.tmp"))


def test_markdown_parses_with_text_kept_literal_and_images_resolving(rendered):
    markdown_it = pytest.importorskip("markdown_it")
    results, _, _, _ = rendered
    raw = (results / "REPORT.md").read_text()
    page = markdown_it.MarkdownIt("commonmark").enable("table").render(raw)
    srcs = re.findall(r'<img src="([^"]*)"', page)
    assert len(srcs) == len(LINK.findall(raw)) > 0
    assert all((results / src).is_file() for src in srcs)
    # text with Markdown and HTML syntax in a manifest comes out as that text
    assert "Uses Ts*a*x2 + x1, &lt;b&gt;not markup&lt;/b&gt;, _under_ and [8]." in page
    assert "<b>not markup</b>" not in page
    # tables parse as tables: one per Table block, including the claims table
    assert page.count("<table>") == raw.count("\n|---")
    assert "<th>claim_id</th>" in page
