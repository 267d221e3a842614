"""The "which setup reproduces which claim" matrix, built from a claims.csv written here."""

from __future__ import annotations

import re

import pandas as pd
import pytest
from test_report_render import _section, unescape
from test_report_tree import copy_of_tree

from rwp.report.render import render_report
from rwp.report.results import ReportInputError, load_claim_statements
from rwp.report.sections import claims_matrix, matrix_sentences

COLUMNS = ["claim_id", "setup", "experiment", "published", "measured", "verdict", "reason"]

#: A claims.csv: two simulation claims over printed, reading and reconstructed experiments,
#: an analysis claim over two cases of one analysis, one claim not in claims.yaml.
ROWS = [
    (
        "fig3_ioc_settles",
        "as_printed",
        "fig3_as_printed",
        "≈ 0.37 s",
        "inf",
        "not reproduced",
        "fell",
    ),
    ("fig3_ioc_settles", "reading", "fig3_small", "≈ 0.37 s", "0.35", "reproduced", "within"),
    (
        "fig3_ioc_settles",
        "reconstructed",
        "fig3_reconstructed",
        "≈ 0.37 s",
        "0.37",
        "reproduced",
        "ok",
    ),
    ("fig3_no_overshoot", "as_printed", "fig3_as_printed", "≤ 1 %", "0", "not applicable", "n/a"),
    ("fig3_no_overshoot", "reading", "fig3_small", "≤ 1 %", "3", "not reproduced", "outside"),
    ("lemma2", "as_printed", "theory:printed", "true", "False", "not reproduced", "rises"),
    ("lemma2", "reading", "theory:stabilised", "true", "False", "not reproduced", "rises"),
    ("extra_claim", "reading", "fig3_small", "> 0", "1", "reproduced", "ok"),
]
STATEMENTS = {
    "fig3_ioc_settles": "The IOC settles in about 370 ms.",
    "lemma2": "V decreases.",
    "fig3_no_overshoot": "No overshoot.",
    "never_checked": "A claim no experiment evaluates.",
}
KINDS = {
    "fig3_as_printed": "simulation",
    "fig3_small": "simulation",
    "fig3_reconstructed": "simulation",
    "theory": "analysis",
}
ORDER = ["fig3_as_printed", "fig3_small", "fig3_reconstructed", "theory"]


@pytest.fixture
def claims() -> pd.DataFrame:
    return pd.DataFrame(ROWS, columns=COLUMNS)


def test_rows_follow_claims_yaml_then_claims_only_in_the_csv(claims):
    matrix = claims_matrix(claims, STATEMENTS, KINDS, ORDER)
    assert [cid for cid, _ in matrix.claims] == [
        "fig3_ioc_settles",
        "lemma2",
        "fig3_no_overshoot",
        "never_checked",
        "extra_claim",
    ]
    assert dict(matrix.claims)["lemma2"] == "V decreases."
    assert dict(matrix.claims)["extra_claim"] == ""


def test_columns_grouped_printed_readings_reconstructed_analyses(claims):
    matrix = claims_matrix(claims, STATEMENTS, KINDS, ORDER)
    assert matrix.columns == (
        "fig3_as_printed",
        "fig3_small",
        "fig3_reconstructed",
        "theory:printed",
        "theory:stabilised",
    )
    assert matrix.groups == (("printed", 1), ("readings", 1), ("reconstructed", 1), ("analyses", 2))
    assert matrix.group_columns()["analyses"] == ("theory:printed", "theory:stabilised")


def test_every_cell_is_the_verdict_of_its_row_and_the_rest_blank(claims):
    matrix = claims_matrix(claims, STATEMENTS, KINDS, ORDER)
    for cid, _, exp, _, _, verdict, reason in ROWS:
        assert matrix.verdicts[(cid, exp)] == verdict
        assert matrix.reasons[(cid, exp)] == reason
    assert len(matrix.verdicts) == len(ROWS)  # no cell invented: the others are not evaluated
    assert ("never_checked", "fig3_small") not in matrix.verdicts


def test_without_manifests_simulations_group_by_setup(claims):
    matrix = claims_matrix(claims)  # no kinds: theory:* group by their setups
    groups = dict(matrix.groups)
    assert groups == {"printed": 2, "readings": 2, "reconstructed": 1}


def test_sentences_count_the_rows_of_each_group(claims):
    matrix = claims_matrix(claims, STATEMENTS, KINDS, ORDER)
    sentences = matrix_sentences(matrix)
    assert len(sentences) == 5  # four groups and the claims reproduced nowhere
    names = {"printed": "As printed", "readings": "Readings", "analyses": "Analyses"}
    groups = {"fig3_as_printed": "printed", "fig3_small": "readings"}
    frame = claims.assign(
        group=[
            groups.get(e, "analyses" if ":" in e else "reconstructed") for e in claims.experiment
        ]
    )
    for group, name in names.items():
        rows = frame[frame.group == group]
        sentence = next(s for s in sentences if s.startswith(name + " ("))
        counts = rows.verdict.value_counts()
        assert f"of {len(rows)} evaluations, {counts.get('reproduced', 0)} reproduced" in sentence
        for verdict in ("not reproduced", "not applicable"):
            if verdict in counts:
                assert f"{counts[verdict]} {verdict}" in sentence
        held = rows[rows.verdict == "reproduced"].claim_id.nunique()
        assert f"{held} of the {rows.claim_id.nunique()} claims evaluated" in sentence
    assert (
        sentences[-1]
        == "Reproduced by no setup (2 of 4 claims evaluated): lemma2, fig3_no_overshoot."
    )


