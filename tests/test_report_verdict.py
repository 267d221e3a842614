"""The verdict box: verdicts as printed, and every number in it traced to a result file.

Each number of a line is a :class:`rwp.report.sections.reader.Fact`; the test reads it back from
file independently of the reader (pandas / json here) and then checks that, with the facts
taken out, no digit is left in the line's text except in fixed labels (``Fig. 3``,
``eq. (33)``, ``x₁(0)``): a number typed into a sentence fails it.
"""

from __future__ import annotations

import hashlib
import json
import math
import re
import shutil
from pathlib import Path

import pandas as pd
import pytest
from test_report_tree import copy_of_tree, write_manifest

from rwp.report.formatting import format_value
from rwp.report.names import setup_title, typeset
from rwp.report.render import render_report
from rwp.report.results import ReportInputError, load_claims, load_experiments
from rwp.report.sections.limits import limits_line
from rwp.report.sections.reader import Fact
from rwp.report.sections.verdict import (
    NOT_APPLICABLE,
    NOT_EVALUATED,
    NOT_REPRODUCED,
    PUBLISHED,
    REPRODUCED,
    verdict_as_printed,
    verdict_lines,
)

REPO_RESULTS = Path(__file__).resolve().parents[1] / "results"
#: Fixed labels that hold digits but no measured number.
LABELS = re.compile(
    r"q(?:11|12|21|22)|x[₁₂]\(0\)|x₀|eq\. \(\d+\)|inequality \(\d+\)|Figs?\. \d( and \d)?"
    r"|Lemmas? \d(?:–\d)?|ref\. \[\d\]"
)


def _number(text: str):
    try:
        return float(text)
    except ValueError:
        return text


def _raw(root: Path, fact: Fact):
    """The raw value of an operand of a derived fact, read again from its file."""
    path = root / fact.source
    if fact.key:
        value = json.loads(path.read_text())
        for part in fact.key:
            value = value[part]
        return value
    return _number(pd.read_csv(path)[fact.column].iloc[fact.row])


#: A derived fact's operation, written again here: product, ratio (the first over the
#: others), seconds to ms, the first number of a claim's published text.
OPS = {
    "product": lambda v: math.prod(float(x) for x in v),
    "ratio": lambda v: float(v[0]) / math.prod(float(x) for x in v[1:]),
    "ms": lambda v: float(v[0]) * 1000,
    "published": lambda v: float(re.search(r"\d+(?:\.\d+)?", str(v[0])).group()),
}


def trace(root: Path, fact: Fact) -> str:
    """The fact's value read again from its file, formatted as the report prints it (a
    derived fact: its operation on its operands' raw values, each read again)."""
    if fact.derived:
        op, operands = fact.derived
        return format_value(OPS[op]([_raw(root, o) for o in operands]), "", fact.unit)
    path = root / fact.source
    if fact.key:
        value = json.loads(path.read_text())
        for part in fact.key:
            value = value[part]
        column = next((k for k in reversed(fact.key) if isinstance(k, str)), "")
        return format_value(value, column, fact.unit)
    frame = pd.read_csv(path)
    if fact.row is not None:
        return format_value(_number(frame[fact.column].iloc[fact.row]), fact.column, fact.unit)
    mask = pd.Series(True, index=frame.index)
    for column, values in fact.where:
        mask &= frame[column].astype(str).isin(values)
    return str(int(mask.sum()))


def untraced_digits(text: str, facts: tuple[Fact, ...], names: tuple[str, ...] = ()) -> str:
    """``text`` without its facts' texts, the names of experiments and claims (``names``,
    e.g. ``fig2_bound85``) and fixed labels; what is left must hold no digit. Long facts
    (a sentence of a file) go first, short ones (a count) last, so a count never eats a
    digit of a label such as ``q21``."""
    ordered = sorted(facts, key=lambda f: -len(f.text))
    for fact in (f for f in ordered if len(f.text) > 12):
        text = text.replace(fact.text, "")
    for name in sorted(names, key=len, reverse=True):
        if re.fullmatch(r"\w+", name):
            text = re.sub(rf"\b{re.escape(name)}\b", "", text)
        else:  # a title: "|u| ≤ 85"
            text = text.replace(name, "")
    text = LABELS.sub("", text)
    for fact in ordered:
        text = text.replace(fact.text, "")
    return re.sub(r"[^0-9]", "", text)


