"""rwp.explore: the notebooks' in-memory re-run matches what the runner writes, sweep keys
replace the sweep and other keys override, the compact metrics table shows what varies."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from rwp.explore import (
    changed_spec,
    describe,
    format_table,
    largest_differences,
    metrics_table,
    rerun,
)
from rwp.runs.runner import run_specs
from rwp.spec.load import load_spec

SPEC = """\
title: "explore test"
setup: exploration
n_samples: 600
initial_state: {x1: 0.12, unit: rad}
controllers:
  - {label: IOC, law: ioc}
  - {label: Lyapunov, law: lyapunov, options: {scaling: ref8}}
sweep:
  q21: [10.0e6, 20.0e6]
figure: {kind: fig3}
"""


@pytest.fixture(scope="module")
def written(tmp_path_factory) -> tuple[Path, Path]:
    root = tmp_path_factory.mktemp("explore")
    spec = root / "mine.yaml"
    spec.write_text(SPEC)
    run_specs([spec], root / "out")
    return spec, root / "out" / "mine" / "metrics.csv"


def test_rerun_equals_the_runners_metrics(written):
    spec_path, metrics_csv = written
    result = rerun("mine", load_spec(spec_path))
    assert result.n_runs == 3  # IOC twice (q21 swept), Lyapunov once
    assert "fig3" in result.figures
    diffs = largest_differences(result.metrics, metrics_csv.parent)
    assert diffs is not None and max(diffs.values()) < 1e-9  # the CSV keeps 10 digits
    written_frame = pd.read_csv(metrics_csv)
    assert list(result.metrics["controller"]) == list(written_frame["controller"])


def test_a_change_moves_the_result(written):
    spec_path, metrics_csv = written
    result = rerun("mine", load_spec(spec_path), x1_0=0.05)
    assert set(result.metrics["x1_0_deg"].round(9)) == {round(math.degrees(0.05), 9)}
    diffs = largest_differences(result.metrics, metrics_csv.parent)
    assert diffs["settling_time_s"] > 1e-3 or diffs["final_abs_x1"] > 1e-3


def test_sweep_key_replaces_the_sweep_other_keys_override(written):
    spec = load_spec(written[0])
    swept, overrides = changed_spec(spec, {"q21": np.array([1e6, 2e6, 3e6]), "u_bound": 20.0})
    assert swept.sweep["q21"] == [1e6, 2e6, 3e6] and overrides == {"u_bound": 20.0}
    assert spec.sweep["q21"] == [10.0e6, 20.0e6]  # the loaded spec is left as it was
    result = rerun("mine", spec, q21=[1e6, 2e6, 3e6], u_bound=20.0)
    assert result.n_runs == 4 and set(result.metrics["u_bound"]) == {20.0}


def test_largest_differences_missing_file_and_shape(tmp_path):
    frame = pd.DataFrame({"settling_time_s": [0.4, math.inf], "overshoot_pct": [0.0, 1.0],
                          "final_abs_x1": [1e-3, 2e-3]})  # fmt: skip
    assert largest_differences(frame, tmp_path / "absent") is None
    frame.to_csv(tmp_path / "metrics.csv", index=False)
    assert largest_differences(frame, tmp_path) == {
        "settling_time_s": 0.0, "overshoot_pct": 0.0, "final_abs_x1": 0.0}  # fmt: skip
    moved = frame.assign(final_abs_x1=[1.1e-3, 2e-3])
    assert largest_differences(moved, tmp_path)["final_abs_x1"] == pytest.approx(0.1)
    assert largest_differences(frame.head(1), tmp_path)["overshoot_pct"] == math.inf


def test_metrics_table_shows_what_varies_and_the_three_measures():
    frame = pd.DataFrame(
        {
            "run_id": [0, 1, 2],
            "controller": ["IOC", "IOC", "Lyapunov"],
            "q21": [1e6, 2e6, np.nan],
            "u_bound": [10.0, 10.0, 10.0],
            "settling_time_s": [0.41, math.inf, 0.2],
            "overshoot_pct": [0.0, 3.5, 0.0],
            "fell": [False, True, False],
            "peak_abs_u": [10.0, 10.0, 9.0],
        }
    )
    table = metrics_table(frame)
    assert list(table.columns) == ["controller", "q21", "settling_time_s", "overshoot_pct", "fell"]
    text = format_table(table).splitlines()
    assert text[0].split() == list(table.columns)
    assert text[2].split() == ["IOC", "2e+06", "inf", "3.5", "True"]
    assert format_table(table, max_rows=1).splitlines()[-1] == "... 2 more row(s)"


def test_describe():
    assert describe({}) == "(as in the spec)"
    assert describe({"x1_0": 7.6, "q21": [1e6, 3e6], "scaling": "ref8"}) == (
        "{x1_0=7.6, q21=[2 values, 1e+06..3e+06], scaling=ref8}"
    )
