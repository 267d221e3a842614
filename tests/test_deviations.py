"""Deviations register (rwp.claims.deviations): the committed file and its validation."""

from __future__ import annotations

from pathlib import Path

import pytest
import yaml

from rwp.claims import ClaimsError
from rwp.claims.deviations import load_deviations

REPO = Path(__file__).resolve().parents[1]
ENTRY = {"id": "a", "where": "w", "paper_says": "p", "other_says": "o", "effect": "e",
         "experiment": "fig2_as_printed"}  # fmt: skip


def test_committed_register_is_valid_and_points_at_specs():
    register = load_deviations(REPO / "experiments" / "deviations.yaml", REPO / "experiments")
    ids = {d.id for d in register.deviations}
    for needed in ("appendix_f_first_row", "q_not_symmetric", "initial_angle_vs_holding_limit",
                   "comparator_scaling", "eq35_numbered_30", "eq1_first_order",
                   "settling_370_vs_360", "samples_faster_110", "q22_vs_q21_sweep",
                   "backward_vs_forward", "lemma2_gas_under_saturation", "wheel_angle_integral",
                   "global_vs_local_problem", "definition3_trajectory"):  # fmt: skip
        assert needed in ids


@pytest.mark.parametrize(
    ("data", "message"),
    [
        ({"deviations": [{**ENTRY, "extra": 1}]}, "deviations.0.extra"),
        ({"deviations": [{k: v for k, v in ENTRY.items() if k != "effect"}]}, "effect"),
        ({"deviations": [ENTRY, ENTRY]}, "duplicate"),
        ({"deviations": []}, "deviations"),
    ],
)
def test_bad_register_one_line_error(tmp_path, data, message):
    path = tmp_path / "deviations.yaml"
    path.write_text(yaml.safe_dump(data))
    with pytest.raises(ClaimsError) as err:
        load_deviations(path)
    assert message in str(err.value) and str(path) in str(err.value)
    assert "\n" not in str(err.value)


def test_unknown_experiment_refused(tmp_path):
    path = tmp_path / "deviations.yaml"
    path.write_text(yaml.safe_dump({"deviations": [{**ENTRY, "experiment": "nope"}]}))
    (tmp_path / "exp").mkdir()
    with pytest.raises(ClaimsError, match="no spec 'nope'"):
        load_deviations(path, tmp_path / "exp")
    assert load_deviations(path).deviations[0].experiment == "nope"


def test_measured_values_are_read_from_results_not_typed(tmp_path):
    """A register entry names where its numbers are; rwp check writes them from results."""
    import pandas as pd

    from rwp.claims.deviations import measured_table

    ref = {"label": "overshoot at 32e6", "experiment": "fig2_x", "column": "overshoot_pct",
           "where": {"law": "ioc", "q21": 32.0e6}}  # fmt: skip
    path = tmp_path / "deviations.yaml"
    path.write_text(yaml.safe_dump({"deviations": [{**ENTRY, "measured": [ref]}]}))
    register = load_deviations(path)
    (tmp_path / "res" / "fig2_x").mkdir(parents=True)
    pd.DataFrame({"law": ["ioc", "ioc"], "q21": [10e6, 32e6], "overshoot_pct": [0.0, 2.5]}).to_csv(
        tmp_path / "res" / "fig2_x" / "metrics.csv", index=False
    )
    table = measured_table(register, tmp_path / "res")
    assert table["value"].tolist() == [2.5]
    assert table["deviation_id"].tolist() == ["a"]
    missing = measured_table(register, tmp_path / "elsewhere")
    assert missing["value"].isna().all()


def test_measured_reference_with_unknown_column_refused(tmp_path):
    ref = {"label": "l", "experiment": "fig2_x", "column": "overshot_pct"}
    path = tmp_path / "deviations.yaml"
    path.write_text(yaml.safe_dump({"deviations": [{**ENTRY, "measured": [ref]}]}))
    with pytest.raises(ClaimsError, match="unknown column 'overshot_pct'"):
        load_deviations(path)


def test_committed_contradiction_entry_measures_both_figures():
    register = load_deviations(REPO / "experiments" / "deviations.yaml", REPO / "experiments")
    entry = next(d for d in register.deviations if d.id == "fig2_overshoot_vs_fig3_ioc")
    experiments = {m.experiment for m in entry.measured}
    assert {"fig2_bound85", "fig3_bound85"} <= experiments
