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

from rwp.report.figures import compact_png
from rwp.report.formatting import format_value
from rwp.report.render import render_report, start_comparisons
from rwp.report.results import ReportInputError
from rwp.report.sections.reader import parsed

LINK = re.compile(r"(?<!\\)\]\(([^)]+)\)")
IMAGE = re.compile(r"!\[[^\]]*\]\(([^)]+)\)")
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


def _doc(results: Path, rel: str) -> str:
    return unescape((results / rel).read_text())


def _documents(results: Path) -> dict[str, str]:
    """Every Markdown file the report wrote: ``{path relative to results: text}``."""
    docs = ["REPORT.md", "claims.md", "provenance.md"]
    docs += [f"figures/{p.parent.name}.md" for p in sorted(results.glob("*/manifest.json"))]
    return {rel: (results / rel).read_text() for rel in docs}


def test_paths_returned_and_report_figures_written_png_only(rendered):
    results, _, _, _ = rendered
    assert (results / "REPORT.md").is_file() and (results / "report.html").is_file()
    for key in ("key_fig3", "fig2_comparison", "fig3_comparison"):
        assert (results / "figures" / f"{key}.png").stat().st_size > 0
        assert not (results / "figures" / f"{key}.svg").exists()  # SVG only when asked
        record = json.loads((results / "figures" / f"{key}.inputs.json").read_text())
        assert len(record["digest"]) == 64 and record["caption"]
    assert (results / "REPORT.md").stat().st_mode & 0o044 == 0o044  # readable by all


def test_svg_of_the_report_figures_when_asked(rendered, tmp_path):
    results, experiments, _, _ = rendered
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    render_report(copy, experiments, formats=("png", "svg"))
    svg = (copy / "figures" / "fig2_comparison.svg").read_text()
    assert svg.startswith("<?xml") and "<dc:date>" not in svg
    render_report(copy, experiments)  # back to PNG only: the SVG the report wrote goes
    assert not (copy / "figures" / "fig2_comparison.svg").exists()


def test_markdown_links_resolve_to_files_in_the_tree(rendered):
    results, _, _, _ = rendered
    checked = 0
    for rel, text in _documents(results).items():
        base = (results / rel).parent
        for link in LINK.findall(text):
            assert not link.startswith(("/", "http:", "https:")), (rel, link)
            assert (base / link).is_file(), (rel, link)
            checked += 1
    assert checked > 10


def test_every_manifest_figure_is_shown_in_its_experiment_readme(rendered):
    results, _, md, _ = rendered
    for manifest in results.glob("*/manifest.json"):
        readme = (results / "figures" / f"{manifest.parent.name}.md").read_text()
        links = set(LINK.findall(readme))
        expected = {
            f"../{manifest.parent.name}/{entry['file']}"
            for entry in json.loads(manifest.read_text())["figures"]
        }
        assert expected <= links, manifest.parent.name
    assert set(LINK.findall(md)) >= {
        "figures/key_fig3.png",
        "figures/fig2_comparison.png",
        "figures/fig3_comparison.png",
    }


def test_html_loads_nothing_from_outside(rendered):
    results, _, _, html = rendered
    srcs = re.findall(r'\bsrc="([^"]*)"', html)
    hrefs = re.findall(r'\bhref="([^"]*)"', html)
    assert srcs and all(s.startswith("data:image/png;base64,") for s in srcs)
    ids = set(re.findall(r'\bid="([^"]*)"', html))
    anchors = [h for h in hrefs if h.startswith("#")]
    assert anchors and {h[1:] for h in anchors} <= ids
    files = [h for h in hrefs if not h.startswith("#")]
    assert files and all((results / h).is_file() for h in files)  # files of the tree only
    assert not any(h.startswith(("/", "http:", "https:", "//")) for h in hrefs)
    for banned in ("<link", "<script", "@import", "url(", "<iframe"):
        assert banned not in html


def test_html_embeds_the_report_figures_compacted(rendered):
    results, _, md, html = rendered
    embedded = [
        base64.b64decode(s) for s in re.findall(r'src="data:image/png;base64,([^"]*)"', html)
    ]
    images = IMAGE.findall(md)
    on_disk = [compact_png((results / link).read_bytes()) for link in images]
    assert embedded == on_disk
    sizes = [len((results / link).read_bytes()) for link in images]
    assert all(len(e) < size for e, size in zip(embedded, sizes, strict=True))


