"""The identified set measured to its edges (rwp.analyses.edges, rwp.analyses.identified_set)
on synthetic scores: widening down, bracketing within the resolution, the physical domain
and the fall rule as causes, and the document's rules (no range wider than its brackets,
no best guess that is not a tie)."""

from __future__ import annotations

import copy
import math

import numpy as np
import pandas as pd
import pytest
from test_report_tree import write_manifest

from rwp.analyses import edges as E
from rwp.analyses import identified_set as S

A0, B0 = 78.4, 1.08


def _scorer(inside):
    """A cell table scorer: score 5 where ``inside(x1, bU)``, 3 elsewhere."""
    calls = []

    def evaluate(cells):
        calls.append(len(cells))
        rows = []
        for x1, a, b, U in cells:
            tie = inside(x1, b * U)
            rows.append({"x1_0_deg": x1, "a": a, "b": b, "U": U, "b_times_U": b * U,
                         "score": 5 if tie else 3, "fit": 0.1,
                         "missed": 0 if tie else 1})  # fmt: skip
        return pd.DataFrame(rows)

    return evaluate, calls


def _known(evaluate, x1s, bus):
    return evaluate([(x, A0, B0, bu / B0) for x in x1s for bu in bus])


AXES = S.axes(8.0, 10.8)


def _refine(inside, x1s=(40.0, 48.0, 56.0), bus=(50.0, 60.8)):
    evaluate, _ = _scorer(inside)
    scores = E.CellScores(_known(evaluate, x1s, bus), evaluate)
    found = E.refine_edges(scores, 5, [AXES["x1_0_deg"], AXES["b_times_U"]],
                           {"x1_0_deg": [AXES["b_times_U"]]})  # fmt: skip
    return {(e.parameter, e.side): e for e in found}


def test_a_stage_with_ties_at_its_lowest_value_is_widened_down_and_bracketed():
    """The coarse grid's lowest x1(0), 40, ties; the set reaches down to 20.5: the lower
    edge is found there, bracketed by a non-tie within 1 deg."""
    got = _refine(lambda x1, bu: 20.5 <= x1 <= 60.0 and 30.0 <= bu <= 80.0)
    lo = got[("x1_0_deg", "lo")]
    assert lo.tie == pytest.approx(20.5, abs=1.0) and lo.tie >= 20.5
    assert lo.non_tie is not None and lo.non_tie < 20.5
    assert lo.bracketed and lo.cause == "observable"
    bu_lo = got[("b_times_U", "lo")]
    assert bu_lo.tie >= 30.0 and bu_lo.non_tie < 30.0 and bu_lo.bracketed


def test_an_edge_at_179_deg_is_the_physical_domain():
    got = _refine(lambda x1, bu: x1 >= 30.0 and 30.0 <= bu <= 80.0)
    hi = got[("x1_0_deg", "hi")]
    assert hi.tie == pytest.approx(179.0)
    assert hi.non_tie is None and hi.cause == "physical domain" and not hi.bracketed


def test_an_upper_edge_at_90_deg_is_named_the_fall_rule():
    got = _refine(lambda x1, bu: 30.0 <= x1 <= 90.0 and 30.0 <= bu <= 80.0)
    hi = got[("x1_0_deg", "hi")]
    assert hi.tie == pytest.approx(90.0) and 90.0 < hi.non_tie <= 91.0
    assert hi.cause == "fall rule"


def test_a_ridge_oblique_to_the_axes_is_followed():
    """Ties only on a band x1 = bU / 2 +- 2: the walk along x1 follows it diagonally down
    to its true lower end (bU >= 30, x1 >= 13)."""
    got = _refine(lambda x1, bu: abs(x1 - bu / 2) <= 2.0 and bu >= 30.0 and x1 <= 60,
                  x1s=(26.0, 30.0), bus=(54.0, 60.0))  # fmt: skip
    lo = got[("x1_0_deg", "lo")]
    assert lo.tie < 20.0 and lo.bracketed


def _doc():
    edge = {"lo": 43.0, "lo_bracket": 42.0, "hi": 90.0, "hi_bracket": 91.0, "resolution": 1.0,
            "lo_cause": "observable", "hi_cause": "fall rule", "lo_missed": [],
            "hi_missed": [], "closed": True}  # fmt: skip
    b = {"lo": 0.208, "lo_bracket": 0.191, "hi": 1e4, "hi_bracket": None,
         "resolution": math.log(1.1), "lo_cause": "observable",
         "hi_cause": "physical domain", "lo_missed": [], "hi_missed": [],
         "closed": False}  # fmt: skip
    reading = {"name": "as found", "score": 11, "ties": True, "statement": "b = 1.08"}
    return {"level": 11, "edges": {"x1_0_deg": edge, "b": b}, "edges_free_a": {},
            "best_guess": {"score": 11, "ties": True, "readings": [reading]}}  # fmt: skip