def _lines(root: Path):
    return verdict_lines(root, load_claims(root), load_experiments(root))


@pytest.fixture(scope="module")
def tree(tmp_path_factory):
    return copy_of_tree(tmp_path_factory, tmp_path_factory.mktemp("verdict"))


def _check_traced(root: Path) -> int:
    lines = _lines(root)
    assert lines
    claims = pd.read_csv(root / "claims.csv")
    names = tuple(p.parent.name for p in root.glob("*/manifest.json")) + tuple(
        claims["claim_id"].astype(str).unique()
    )
    titles = [json.loads(p.read_text())["title"] for p in root.glob("*/manifest.json")]
    names += tuple(setup_title(t) for t in titles) + tuple(typeset(t) for t in titles)
    checked = 0
    for line in lines:
        for fact in line.facts:
            assert trace(root, fact) == fact.text, fact
            checked += 1
        text = f"{line.cause} {line.reproduces}"
        assert untraced_digits(text, line.facts, names) == "", (line.result.key, text)
    return checked


def test_every_number_of_the_box_is_read_from_a_result_file(tree):
    results, _ = tree
    assert _check_traced(results) > 0


@pytest.mark.skipif(not (REPO_RESULTS / "claims.csv").is_file(), reason="no committed results")
def test_every_number_of_the_box_is_traced_on_the_committed_results():
    lines = _lines(REPO_RESULTS)
    assert {line.result.key for line in lines} >= {"appendix", "fig2", "fig3", "stability"}
    assert _check_traced(REPO_RESULTS) > 20


def test_a_typed_number_is_caught():
    fact = Fact("7.918", "x/metrics.csv", "holding_limit_deg", 0)
    assert untraced_digits("limit 7.918° at Fig. 3 and eq. (33)", (fact,)) == ""
    assert untraced_digits("limit 7.9° (typed)", (fact,)) == "79"


def test_a_changed_result_file_changes_the_box(tree, tmp_path):
    results, _ = tree
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    metrics = pd.read_csv(copy / "fig3_as_printed" / "metrics.csv")
    metrics["holding_limit_deg"] = 12.5
    metrics.to_csv(copy / "fig3_as_printed" / "metrics.csv", index=False)
    # an edited file is refused until its manifest records it (as a run would)
    with pytest.raises(ReportInputError, match="metrics.csv: changed since it was written"):
        _lines(copy)
    manifest_path = copy / "fig3_as_printed" / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["files"]["metrics.csv"] = hashlib.sha256(
        (copy / "fig3_as_printed" / "metrics.csv").read_bytes()
    ).hexdigest()
    manifest_path.write_text(json.dumps(manifest))
    line = next(ln for ln in _lines(copy) if ln.result.key == "fig3")
    assert "holding limit asin(b·U/a) = 12.5°" in line.cause
    assert _check_traced(copy) > 0


def test_the_fig3_line_of_the_tree(tree):
    results, _ = tree
    line = next(ln for ln in _lines(results) if ln.result.key == "fig3")
    assert line.verdict == NOT_REPRODUCED
    assert "x₁(0) = 76° lies beyond the holding limit" in line.cause
    assert "reproduces 1 of 1 claims" in line.reproduces


def _claims(*rows):
    return pd.DataFrame(rows, columns=["claim_id", "setup", "experiment", "verdict"])


@pytest.mark.parametrize(
    ("verdicts", "expected"),
    [
        ((REPRODUCED, REPRODUCED), REPRODUCED),
        ((REPRODUCED, NOT_APPLICABLE), REPRODUCED),
        ((REPRODUCED, NOT_REPRODUCED), NOT_REPRODUCED),
        ((NOT_APPLICABLE, NOT_APPLICABLE), NOT_APPLICABLE),
        ((REPRODUCED, "mixed"), NOT_REPRODUCED),
    ],
)
def test_verdict_as_printed_follows_the_rescience_words(verdicts, expected):
    fig3 = next(r for r in PUBLISHED if r.key == "fig3")
    claims = _claims(
        *(("fig3_x", "as_printed", "e", v) for v in verdicts),
        ("fig3_y", "reconstructed", "r", NOT_REPRODUCED),  # other setups do not count
        ("fig2_z", "as_printed", "e", NOT_REPRODUCED),  # other results do not count
    )
    assert verdict_as_printed(claims, fig3) == expected


