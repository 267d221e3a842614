"""The robustness marks of claims.csv from the verdicts under perturbation
(rwp.claims.marks.robustness_columns): each family to its own column, fragile only where a
perturbation of that family flips the verdict, nothing where nothing was assessed."""

from __future__ import annotations

import pandas as pd

from rwp.claims.marks import FAMILIES, robustness_columns

KEY = {"claim_id": "c", "setup": "reading"}


def _base(*rows: tuple[str, str]) -> pd.DataFrame:
    return pd.DataFrame([{**KEY, "experiment": e, "verdict": v} for e, v in rows])


def _perturbed(*rows: tuple[str, str, str, str]) -> pd.DataFrame:
    return pd.DataFrame(
        [{**KEY, "experiment": e, "perturbation": p, "family": f, "verdict": v}
         for e, p, f, v in rows]
    )  # fmt: skip


def test_the_families_are_arbitrary_printed_and_reading():
    assert FAMILIES == ("arbitrary", "printed", "reading")


def test_a_printed_flip_marks_printed_sensitive_not_fragile():
    base = _base(("e1", "reproduced"))
    perturbed = _perturbed(
        ("e1", "band_halved", "arbitrary", "reproduced"),
        ("e1", "ts_halved", "printed", "not reproduced"),
    )
    out = robustness_columns(base, perturbed, ["band_halved", "ts_halved"])
    assert out.to_dict("records") == [
        {"robustness": "robust", "flipped_by": "", "printed_ts_sensitive": "True"}
    ]


def test_an_arbitrary_flip_is_fragile_and_named_in_declaration_order():
    base = _base(("e1", "not reproduced"), ("e2", "reproduced"))
    perturbed = _perturbed(
        ("e1", "n_doubled", "arbitrary", "reproduced"),
        ("e1", "band_halved", "arbitrary", "not applicable"),
        ("e1", "band_doubled", "arbitrary", "not reproduced"),
        ("e1", "ts_tenth", "printed", "not reproduced"),
        ("e2", "band_halved", "arbitrary", "reproduced"),
    )
    order = ["band_halved", "band_doubled", "n_doubled", "ts_tenth"]
    out = robustness_columns(base, perturbed, order)
    assert out["robustness"].tolist() == ["fragile", "robust"]
    assert out["flipped_by"].tolist() == ["band_halved;n_doubled", ""]
    assert out["printed_ts_sensitive"].tolist() == ["False", ""]


def test_nothing_assessed_leaves_the_marks_empty():
    base = _base(("e1", "not applicable"), ("e2", "reproduced"))
    perturbed = _perturbed(
        ("e1", "band_halved", "arbitrary", "reproduced"),
        ("e1", "ts_halved", "printed", "reproduced"),
        ("e3", "band_halved", "arbitrary", "not reproduced"),
    )
    out = robustness_columns(base, perturbed, ["band_halved", "ts_halved"])
    assert out.to_dict("records") == [
        {"robustness": "", "flipped_by": "", "printed_ts_sensitive": ""},
        {"robustness": "", "flipped_by": "", "printed_ts_sensitive": ""},
    ]


def test_rows_are_matched_on_claim_setup_and_experiment():
    base = pd.DataFrame([
        {"claim_id": "c", "setup": "reading", "experiment": "e1", "verdict": "reproduced"},
        {"claim_id": "c", "setup": "reconstructed", "experiment": "e1", "verdict": "reproduced"},
        {"claim_id": "d", "setup": "reading", "experiment": "e1", "verdict": "reproduced"},
    ])  # fmt: skip
    perturbed = pd.DataFrame([
        {"claim_id": "c", "setup": "reconstructed", "experiment": "e1", "perturbation": "p",
         "family": "arbitrary", "verdict": "not reproduced"},
        {"claim_id": "d", "setup": "reading", "experiment": "e1", "perturbation": "p",
         "family": "arbitrary", "verdict": "reproduced"},
    ])  # fmt: skip
    out = robustness_columns(base, perturbed, ["p"])
    assert out["robustness"].tolist() == ["", "fragile", "robust"]


def test_a_table_without_family_is_all_arbitrary():
    base = _base(("e1", "reproduced"))
    perturbed = _perturbed(("e1", "ts_halved", "printed", "not reproduced")).drop(
        columns="family"
    )
    out = robustness_columns(base, perturbed, ["ts_halved"])
    assert out.to_dict("records") == [
        {"robustness": "fragile", "flipped_by": "ts_halved", "printed_ts_sensitive": ""}
    ]


def test_a_printed_family_where_every_perturbation_agrees_is_not_sensitive():
    base = _base(("e1", "reproduced"))
    perturbed = _perturbed(
        ("e1", "ts_halved", "printed", "reproduced"),
        ("e1", "ts_tenth", "printed", "not reproduced"),
    )
    out = robustness_columns(base, perturbed, ["ts_halved", "ts_tenth"])
    assert out["printed_ts_sensitive"].tolist() == ["True"]
    agree = _perturbed(
        ("e1", "ts_halved", "printed", "reproduced"), ("e1", "ts_tenth", "printed", "reproduced")
    )
    assert robustness_columns(base, agree, [])["printed_ts_sensitive"].tolist() == ["False"]