def test_the_document_rules_pass_on_a_sound_document():
    S.validate(_doc())


@pytest.mark.parametrize(
    "breaks",
    [
        lambda d: d["edges"]["x1_0_deg"].update(lo=41.0),  # range wider than its bracket
        lambda d: d["edges"]["x1_0_deg"].update(lo_bracket=40.0),  # bracket > resolution
        lambda d: d["edges"]["b"].update(hi_cause="observable"),  # no bracket, no rule
        lambda d: d["best_guess"].update(score=10, ties=False),  # the guess not a tie
        lambda d: d["best_guess"]["readings"][0].update(score=10, ties=False),  # reading
    ],
    ids=["range-wider", "bracket-wide", "no-rule", "guess-not-tie", "reading-not-tie"],
)
def test_the_document_rules_fail_when_broken(breaks):
    doc = copy.deepcopy(_doc())
    breaks(doc)
    with pytest.raises(ValueError):
        S.validate(doc)


def test_ridge_reports_the_start_under_the_holding_limit():
    bu = np.linspace(50, 110, 30)
    x1 = np.degrees(np.arcsin(np.minimum(bu / A0, 1))) - 3.0
    cells = pd.DataFrame({"x1_0_deg": x1, "b_times_U": bu, "a": A0})
    r = S.ridge(cells)
    assert r["fit"]["median"] == pytest.approx(-3.0)
    assert r["spread"] == pytest.approx(0.0, abs=1e-9)
    assert r["r2_holding"] == pytest.approx(1.0)


def test_an_unbounded_cell_is_counted_apart_from_the_ridges_line():
    """A tie at U = inf (b U infinite) holds from any start: the line through the bounded
    cells is the same with it or without it, and it is counted as unbounded."""
    bu = np.linspace(50, 110, 12)
    x1 = -21.0 + 1.08 * bu
    cells = pd.DataFrame({"x1_0_deg": x1, "b_times_U": bu, "a": A0})
    with_inf = pd.concat(
        [cells, pd.DataFrame({"x1_0_deg": [80.0], "b_times_U": [np.inf], "a": [A0]})],
        ignore_index=True,
    )
    plain, r = S.ridge(cells), S.ridge(with_inf)
    assert r["n_unbounded"] == 1 and plain["n_unbounded"] == 0
    assert r["n_cells"] == 13
    assert r["linear"]["slope_deg_per_b_times_U"] == pytest.approx(1.08)
    assert r["linear"]["intercept_deg"] == pytest.approx(-21.0)
    assert r["linear"] == plain["linear"] and r["principal"] == plain["principal"]


def test_the_best_guess_changes_the_fewest_printed_values():
    ties = pd.DataFrame([
        {"x1_0_deg": 80.0, "b": B0, "U": 90.0, "q21": 30e6, "f_variant": "paper",
         "scaling": "printed", "fit": 0.1},
        {"x1_0_deg": 76.0, "b": B0, "U": 80.0, "q21": 32e6, "f_variant": "paper",
         "scaling": "printed", "fit": 0.5},
    ])  # fmt: skip
    g = S.pick_guess(ties, B0)
    assert g["x1_0_deg"] == 76.0 and S.changed(g, B0) == ["U"]


def test_the_report_states_each_edge_with_its_bracket_or_rule(tmp_path):
    """The report's section reads the brackets from identified_set.json: no range without
    its bracket, the fall rule named, the guess said to be a tie, no "anywhere in"."""
    import json

    from rwp.report.document import Paragraph
    from rwp.report.sections.common import Inputs
    from rwp.report.sections.identified_set import identified_set_section

    doc = _doc()
    bu = {"lo": 56.7, "lo_bracket": 56.0, "hi": 110.0, "hi_bracket": 110.7,
          "hi_cause": "observable"}  # fmt: skip
    doc["edges"]["b_times_U"] = {**doc["edges"]["x1_0_deg"], **bu}
    doc.update(n_observables=13, printed_a=78.4, conditional=[])
    doc["best_guess"].update(point={"x1_0_deg": 76.0, "b_times_U": 86.4, "q21": 3e7,
                                    "changed": ["U"]})  # fmt: skip
    (tmp_path / "search").mkdir()
    (tmp_path / "search" / "identified_set.json").write_text(json.dumps(doc))
    # the report reads only files the folder's manifest digests, as a run records them
    write_manifest(tmp_path / "search", {"name": "search", "title": "search", "kind": "analysis"})
    blocks = identified_set_section(Inputs(tmp_path, (), None, None, ()))
    text = " ".join(b.text for b in blocks if isinstance(b, Paragraph))
    assert "x₁(0) 43–90°" in text and "(42, 43]" in text and "[90, 91)" in text
    assert "set by the fall rule" in text and "(56, 56.7]" in text
    assert "itself a tie" in text and "anywhere" not in text