def test_files_section_links_every_experiment_with_its_title(rendered):
    results, _, md, _ = rendered
    section = _section(md, "## Reproducibility")
    for manifest in results.glob("*/manifest.json"):
        data = json.loads(manifest.read_text())
        assert f"[{data['title']}](figures/{data['name']}.md)" in section  # by its title
    html = (results / "report.html").read_text()
    for manifest in results.glob("*/manifest.json"):  # the HTML page links the HTML twin
        assert f'href="figures/{manifest.parent.name}.html"' in html
        assert (results / "figures" / f"{manifest.parent.name}.html").is_file()
    readme = _doc(results, "figures/fig3_reconstructed.md")
    assert "Description of fig3_reconstructed." in readme
    assert SETUP_READING in readme


SETUP_READING = "found after the fact by the reconstruction search"


def test_metrics_tables_carry_the_numbers_of_metrics_csv(rendered):
    results, _, _, _ = rendered
    section = _doc(results, "figures/fig3_reconstructed.md")
    metrics = pd.read_csv(results / "fig3_reconstructed" / "metrics.csv")
    for _, run in metrics.iterrows():
        row = next(ln for ln in section.splitlines() if ln.startswith(f"| {run.run_id} |"))
        cells = [c.strip() for c in row.strip("|").split("|")]
        assert run.controller in cells
        st = run.settling_time_s
        assert format_value(st, "settling_time_s") in cells
        assert (st == float("inf")) == ("did not settle" in cells)
        assert format_value(run.overshoot_pct, "overshoot_pct") in cells
        assert ("yes" if run.fell else "no") in cells
    # the runs that fell at 76 deg never settle, and say so
    printed = _doc(results, "figures/fig2_as_printed.md")
    assert printed.count("did not settle") >= 3


def test_metrics_only_experiment_has_a_table_and_no_figure(rendered):
    results, _, _, _ = rendered
    section = _doc(results, "figures/bound_sweep.md")
    assert "| run_id | controller |" in section
    assert "![" not in section


def test_claims_table_is_claims_csv_coloured_by_verdict(rendered):
    results, _, _, html = rendered
    claims = pd.read_csv(results / "claims.csv")
    section = _section(_doc(results, "claims.md"), "## Every claim")
    rows = [ln for ln in section.splitlines() if ln.startswith("| ") and "---" not in ln][1:]
    rows = [r for r in rows if not r.startswith("| ✓") and not r.startswith("| ✗")]
    rows = rows[-len(claims) :]  # after the counts: one line per row of claims.csv
    assert len(rows) == len(claims)
    for row, (_, claim) in zip(rows, claims.iterrows(), strict=True):
        for value in (claim.published, claim.verdict, claim.reason):
            assert str(value) in row
        assert format_value(parsed(claim.measured)) in row
    # the claims page holds the full claims table, by statements, ids as hover texts
    html = (results / "claims.html").read_text()
    for claim_id in claims["claim_id"]:
        assert f'title="{claim_id}"' in html
    assert html.count('<tr class="verdict-reproduced">') == 1
    assert '<tr class="verdict-not-reproduced">' in html
    assert '<tr class="verdict-not-applicable">' in html
    assert 'table class="claims sortable"' in html


def test_claims_decided_by_an_experiment_are_shown_next_to_it(rendered):
    results, _, _, _ = rendered
    assert "q_printed_symmetric" in _doc(results, "figures/ts_study.md")
    assert "fig3_ioc_370ms" in _doc(results, "figures/fig3_as_printed.md")


def test_result_sections_compare_published_and_measured_per_setup(rendered):
    _, _, md, _ = rendered
    section = _section(md, "### Fig. 3: IOC against Lyapunov and IDA-PBC")
    # setups as columns by their titles, claims as rows by their statements
    assert "| Claim | Published | Fig3 as printed | Fig3 reconstructed |" in section
    # a measured value in its claim's unit: a settling time in ms, never a bare number
    assert "| 370 ms | ✗ did not settle | ✓ 371 ms |" in section
    assert "Verdict as printed: not reproduced;" in section


