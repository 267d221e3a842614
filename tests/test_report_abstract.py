"""The abstract before the verdict box: at most 150 words, every number traced to a result
file (as in the box, :mod:`test_report_verdict`), each beside its printed counterpart, the
headline claim answered, what the data cannot tell said, and a sentence whose file is
absent left out."""

from __future__ import annotations

import shutil
from pathlib import Path

import pandas as pd
import pytest
from test_report_tree import copy_of_tree
from test_report_verdict import REPO_RESULTS, trace, untraced_digits

from rwp.report.names import setup_title, typeset
from rwp.report.render import render_report
from rwp.report.results import load_claim_statements, load_claims, load_experiments
from rwp.report.sections.abstract import IDENTIFIED, MAX_WORDS, abstract_text
from rwp.report.sections.common import Inputs
from rwp.report.sections.verdict import verdict_lines

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"


def _abstract(root: Path, experiments: Path = EXPERIMENTS):
    exps = tuple(load_experiments(root))
    claims = load_claims(root)
    inputs = Inputs(root, exps, claims, None, (), statements=load_claim_statements(experiments))
    return abstract_text(inputs, verdict_lines(root, claims, exps)), exps, claims


def _names(exps, claims) -> tuple[str, ...]:
    titles = [e.title for e in exps]
    return (
        tuple(e.name for e in exps)
        + tuple(claims["claim_id"].astype(str).unique())
        + tuple(setup_title(t) for t in titles)
        + tuple(typeset(t) for t in titles)
    )


def _check(root: Path, experiments: Path = EXPERIMENTS):
    text, exps, claims = _abstract(root, experiments)
    for fact in text.facts:
        assert trace(root, fact) == fact.text, fact
    for sentence in text.sentences:
        assert untraced_digits(sentence, text.facts, _names(exps, claims)) == "", sentence
    assert text.words <= MAX_WORDS, text.words
    return text


needs_results = pytest.mark.skipif(
    not (REPO_RESULTS / "claims.csv").is_file(), reason="no committed results"
)


@needs_results
def test_every_number_of_the_abstract_is_traced_on_the_committed_results():
    text = _check(REPO_RESULTS)
    assert 3 <= len(text.sentences) <= 5
    first, headline, identified, *rest = text.sentences
    assert first.startswith("As printed, the paper does not replicate: it starts the bar at")
    assert "every printed run falls" in first
    # the headline claim, answered in the readings and beside its printed lead
    assert "The headline claim" in headline and "holds in no reading" in headline
    assert "where all three settle" in headline
    # the identified set beside the printed b·U and start, and what the data cannot tell
    assert "times the printed" in identified and "b·U" in identified
    assert "from 76°" in identified and "cannot split b·U between b and the bound" in identified
    assert IDENTIFIED in {f.source for f in text.facts}
    derived = {f.derived[0] for f in text.facts if f.derived}
    assert {"product", "ratio", "published", "ms"} <= derived
    assert any(s.startswith("Lemmas 1–2") for s in rest)


@needs_results
def test_a_typed_number_fails_the_trace():
    text, exps, claims = _abstract(REPO_RESULTS)
    typed = text.sentences[2].replace("times the printed", "times the printed 10.9, or")
    assert untraced_digits(text.sentences[2], text.facts, _names(exps, claims)) == ""
    assert untraced_digits(typed, text.facts, _names(exps, claims)) != ""


@needs_results
def test_a_wrong_derived_number_fails_the_trace(tmp_path):
    """A ratio traced from its operands: change the printed b and the trace disagrees."""
    text, *_ = _abstract(REPO_RESULTS)
    ratio = next(f for f in text.facts if f.derived and f.derived[0] == "ratio")
    copy = tmp_path / "results"
    shutil.copytree(REPO_RESULTS, copy, ignore=shutil.ignore_patterns("*.png", ".cache"))
    printed = next(o for o in ratio.derived[1] if o.column == "b")
    metrics = pd.read_csv(copy / printed.source)
    metrics["b"] = metrics["b"] * 2
    metrics.to_csv(copy / printed.source, index=False)
    assert trace(REPO_RESULTS, ratio) == ratio.text
    assert trace(copy, ratio) != ratio.text