CLAIM_YAML = """\
claims:
  - id: {id}
    where: {{section: "Fig. 3", quote: "a quote"}}
    statement: "{statement}"
    source: {{kind: metrics}}
    measure: {{select: {{column: settling_time_s}}}}
    compare: {{op: approx, value: 0.37, rel: 0.1}}
    tolerance_note: "about: 10 %"
"""


def _tree_with_claims_yaml(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    statement = "The IOC settles in about 370 ms (Fig. 3)."
    (experiments / "claims.yaml").write_text(
        CLAIM_YAML.format(id="fig3_ioc_370ms", statement=statement)
    )
    return results, experiments, statement


def test_claims_file_shows_the_matrix_first(tmp_path_factory, tmp_path):
    results, experiments, statement = _tree_with_claims_yaml(tmp_path_factory, tmp_path)
    _, html_path = render_report(results, experiments)
    md, html = unescape((results / "claims.md").read_text()), (results / "claims.html").read_text()
    headings = re.findall(r"^## (.*)$", md, re.MULTILINE)
    assert headings == [
        "Which setup reproduces which claim",
        "Every claim",
        "Terms",
        "Deviations register",
    ]
    section = _section(md, "## Which setup reproduces which claim")
    lines = [ln for ln in section.splitlines() if ln.startswith("|")]
    # claims by their statements (the id where none), setups by their titles (with their
    # figure where they name one, "Fig. 3 · ...")
    assert lines[0] == "| claim | Fig3 as printed | Fig3 reconstructed | Discretisation study |"
    assert lines[2] == "|  | printed | reconstructed | analyses |"
    assert lines[3] == f"| {statement} | ✗ | ✓ |  |"
    assert lines[4] == "| q_printed_symmetric |  |  | – |"
    assert "✓ reproduced · ✗ not reproduced · – not applicable · blank: not evaluated" in section
    assert "As printed (1 experiment): of 1 evaluations, 0 reproduced, 1 not reproduced;" in section
    # HTML: group headings over the columns, cells coloured by verdict with the reason on hover
    assert '<tr class="groups"><th></th><th>printed</th>' in html
    assert (
        '<td class="verdict-reproduced" title="fig3_reconstructed: reproduced — within 10 %">✓</td>'
        in html
    )
    assert '<td class="verdict-not-applicable"' in html
    assert 'table class="claims-matrix"' in html


def test_figure_alt_text_is_the_short_title(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    md_path, html_path = render_report(results, experiments)
    md, html = md_path.read_text(), html_path.read_text()
    assert "![Fig. 2 across setups](figures/fig2_comparison.png)" in md
    readme = (results / "figures" / "fig3_reconstructed.md").read_text()
    assert "![Fig3 reconstructed: wheel speed](../fig3_reconstructed/wheel_speed.png)" in readme
    alts = re.findall(r'<img [^>]*alt="([^"]*)"', html)
    assert "Fig. 3 across setups" in alts
    assert "Fig. 3 as printed (left) and the setup reproducing most of it (right)" in alts
    assert all(len(alt) < 70 for alt in alts)
    captions = re.findall(r"<figcaption>(.*?)</figcaption>", html, re.DOTALL)
    assert len(captions) == len(alts) and not set(alts) & set(captions)


def test_a_malformed_claims_yaml_names_the_file(tmp_path_factory, tmp_path):
    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    (experiments / "claims.yaml").write_text("claims:\n  - id: x\n")
    with pytest.raises(ReportInputError, match=r"claims\.yaml"):
        render_report(results, experiments)
    assert not (results / "REPORT.md").exists()
    assert load_claim_statements(tmp_path / "nowhere") is None


def test_claims_beyond_the_paper_are_counted_apart(tmp_path_factory, tmp_path):
    results, experiments, _ = _tree_with_claims_yaml(tmp_path_factory, tmp_path)
    claims = pd.read_csv(results / "claims.csv")
    claims["beyond_paper"] = [i == 0 for i in range(len(claims))]
    claims.to_csv(results / "claims.csv", index=False)
    render_report(results, experiments)
    section = _section(
        unescape((results / "claims.md").read_text()), "## Which setup reproduces which claim"
    )
    verdict = str(claims.loc[0, "verdict"])
    ok = 1 if verdict == "reproduced" else 0
    assert (
        f"Beyond the paper, counted apart from the totals above: 1 evaluations, {ok} reproduced."
        in section
    )
    total = sum(int(m) for m in re.findall(r"of (\d+) evaluations", section))
    assert total == len(claims) - 1  # the group sentences count the paper's own rows only
    counts = _section(unescape((results / "claims.md").read_text()), "## Every claim")
    assert "beyond the paper" in counts.splitlines()[2] or "beyond the paper" in counts
