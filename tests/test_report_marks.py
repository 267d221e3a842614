"""The per-claim tables' marks: a verdict that flips under a printed parameter has a mark of
its own (†), apart from the arbitrary-choice mark (⚠), and both are in the glossary."""

from __future__ import annotations

import pandas as pd

from rwp.report.sections.common import FRAGILE_MARK, PRINTED_MARK
from rwp.report.sections.glossary import TERMS
from rwp.report.sections.published import _cell_text


def _claims(**row):
    base = {"verdict": "reproduced", "measured": 0.36, "published": "≈ 0.36 s ± 10%",
            "robustness": "robust", "flipped_by": "", "printed_ts_sensitive": ""}  # fmt: skip
    return pd.DataFrame([{**base, **row}])


def test_a_printed_parameter_flip_has_its_own_mark():
    text = _cell_text(_claims(printed_ts_sensitive="True"), 0)
    assert PRINTED_MARK in text and FRAGILE_MARK not in text


def test_an_arbitrary_flip_keeps_its_mark_and_no_printed_mark():
    text = _cell_text(_claims(robustness="fragile", flipped_by="band_halved"), 0)
    assert FRAGILE_MARK in text and PRINTED_MARK not in text
    assert PRINTED_MARK not in _cell_text(_claims(printed_ts_sensitive="False"), 0)


def test_both_marks_are_in_the_glossary():
    terms = " ".join(term for term, _ in TERMS)
    assert FRAGILE_MARK in terms and PRINTED_MARK in terms
