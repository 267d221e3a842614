"""rwp.runs.horizon: runs not decided within N are judged on a longer horizon, and the
stability claims use it ("did not settle within N" is not "unstable")."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd
import pytest
import yaml

from rwp.claims import check
from rwp.metrics import Band, summarise
from rwp.runs import horizon
from rwp.runs.runner import run_specs
from tests.numpy_sim import simulate

REPO = Path(__file__).resolve().parents[1]
X0 = np.radians(7.6)  # Fig. 2 at 7.6 deg: q21 = 5e6 settles after N = 1000 samples
PLANT = {"a": 78.4, "b": 1.08, "c": 198.0, "Ts": 1e-3}


def _chunk(q21: list[float], n: int = 1000):
    k = len(q21)
    x0 = np.tile([X0, 0.0], (k, 1))
    params = {"q21": np.array(q21), "q22": np.full(k, 1.2e6)}
    plant = {key: np.full(k, v) for key, v in PLANT.items()}
    bound = np.full(k, 10.0)
    opts = {"f_variant": "paper"}
    m = summarise(simulate("ioc", x0, n, params=params, options=opts, plant=plant, u_bound=bound))
    return x0, params, opts, plant, bound, m


def test_slow_run_is_extended_and_matches_a_long_simulation():
    x0, params, opts, plant, bound, m = _chunk([5e6, 32e6])
    assert m["outcome"].tolist() == ["not settled within N", "settled"]
    got = horizon.decide("ioc", x0, 1000, params, opts, plant, bound, "relative",
                         np.full(2, 0.02), m)  # fmt: skip
    assert got["horizon_extended"].tolist() == [True, False]
    assert got["decided_outcome"].tolist() == ["settled", "settled"]
    # independent: one 20 s simulation of the slow run
    n_cap = round(horizon.CAP_S / 1e-3)
    long = summarise(simulate("ioc", x0[:1], n_cap, params={"q21": 5e6, "q22": 1.2e6},
                              options=opts, plant=PLANT, u_bound=10.0), Band())  # fmt: skip
    assert got["decided_settling_time_s"][0] == pytest.approx(long["settling_time_s"][0])
    assert 1.0 < got["decided_settling_time_s"][0] < 1.5
    assert got["decided_horizon_s"].tolist() == pytest.approx([horizon.CAP_S, 1.0])
    # the decided run keeps its N-sample values
    assert got["decided_settling_time_s"][1] == m["settling_time_s"][1]


def test_run_that_falls_is_decided_within_n_and_not_extended():
    x0 = np.array([[np.radians(76.0), 0.0]])
    m = summarise(simulate("ioc", x0, 1000, u_bound=10.0))
    got = horizon.decide("ioc", x0, 1000, {}, {}, {"Ts": np.array([1e-3])}, np.array([10.0]),
                         "relative", np.array([0.02]), m)  # fmt: skip
    assert got["horizon_extended"].tolist() == [False]
    assert got["decided_outcome"].tolist() == ["fell"]


SPEC = """\
title: "slow run"
setup: reading
reading: "7.6 deg"
n_samples: 1000
initial_state: {x1: 7.6, x2: 0.0, unit: deg}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {q22: 1.2e+6}
    options: {f_variant: paper}
sweep:
  q21: [5.0e+6, 32.0e+6]
figure: {kind: fig2}
outputs: {trajectories: false}
"""


def test_stability_claim_is_not_failed_by_a_short_horizon(tmp_path):
    """gas_ioc_runs on a sweep whose q21 = 5e6 run settles only after N samples: the claim
    is judged on the decision horizon, reproduced, and the reason names the extended run."""
    exp, out = tmp_path / "experiments", tmp_path / "results"
    exp.mkdir()
    (exp / "fig2_slow.yaml").write_text(SPEC)
    whole = yaml.safe_load((REPO / "experiments" / "claims.yaml").read_text())
    whole["claims"] = [c for c in whole["claims"] if c["id"] == "gas_ioc_runs"]
    (exp / "claims.yaml").write_text(yaml.safe_dump(whole))
    run_specs([exp / "fig2_slow.yaml"], out)
    metrics = pd.read_csv(out / "fig2_slow" / "metrics.csv")
    assert metrics["settled"].tolist() == [False, True]  # N samples: the figure's horizon
    assert metrics["horizon_extended"].tolist() == [True, False]
    assert metrics["decided_settled"].tolist() == [True, True]
    df = check(out, exp)
    row = df[df.experiment == "fig2_slow"].iloc[0]
    assert row.verdict == "reproduced", row.reason
    assert "longer horizon" in row.reason and "q21 = 5e+06" in row.reason