def test_a_result_without_an_as_printed_row_is_not_evaluated():
    fig3 = next(r for r in PUBLISHED if r.key == "fig3")
    assert verdict_as_printed(_claims(("fig3_x", "reading", "e", REPRODUCED)), fig3) == (
        NOT_EVALUATED
    )
    assert verdict_as_printed(None, fig3) == NOT_EVALUATED


def test_the_box_comes_first_in_both_renderings(tree, tmp_path):
    results, experiments = tree
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    md_path, html_path = render_report(copy, experiments)
    md, html = md_path.read_text(), html_path.read_text()
    blocks = [b for b in md.split("\n\n") if b.strip()]
    assert blocks[0].startswith("# ")  # title, the paper, the summary, then the box
    assert blocks[2].startswith("**Abstract.** As printed, the paper does not replicate")
    assert blocks[3].startswith("| Published result | Verdict as printed | Measured cause |")
    assert "| **Fig. 3: IOC against Lyapunov and IDA-PBC** | **✗ not reproduced** |" in blocks[3]
    body = html[html.index("<body>") :]
    assert (
        body.index('class="summary"')
        < body.index('class="verdict-box"')
        < min(body.index(tag) for tag in ("<h2", "<table", "<nav", "<figure"))
    )


def test_fragile_and_same_everywhere_claims_are_flagged(tree, tmp_path):
    results, experiments = tree
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    claims = pd.read_csv(copy / "claims.csv")
    claims["robustness"] = ["robust", "fragile", ""]
    claims["flipped_by"] = ["", "band 1 %", ""]
    claims["discriminating"] = [True, True, False]
    claims["margin"] = [float("nan"), 0.9, float("nan")]
    claims.to_csv(copy / "claims.csv", index=False)
    md = render_report(copy, experiments)[0].read_text()
    section = md[md.index("### Fig. 3") :]
    section = section[: section.index("\n### ")]
    assert "| 370 ms | ✗ did not settle | ✓ 371 ms ⚠ |" in section  # claims by statements
    assert "⚠ Fragile: 1 of 2 verdicts flip" in section
    lemma = md[md.index("### Lemma 1") :]
    assert re.search(r"\| [^|]* ° \|", lemma)  # the non-discriminating mark
    full = (copy / "claims.md").read_text()
    assert "| margin | robustness | flipped_by | reason |" in full
    fig3 = next(ln for ln in _lines(copy) if ln.result.key == "fig3")
    assert "reproduces 1 of 1 claims, 1 of them fragile" in fig3.reproduces
    assert _check_traced(copy) > 0


REGION = {
    "rank1_setup": {"setup_x1_0_deg": 75.0, "setup_u_bound": 85.0},
    "region": {
        "joint": {
            "best_score": 11,
            "n_observables": 13,
            "n_ties": 40,
            "ranges": {"x1_0_deg": [79.0, 79.0], "u_bound": [80.0, 85.0]},
        },
        "fig3": {
            "best_score": 8,
            "n_observables": 9,
            "n_ties": 72,
            "ranges": {
                "x1_0_deg": [70.0, 80.0],
                "u_bound": [80.0, 90.0],
                "u_bound_unsaturated_in_ties": False,
            },
        },
        "plausibility": {
            "max_peak_abs_u": 85.0,
            "printed_bound": 10.0,
            "max_abs_final_wheel_speed_rpm": 36054.2,
        },
    },
}
LIMITS = {
    "headline_experiment": "fig3_x0_7p6deg",
    "headline_controller": "IOC",
    "headline_settling_s": 0.468,
    "headline_band_limit_s": 0.331,
    "headline_ratio_to_band_limit": 1.41389,
    "printed_x1_0_deg": 76.0,
    "printed_u_bound": 10.0,
    "printed_holding_limit_deg": 7.917964428,
    "printed_band_limit_s": 0.912,
    "printed_upright_by_admissible_controller": True,
    "printed_swing_settling_s": 1.351,
    "printed_swing_peak_wheel_speed_rpm": 41234.5,
    "printed_optimal_max_abs_x1_deg": 295.6,
    "roa_u_bound": 10.0,
    "roa_possible_fraction_lower": 0.9047619,
    "roa_paper_law_fraction": 0.009523809524,
}