@needs_results
def test_an_abstract_past_its_word_limit_fails_the_check(monkeypatch):
    import rwp.report.sections.abstract as module

    text, *_ = _abstract(REPO_RESULTS)
    room = MAX_WORDS - text.words
    monkeypatch.setattr(module, "_theory", lambda read, lines: "word " * (room + 60) + ".")
    with pytest.raises(AssertionError):
        _check(REPO_RESULTS)


@needs_results
def test_the_abstract_comes_first_in_the_report(tmp_path):
    copy = tmp_path / "results"
    shutil.copytree(REPO_RESULTS, copy, ignore=shutil.ignore_patterns(".cache"))
    md = render_report(copy, EXPERIMENTS)[0].read_text()
    blocks = [b for b in md.split("\n\n") if b.strip()]
    assert blocks[2].startswith("**Abstract.** As printed")
    assert len(blocks[2].split()) <= MAX_WORDS + 1  # "**Abstract.**" is its label


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    return copy_of_tree(tmp_path_factory, tmp_path_factory.mktemp("abstract"))


def test_the_small_tree_has_a_traced_abstract(tree):
    results, experiments = tree
    text = _check(results, experiments)
    assert text.sentences and text.sentences[0].startswith("As printed")


def test_absent_files_leave_their_sentences_out(tree, tmp_path):
    results, experiments = tree
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    shutil.rmtree(copy / "search", ignore_errors=True)
    text = _check(copy, experiments)
    assert not any(s.startswith("The best settings") for s in text.sentences)
    assert text.sentences and text.sentences[0].startswith("As printed")


def _identified(root: Path) -> str:
    text, *_ = _abstract(root)
    return next(s for s in text.sentences if s.startswith("The best settings"))


@needs_results
def _write_identified(copy: Path, doc: dict) -> None:
    """Write an edited identified_set.json and its digest into the search's manifest (the
    report reads only files whose digest the manifest records)."""
    import hashlib
    import json

    data = json.dumps(doc).encode()
    (copy / IDENTIFIED).write_bytes(data)
    manifest_path = copy / "search" / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["files"][Path(IDENTIFIED).name] = hashlib.sha256(data).hexdigest()
    manifest_path.write_text(json.dumps(manifest, indent=2))


def test_the_identified_sentence_follows_the_identified_set(tmp_path):
    """Its ranges are the measured edges of identified_set.json at the best score; the
    printed start's b·U is the level below's where none ties at the best; the split of
    b·U is said not told only as the best guess's re-scored readings support it."""
    import json

    copy = tmp_path / "results"
    shutil.copytree(REPO_RESULTS, copy, ignore=shutil.ignore_patterns("*.png", ".cache"))
    doc = json.loads((copy / IDENTIFIED).read_text())
    bu = doc["edges"]["b_times_U"]
    sentence = _identified(copy)
    assert f"of {bu['lo']:.3g}–{bu['hi']:.3g} rad/s²" in sentence
    # a tie at the printed start at the best level is said at that level, not "at most"
    at76 = next(c for c in doc["level_below"]["conditional"] if c["parameter"] == "b_times_U")
    doc["conditional"][0] = {**at76, "given": doc["conditional"][0]["given"]}
    _write_identified(copy, doc)
    assert f"from 76°, {doc['level']} hold" in _identified(copy)
    # no setting at the printed start ties at either level: nothing said of it
    doc["conditional"][0]["ties"] = False
    for c in doc["level_below"]["conditional"]:
        c["ties"] = False
    _write_identified(copy, doc)
    assert "from 76°" not in _identified(copy)
    # the readings at the printed b with the guess's weights tie: the split is not told at all
    for r in doc["best_guess"]["readings"]:
        r["ties"] = True
    _write_identified(copy, doc)
    assert _identified(copy).endswith("cannot split b·U between b and the bound.")
    # no reading at the printed b ties: nothing said of the split
    for r in doc["best_guess"]["readings"]:
        r["ties"] = r["b"] != 1.08 and r["ties"]
    _write_identified(copy, doc)
    assert "cannot split" not in _identified(copy)