def test_deviations_register_renders_every_key(rendered):
    results, _, md, html = rendered
    section = _section(_doc(results, "claims.md"), "## Deviations register")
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
    assert "an extra key" in (results / "claims.html").read_text()
    compact = _section(md, "## Deviations, by consequence")
    assert "| What it changes | Where | Effect | Shown by |" in compact
    assert "| id |" not in compact and "fig2_as_printed" not in compact


def test_reference_comparison_only_where_the_reference_ran(rendered):
    results, _, _, _ = rendered
    for name in ("fig2_as_printed", "fig3_as_printed"):
        section = _section(_doc(results, f"figures/{name}.md"), "#### Continuous-time reference")
        assert "ref_max_abs_dx1" in section
    assert "Continuous-time reference" not in _doc(results, "figures/fig2_small_angle.md")


def test_analysis_tables_figures_and_summary(rendered):
    results, _, _, _ = rendered
    section = _doc(results, "figures/ts_study.md")
    assert "*Observed order of the Euler error.*" in section
    # alt text: the short title; the caption follows the image; paths relative to the folder
    assert "![Discretisation study: order](../ts_study/order.png)\n\n*Error against Ts." in section
    assert "Spec: experiments/ts_study.yaml; rebuild: rwp run experiments/ts_study.yaml." in section
    table = pd.read_csv(results / "ts_study" / "order.csv")
    assert f"| {format_value(table.Ts[1])} | {format_value(table.max_abs_dx1[1])} | 1 |" in section
    assert "| observed_order | 1 |" in section


def test_provenance_per_experiment_and_package_versions(rendered):
    results, _, _, _ = rendered
    section = _section(_doc(results, "provenance.md"), "## Provenance")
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
    figure = (results / "figures" / "fig2_comparison.png").read_bytes()
    docs = _documents(results)
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    shutil.rmtree(copy / "figures")  # drawn again, not read from the cache
    md2, html2 = render_report(copy, experiments)
    assert unescape(md2.read_text()) == md
    assert html2.read_text() == html
    assert (copy / "figures" / "fig2_comparison.png").read_bytes() == figure
    assert _documents(copy) == docs


def test_comparisons_rendered_in_workers_give_the_same_report(rendered, tmp_path):
    results, experiments, md, html = rendered
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    shutil.rmtree(copy / "figures")
    with start_comparisons(copy, jobs=2, experiments_dir=experiments) as pending:
        parallel = pending.result()
    serial = start_comparisons(copy, experiments_dir=experiments).result()
    assert (
        [c.key for c in parallel]
        == [c.key for c in serial]
        == ["key_fig3", "fig2_comparison", "fig3_comparison"]
    )
    assert [c.files for c in parallel] == [c.files for c in serial]
    md2, html2 = render_report(copy, experiments, rendered=parallel)
    assert unescape(md2.read_text()) == md
    assert html2.read_text() == html


def test_missing_optional_inputs_render_as_not_available(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path, claims=False, deviations=False)
    shutil.rmtree(results / "figures", ignore_errors=True)
    md = unescape(render_report(results, experiments)[0].read_text())
    claims_md = _doc(results, "claims.md")
    assert "Not available: results/claims.csv has not been written" in _section(
        claims_md, "## Every claim"
    )
    assert "Not available: experiments/deviations.yaml does not exist" in claims_md
    assert "Not available: results/claims.csv (written by rwp check): no verdict" in md
    assert "## Figures across setups" in md  # with no result section, the figures still show


def test_empty_results_folder_renders(tmp_path):
    md = unescape(render_report(tmp_path, tmp_path)[0].read_text())
    assert "Not available: results/claims.csv (written by rwp check): no verdict" in md
    assert "Not available: results/claims.csv has not been written" in _doc(tmp_path, "claims.md")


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
    parser = markdown_it.MarkdownIt("commonmark").enable("table")
    raw = (results / "REPORT.md").read_text()
    page = parser.render(raw)
    srcs = re.findall(r'<img src="([^"]*)"', page)
    assert len(srcs) == raw.count("![") > 0
    assert all((results / src).is_file() for src in srcs)
    assert page.count("<table>") == raw.count("\n|---")
    # text with Markdown and HTML syntax in a manifest comes out as that text
    readme = parser.render((results / "figures" / "fig3_reconstructed.md").read_text())
    assert "Uses Ts*a*x2 + x1, &lt;b&gt;not markup&lt;/b&gt;, _under_ and [8]." in readme
    assert "<b>not markup</b>" not in readme
    claims = parser.render((results / "claims.md").read_text())
    assert "<th>claim</th>" in claims and "<th>setup</th>" in claims