def _with_analyses(results: Path, tmp_path: Path) -> Path:
    copy = tmp_path / "results"
    shutil.copytree(results, copy)
    (copy / "search").mkdir()
    (copy / "search" / "summary.json").write_text(json.dumps(REGION))
    (copy / "limits").mkdir()
    (copy / "limits" / "summary.json").write_text(json.dumps(LIMITS))
    pd.DataFrame(
        {"experiment": ["fig3_x0_7p6deg"], "u_bound": [10.0], "band_limit_s": [0.331]}
    ).to_csv(copy / "limits" / "limits.csv", index=False)
    pd.DataFrame(
        {
            "experiment": ["fig3_x0_7p6deg"] * 3,
            "controller": ["IOC", "Lyapunov", "NMPC"],
            "ratio_to_band_limit": [1.41389, 1.4, None],
        }
    ).to_csv(copy / "limits" / "ratios.csv", index=False)
    for name in ("search", "limits"):  # the report reads digested outputs only
        write_manifest(copy / name, {"name": name, "title": name, "kind": "analysis"})
    return copy


def test_the_search_region_and_the_limits_line_are_read_and_traced(tree, tmp_path):
    results, experiments = tree
    copy = _with_analyses(results, tmp_path)
    fig3 = next(ln for ln in _lines(copy) if ln.result.key == "fig3")
    # the search's region is stated once, in its own section: the box refers to it
    assert "(the search: What the data can and cannot tell)" in (
        fig3.reproduces
    )
    assert "grid points" not in fig3.reproduces
    line = limits_line(copy)
    assert line is not None and line.verdict == "possible only by a swing-up"
    assert "fig3_x0_7p6deg: 331 ms; the paper's IOC takes 468 ms (1.41 times" in line.cause
    assert "beyond the holding limit 7.92°" in line.reproduces
    assert "at |u| ≤ 10, at least 90.5 % can be brought upright" in line.cause
    assert "the paper's law brings 0.952 %" in line.cause
    assert "(through the hanging position, |x₁| up to 296°)" in line.reproduces
    assert "settles in 1.35 s with the wheel peaking at 41,230 rpm" in line.reproduces
    names = ("fig3_x0_7p6deg",)
    for fact in line.facts:
        assert trace(copy, fact) == fact.text
    assert untraced_digits(f"{line.cause} {line.reproduces}", line.facts, names) == ""
    assert _check_traced(copy) > 0
    md = render_report(copy, experiments)[0].read_text()
    box = md.split("\n\n")[3]
    assert "| **Physical limits (beyond the paper)** | **possible only by a swing-up** |" in box
    section = md[md.index("### Physical limits") :]
    assert "| 10 | 331 ms | 1.41 | 1.4 | did not settle |" in section


def test_no_limits_files_no_limits_line(tree):
    results, _ = tree
    assert limits_line(results) is None


def _claims_with_interface_columns(tmp_path: Path, extra_beyond: bool) -> Path:
    """The committed claims.csv with the columns and rows the claims room adds (interfaces
    item 2): ``beyond_paper``, ``printed_ts_sensitive`` and the rows that measure the lemmas
    themselves."""
    root = tmp_path / "results"
    root.mkdir(parents=True)
    claims = pd.read_csv(REPO_RESULTS / "claims.csv", dtype={"measured": str})
    claims["beyond_paper"] = claims["claim_id"] == "printed_setup_upright_possible"
    claims["printed_ts_sensitive"] = ""
    claims.loc[claims.index[:2], "printed_ts_sensitive"] = "True"
    claims.loc[claims.index[2:5], "printed_ts_sensitive"] = "False"
    rows = [
        ("lemma3_gap_unsaturated", "0.874", REPRODUCED),
        ("lemma2_unsaturated_symmetric_q", "0.0", REPRODUCED),
        ("lemma2_unsaturated_printed_q", "0.004", NOT_REPRODUCED),
        ("stability_basin_share", "0.0105", NOT_REPRODUCED),
    ]
    if extra_beyond:  # a claim of Fig. 3's group that is not the paper's own
        rows.append(("fig3_beyond_extra", "1.0", REPRODUCED))
    extra = pd.DataFrame(
        [
            {
                "claim_id": cid,
                "setup": "reconstructed" if cid == "fig3_beyond_extra" else "as_printed",
                "experiment": "fig3_reconstructed" if cid == "fig3_beyond_extra" else "theory",
                "published": "x",
                "measured": m,
                "verdict": v,
                "reason": "r",
                "beyond_paper": cid == "fig3_beyond_extra",
                "printed_ts_sensitive": "",
            }
            for cid, m, v in rows
        ]
    )
    pd.concat([claims, extra], ignore_index=True).to_csv(root / "claims.csv", index=False)
    return root


