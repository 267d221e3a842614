"""The 30-second summary before the verdict box: every number in it is traced to a result
file (as in the box, :mod:`test_report_verdict`), a sentence whose file is absent is left
out, and the files the search room writes (region.json, identifiability.csv,
best_guess.json) are quoted where present."""

from __future__ import annotations

import json
import shutil
from pathlib import Path

import pandas as pd
import pytest
from test_report_tree import copy_of_tree, write_manifest
from test_report_verdict import REPO_RESULTS, trace, untraced_digits

from rwp.report.names import setup_title, typeset
from rwp.report.render import render_report
from rwp.report.results import load_claim_statements, load_claims, load_experiments
from rwp.report.sections.common import Inputs
from rwp.report.sections.limits import limits_line
from rwp.report.sections.summary import summary_text
from rwp.report.sections.verdict import verdict_lines

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _summary(root: Path, experiments: Path = EXPERIMENTS):
    exps = tuple(load_experiments(root))
    claims = load_claims(root)
    inputs = Inputs(root, exps, claims, None, (), statements=load_claim_statements(experiments))
    lines = verdict_lines(root, claims, exps)
    return summary_text(inputs, lines, limits_line(root)), exps, claims


def _names(exps, claims) -> tuple[str, ...]:
    titles = [e.title for e in exps]
    return (
        tuple(e.name for e in exps)
        + tuple(claims["claim_id"].astype(str).unique())
        + tuple(setup_title(t) for t in titles)
        + tuple(typeset(t) for t in titles)
    )


def _check(root: Path, experiments: Path = EXPERIMENTS) -> tuple[str, ...]:
    text, exps, claims = _summary(root, experiments)
    for fact in text.facts:
        assert trace(root, fact) == fact.text, fact
    for sentence in text.sentences:
        assert untraced_digits(sentence, text.facts, _names(exps, claims)) == "", sentence
    return text.sentences


def test_every_number_of_the_summary_is_traced_on_the_committed_results():
    if not (REPO_RESULTS / "claims.csv").is_file():
        pytest.skip("no committed results")
    sentences = _check(REPO_RESULTS)
    assert 3 <= len(sentences) <= 5
    assert sentences[0].startswith("As printed, the paper does not replicate: x₁(0) = 76°")
    assert "every run of the printed setups" in sentences[0]
    assert any(s.startswith("The theory fails as printed") for s in sentences)
    assert any(s.startswith("Beyond the paper") for s in sentences)


def test_a_typed_number_fails_the_trace():
    if not (REPO_RESULTS / "claims.csv").is_file():
        pytest.skip("no committed results")
    text, exps, claims = _summary(REPO_RESULTS)
    typed = text.sentences[0] + " The holding limit is 7.9 degrees."
    assert untraced_digits(text.sentences[0], text.facts, _names(exps, claims)) == ""
    assert untraced_digits(typed, text.facts, _names(exps, claims)) != ""


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    return copy_of_tree(tmp_path_factory, tmp_path_factory.mktemp("summary"))


def test_the_search_rooms_files_are_quoted_where_present(tree, tmp_path):
    results, experiments = tree
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    (copy / "search").mkdir(exist_ok=True)
    region = {
        "joint_points": 107,
        "fig2_points": 378,
        "fig3_points": 95,
        "observables": 13,
        "ranges": {"x1_0_deg": [44.0, 179.0], "b_times_U": [550.0, 918.0]},
    }
    (copy / "search" / "region.json").write_text(json.dumps(region))
    pd.DataFrame(
        {
            "parameter": ["x1_0_deg", "b_times_U"],
            "unit": ["deg", ""],
            "lo": [44.0, 550.0],
            "hi": [179.0, 918.0],
            "best": [75.0, ""],
            "closed": [False, True],
            "bound": ["physical domain", "closed"],
            "note": ["x1(0) is not identified.", "Only b U is identified."],
        }
    ).to_csv(copy / "search" / "identifiability.csv", index=False)
    guess = {
        "found_after_the_fact": True,
        "points": [
            {
                "name": "q21",
                "statement": "q21 = 30e6 in Fig. 3, not the appendix's 32e6.",
                "value": 30e6,
                "lo": 25e6,
                "hi": 30e6,
                "unit": "",
                "evidence": "The joint region holds q21 25e6 to 30e6 only.",
            }
        ],
    }
    (copy / "search" / "best_guess.json").write_text(json.dumps(guess))
    # the report quotes digested outputs only: the folder's manifest, as a run writes it
    write_manifest(copy / "search", {"name": "search", "title": "search", "kind": "analysis"})
    sentences = _check(copy, experiments)
    figures = next(s for s in sentences if s.startswith("The figures are reproduced"))
    assert "107 grid points tie for the best score over the 13 observables" in figures
    assert "b·U 550–918" in figures
    assert "b·U 550–918 (closed)" in figures
    assert "leave x₁(0) (44–179, up to the physical limit) free" in figures
    assert "q21 = 3 × 10⁷ in Fig. 3, not the appendix's (tied 2.5 × 10⁷ to 3 × 10⁷)" in figures
    md = render_report(copy, experiments)[0].read_text()
    assert figures.split(":")[0] in md


def test_absent_files_leave_their_sentences_out(tree, tmp_path):
    results, experiments = tree
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    shutil.rmtree(copy / "search", ignore_errors=True)
    shutil.rmtree(copy / "limits", ignore_errors=True)
    sentences = _check(copy, experiments)
    assert not any(s.startswith(("The figures", "Beyond the paper")) for s in sentences)
    assert sentences and sentences[0].startswith("As printed")