def test_the_report_writes_nothing_into_experiment_folders(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    folders = [p.parent for p in results.glob("*/manifest.json")]
    before = {f: sorted(p.name for p in f.iterdir()) for f in folders}
    render_report(results, experiments)
    assert {f: sorted(p.name for p in f.iterdir()) for f in folders} == before
    top = sorted(p.name for p in results.iterdir() if p.is_file())
    assert top == [
        "REPORT.md",
        "claims.csv",
        "claims.html",
        "claims.md",
        "provenance.html",
        "provenance.md",
        "report.html",
    ]


def test_only_the_named_experiments_are_reported(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    names = ("fig3_as_printed", "fig3_reconstructed", "ts_study")
    md = render_report(results, experiments, names=names)[0].read_text()
    assert "figures/fig2_as_printed.md" not in md and "figures/fig3_as_printed.md" in md
    assert not (results / "figures" / "fig2_comparison.png").exists()
    assert (results / "figures" / "key_fig3.png").is_file()


def test_the_key_figure_is_drawn_from_the_claims_written_after_it_was_started(tmp_path):
    """The reproduce starts the report's figures before the claims check writes claims.csv:
    the key figure (drawn from claims.csv) must use the claims present at result(), not
    those of an earlier run or none."""
    import shutil

    from rwp.replication import listed_names
    from rwp.report.figures import comparison_digest
    from rwp.report.render import render_report, start_comparisons

    repo = Path(__file__).resolve().parents[1]
    root = tmp_path / "results"
    shutil.copytree(repo / "results", root, ignore=shutil.ignore_patterns(".cache"))
    claims = (root / "claims.csv").read_bytes()
    render_report(root, repo / "experiments")  # the figure cache is current for these claims
    names = listed_names(repo / "experiments")
    pending = start_comparisons(root, 1, repo / "experiments", names=names)
    # the claims check of this run writes other claims (here: one verdict no longer holds)
    (root / "claims.csv").write_bytes(claims.replace(b",reproduced,", b",not reproduced,", 1))
    record = json.loads((root / "claims.inputs.json").read_text(encoding="utf-8"))
    record["outputs"]["claims.csv"] = hashlib.sha256((root / "claims.csv").read_bytes()).hexdigest()
    (root / "claims.inputs.json").write_text(json.dumps(record), encoding="utf-8")  # as it does
    key = next(c for c in pending.result() if c.key == "key_fig3")
    pending.close()
    assert key.digest == comparison_digest(root, "key", repo / "experiments", ("png",), names)


def test_a_claim_row_without_an_experiment_renders(rendered, tmp_path):
    """A not-applicable row may have no experiment (an empty cell, which pandas reads as NaN
    and keeps as NaN through ``astype(str)``): the report still renders, the row listed."""
    results, experiments, _, _ = rendered
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    claims = pd.read_csv(copy / "claims.csv", keep_default_na=False)
    row = claims.index[claims["verdict"] == "not applicable"][0]
    claims.loc[row, "experiment"] = ""
    claims.to_csv(copy / "claims.csv", index=False)
    render_report(copy, experiments)
    claims_md = _doc(copy, "claims.md")
    assert claims.loc[row, "claim_id"] in claims_md


def test_a_measured_value_is_shown_in_its_claims_unit():
    from rwp.report.sections.published import measured_text

    assert measured_text(0.373, "≈ 0.4 s ± 10%") == "373 ms"
    assert measured_text(float("inf"), "≈ 0.37 s ± 10%") == "did not settle"
    assert measured_text(2.9, "> 1 %") == "2.9 %"
    assert measured_text(0.00975, "≤ 0.01 of |x1(0)|") == "0.00975 of |x₁(0)|"
    assert measured_text(float("nan"), "≤ 0.05 of peak") == "—"
    assert measured_text("True", "= True") == "yes"
    assert measured_text(0.284, "= 0.0") == "0.284"  # a share: no unit to add