def test_the_box_uses_the_claims_rooms_columns_and_lemma_rows(tmp_path):
    if not (REPO_RESULTS / "claims.csv").is_file():
        pytest.skip("no committed results")
    from rwp.report.sections.verdict import beyond_line, printed_ts_line

    root = _claims_with_interface_columns(tmp_path / "a", extra_beyond=True)
    plain = _claims_with_interface_columns(tmp_path / "b", extra_beyond=False)
    lines = {ln.result.key: ln for ln in verdict_lines(root, load_claims(root), [])}
    # the rows that measure the lemma stand for it, not the falling printed run
    assert "the gap Σβ²/V(x₀) being 0.874" in lines["lemma3"].cause
    assert "× 10⁸" not in lines["lemma3"].cause
    # by kind, and without contradiction: V rises with the printed Q, not with its fix
    assert lines["lemma2"].cause.startswith("A typo-class defect")
    assert "with the printed Q, V rises on 0.4 % of the steps" in lines["lemma2"].cause
    assert "with its symmetric equivalent, on 0 %" in lines["lemma2"].cause
    assert lines["lemma3"].cause.startswith("An error in the derivation")
    assert lines["stability"].cause.startswith("Impossible under the bound")
    assert "the IOC's basin is 1.05 % of the states any admissible law" in lines["stability"].cause
    # a claim beyond the paper counts in no total of its group, and has its own line
    others = {ln.result.key: ln for ln in verdict_lines(plain, load_claims(plain), [])}
    assert lines["fig3"].reproduces == others["fig3"].reproduces
    claims = load_claims(root)
    beyond = beyond_line(root, claims)
    assert beyond is not None and beyond.verdict == "counted apart"
    n = int(pd.read_csv(root / "claims.csv")["beyond_paper"].sum())
    assert beyond.cause.startswith(f"{n} evaluations of claims the paper does not make")
    assert "fig3_beyond_extra" not in beyond.cause  # ids are not for people: no id here
    ts = printed_ts_line(root, claims)
    assert ts is not None and ts.cause.startswith("2 of 5 verdicts tested flip")
    for line in (*lines.values(), beyond, ts):
        for fact in line.facts:
            assert trace(root, fact) == fact.text, fact


def test_without_the_new_columns_no_lines_apart(tree):
    from rwp.report.sections.verdict import beyond_line, printed_ts_line

    results, _ = tree
    claims = load_claims(results)
    assert beyond_line(results, claims) is None and printed_ts_line(results, claims) is None


@pytest.mark.skipif(not (REPO_RESULTS / "claims.csv").is_file(), reason="no committed results")
def test_a_lemma_row_says_the_symmetric_fix_helps_only_where_its_checks_hold():
    """Where no check with the symmetric Q holds (Lemma 3: an error in the derivation), the
    row does not offer the matrix as the fix; where some hold (Lemmas 1 and 2), it does.
    Counted here from claims.csv by hand."""
    claims = pd.read_csv(REPO_RESULTS / "claims.csv")
    by_key = {line.result.key: line for line in _lines(REPO_RESULTS)}
    owners = {"lemma1": ("q_", "ineq12_"), "lemma2": ("lemma2_",), "lemma3": ("lemma3_",)}
    seen = 0
    for key, prefixes in owners.items():
        if key not in by_key:
            continue
        seen += 1
        ids = claims["claim_id"].astype(str)
        symmetric = ids.str.endswith("_qsym") | ids.str.startswith("q_sym")
        sym = claims[ids.str.startswith(prefixes) & symmetric]
        held = int((sym["verdict"] == REPRODUCED).sum())
        text = by_key[key].reproduces
        if held == 0:
            assert text.startswith("Nothing evaluated") and "The fix" not in text, text
            assert f"none of its {len(sym)} checks" in text
        else:
            assert text.startswith("The fix") and f"{held} of {len(sym)} checks hold" in text
    assert seen == 3
