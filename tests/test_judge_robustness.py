"""The robustness perturbations do what their names say, on the committed specs and runs
(rwp.claims.robustness).

``_resimulate`` is run with the simulator replaced by a recorder: what it would simulate
(the spec and the runs) is checked against each perturbation's declared factor or kind,
without simulating. The continuous reference's metrics are checked run by run, with the
rows of ``metrics.csv`` in another order. The committed declaration
(``experiments/verdict_robustness.yaml``) is checked for its families.
"""

from __future__ import annotations

from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from rwp.claims import robustness
from rwp.claims.robustness import Perturbation, RobustnessConfig, _on_reference, _resimulate
from rwp.metrics import Band, summarise
from rwp.runs import tables
from rwp.spec.load import load_spec
from rwp.spec.safe_yaml import load_yaml_file

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
EXPERIMENTS = REPO / "experiments"
FIG3 = "fig3_x0_ref8"

needs_results = pytest.mark.skipif(
    not (RESULTS / FIG3 / "metrics.csv").is_file(), reason="no committed results/"
)


@pytest.fixture(scope="module")
def fig3():
    spec = load_spec(EXPERIMENTS / f"{FIG3}.yaml")
    metrics = tables.read_metrics(RESULTS / FIG3)
    return spec, metrics, robustness._runs_table(metrics)


@pytest.fixture
def recorder(monkeypatch):
    """Replace the runner's simulator: record ``(spec, runs)``, return empty outputs."""
    seen: list[tuple] = []

    def fake(spec, runs, executor, *, with_reference):
        seen.append((spec, runs.copy(), with_reference))
        return SimpleNamespace(metrics=runs.copy(), trajectories=None)

    import rwp.runs.simulation

    monkeypatch.setattr(rwp.runs.simulation, "simulate_runs", fake)
    return seen


def _perturb(fig3, recorder, **fields):
    spec, _, runs = fig3
    p = Perturbation(name="p", description="d", **fields)
    _resimulate(spec, runs, p, keep_trajectories=False)
    changed, new_runs, with_reference = recorder[-1]
    assert with_reference is False
    return spec, runs, changed, new_runs


@needs_results
def test_n_doubled_doubles_n_and_nothing_else(fig3, recorder):
    spec, runs, changed, new = _perturb(fig3, recorder, kind="n_scale", factor=2.0)
    assert changed.n_samples == 2 * spec.n_samples
    assert (new["n_samples"] == 2 * spec.n_samples).all()
    assert new["Ts"].tolist() == runs["Ts"].tolist()
    assert new["band_value"].tolist() == runs["band_value"].tolist()
    assert changed.metrics.band == spec.metrics.band
    assert changed.outputs.trajectories is False


@needs_results
@pytest.mark.parametrize("factor", [0.5, 0.1])
def test_ts_scaled_keeps_the_horizon_in_seconds(fig3, recorder, factor):
    spec, runs, changed, new = _perturb(fig3, recorder, kind="ts_scale", factor=factor)
    assert np.allclose(new["Ts"].astype(float), runs["Ts"].astype(float) * factor)
    assert changed.n_samples == round(spec.n_samples / factor)
    seconds = new["Ts"].astype(float) * changed.n_samples
    assert np.allclose(seconds, runs["Ts"].astype(float) * spec.n_samples)
    assert (new["n_samples"] == changed.n_samples).all()


@needs_results
@pytest.mark.parametrize("factor", [0.5, 2.0])
def test_the_band_scaled_by_its_factor(fig3, recorder, factor):
    spec, runs, changed, new = _perturb(fig3, recorder, kind="band_scale", factor=factor)
    assert np.allclose(new["band_value"], runs["band_value"].astype(float) * factor)
    assert changed.n_samples == spec.n_samples


@needs_results
def test_the_other_band_kind_takes_its_declared_value(fig3, recorder):
    spec, runs, changed, new = _perturb(
        fig3, recorder, kind="band_kind", values={"relative": 0.02, "absolute": 0.01}
    )
    assert spec.metrics.band.kind == "relative"
    assert changed.metrics.band.kind == "absolute" and changed.metrics.band.value == 0.01
    assert (new["band_kind"] == "absolute").all() and (new["band_value"] == 0.01).all()
    absolute = spec.model_copy(
        update={"metrics": spec.metrics.model_copy(
            update={"band": spec.metrics.band.model_copy(update={"kind": "absolute"})})}
    )  # fmt: skip
    p = Perturbation(name="p", description="d", kind="band_kind",
                     values={"relative": 0.02, "absolute": 0.01})  # fmt: skip
    _resimulate(absolute, runs, p, keep_trajectories=False)
    back, back_runs, _ = recorder[-1]
    assert back.metrics.band.kind == "relative" and back.metrics.band.value == 0.02
    assert (back_runs["band_value"] == 0.02).all()


@needs_results
def test_the_other_gain_scaling_swaps_each_runs_scaling(fig3, recorder):
    _, runs, _, new = _perturb(fig3, recorder, kind="scaling", scaling="other")
    before = runs["scaling"].fillna("").astype(str).tolist()
    after = new["scaling"].fillna("").astype(str).tolist()
    swap = {"printed": "ref8", "ref8": "printed", "": ""}
    assert after == [swap[s] for s in before]
    assert any(s in ("printed", "ref8") for s in before)
    assert "" in before  # the IOC and LQR runs have no scaling: left without one
    for target in ("printed", "ref8"):
        _, _, _, set_to = _perturb(fig3, recorder, kind="scaling", scaling=target)
        got = set_to["scaling"].fillna("").astype(str).tolist()
        assert got == [target if s else "" for s in before]


@needs_results
@pytest.mark.parametrize("shift", [1.0, -1.0])
def test_the_initial_angle_shifted_in_degrees_and_radians(fig3, recorder, shift):
    _, runs, _, new = _perturb(fig3, recorder, kind="x1_0_shift", shift_deg=shift)
    assert np.allclose(new["x1_0_deg"], runs["x1_0_deg"].astype(float) + shift)
    assert np.allclose(new["x1_0_rad"], np.radians(runs["x1_0_deg"].astype(float) + shift))


@needs_results
def test_the_base_runs_are_not_modified(fig3, recorder):
    _, runs, _ = fig3
    before = runs.copy()
    for fields in ({"kind": "n_scale", "factor": 2.0}, {"kind": "scaling", "scaling": "other"},
                   {"kind": "x1_0_shift", "shift_deg": 1.0}):  # fmt: skip
        _perturb(fig3, recorder, **fields)
    pd.testing.assert_frame_equal(runs, before)


# ----------------------------------------------------------------------------- the reference


@needs_results
def test_the_continuous_reference_metrics_land_on_their_own_runs(fig3):
    """Each run's reference metrics are those of its own reference trajectory, whatever the
    order of the rows of metrics.csv; the decided columns follow where the reference
    decides within N."""
    spec, metrics, _ = fig3
    traj = tables.read_trajectories(RESULTS / FIG3)
    shuffled = metrics.iloc[::-1].reset_index(drop=True)
    out, new_traj = _on_reference(spec, shuffled, traj.sample(frac=1.0, random_state=1))
    assert out["run_id"].tolist() == shuffled["run_id"].tolist()
    band = spec.metrics.band
    for _, row in out.iterrows():
        one = traj[traj["run_id"] == row["run_id"]].sort_values("k")
        from rwp.sim.batch import Trajectories

        def signal(name: str, one=one) -> np.ndarray:
            return one[f"{name}_ref"].to_numpy(float)[None, :]

        ref = Trajectories(
            x1=signal("x1"), x2=signal("x2"), u=signal("u"), wheel_speed=signal("wheel_speed"),
            Ts=np.array([row["Ts"]], float), u_bound=np.array([row["u_bound"]], float),
            diverged=np.array([False]), diverged_at=np.array([-1]),
        )  # fmt: skip
        want = summarise(ref, Band(band.kind, float(row["band_value"])),
                         Band(spec.metrics.x2_band.kind, spec.metrics.x2_band.value))  # fmt: skip
        assert row["settling_time_s"] == pytest.approx(float(want["settling_time_s"][0]))
        assert row["overshoot_pct"] == pytest.approx(float(want["overshoot_pct"][0]))
        assert row["outcome"] == want["outcome"][0]
        if row["outcome"] != "not settled within N":
            assert row["decided_outcome"] == row["outcome"]
            assert row["decided_settled"] == row["settled"]
            assert row["decided_settling_time_s"] == pytest.approx(row["settling_time_s"])
            assert row["horizon_extended"] in (False, "False")
            n = int(traj.groupby("run_id").size().iloc[0])
            assert row["decided_horizon_s"] == pytest.approx(n * float(row["Ts"]))
    for s in ("x1", "x2", "u", "wheel_speed"):
        assert np.array_equal(new_traj[s].to_numpy(), traj[f"{s}_ref"].to_numpy(), equal_nan=True)


@needs_results
def test_undecided_reference_runs_keep_the_euler_decision(fig3):
    spec, metrics, _ = fig3
    traj = tables.read_trajectories(RESULTS / FIG3).copy()
    still = traj["run_id"] == metrics["run_id"].iloc[0]
    traj.loc[still, "x1_ref"] = traj.loc[still, "x1_ref"].iloc[0]  # never settles
    out, _ = _on_reference(spec, metrics, traj)
    first = out.iloc[0]
    assert first["outcome"] == "not settled within N"
    for column in ("decided_outcome", "decided_settled", "decided_horizon_s", "horizon_extended"):
        assert str(first[column]) == str(metrics.iloc[0][column]), column
    assert (out.iloc[1:]["decided_outcome"] == out.iloc[1:]["outcome"]).all()


def test_no_reference_columns_gives_no_reference(fig3):
    spec, metrics, _ = fig3
    traj = pd.DataFrame({"run_id": [0], "k": [0], "t": [0.0], "x1": [0.1]})
    assert _on_reference(spec, metrics, traj) is None


# ----------------------------------------------------------------------------- the declaration


def test_each_family_holds_only_its_kind_of_perturbation():
    """``printed``: a parameter the paper prints (Ts); ``reading``: another reading of the
    paper (the comparators' gain scaling 1/b of ref. [8] against the printed 1/(Ts b));
    ``arbitrary``: a choice of this replication (band, its kind, the reference, N, a
    reconstructed angle). A printed-parameter flip counted as arbitrary would show the
    replication as fragile for the paper's own values."""
    data = load_yaml_file(EXPERIMENTS / "verdict_robustness.yaml", ValueError)
    cfg = RobustnessConfig.model_validate(data["config"])
    kinds = {"printed": {"ts_scale"}, "reading": {"scaling"}}
    families = {p.name: p.family for p in cfg.perturbations}
    assert set(families.values()) == {"arbitrary", "printed", "reading"}
    for p in cfg.perturbations:
        for family, of_family in kinds.items():
            assert (p.family == family) == (p.kind in of_family), p.name
    names = {p.name: p for p in cfg.perturbations}
    assert names["n_doubled"].kind == "n_scale" and names["n_doubled"].factor == 2.0
    assert names["ts_halved"].factor == 0.5 and names["ts_tenth"].factor == 0.1
    assert names["gain_scaling_other"].scaling == "other"


@pytest.mark.parametrize(
    "fields",
    [
        {"kind": "n_scale"},
        {"kind": "n_scale", "factor": 0.5},
        {"kind": "band_scale", "factor": 2.0, "shift_deg": 1.0},
        {"kind": "band_kind", "values": {"relative": 0.02}},
        {"kind": "x1_0_shift"},
        {"kind": "scaling"},
        {"kind": "reference", "factor": 2.0},
        {"kind": "reference", "scaling": "other"},
        {"kind": "x1_0_shift", "shift_deg": 11.0},
    ],
)
def test_a_perturbation_without_its_argument_or_with_another_is_refused(fields):
    with pytest.raises(ValueError):
        Perturbation(name="p", description="d", **fields)


def test_perturbation_names_are_unique():
    p = {"name": "p", "description": "d", "kind": "reference"}
    with pytest.raises(ValueError, match="unique"):
        RobustnessConfig(perturbations=[p, p])


# ----------------------------------------------------------------------------- the table


@pytest.fixture
def replay(monkeypatch):
    """The runner's simulator replaced by the committed results of the same runs (found by
    the runs' ``experiment`` column): a perturbation that changes nothing must then give
    the committed verdicts."""
    seen: list[str] = []

    def fake(spec, runs, executor, *, with_reference):
        folder = RESULTS / str(runs["experiment"].iloc[0])
        base = tables.read_metrics(folder)
        measured = [c for c in base.columns if c not in runs.columns or c == "run_id"]
        metrics = runs.merge(base[measured], on="run_id", how="left")
        traj = tables.read_trajectories(folder) if spec.outputs.trajectories else None
        seen.append(folder.name)
        return SimpleNamespace(metrics=metrics, trajectories=traj)

    import rwp.runs.simulation

    monkeypatch.setattr(rwp.runs.simulation, "simulate_runs", fake)
    return seen


@needs_results
def test_a_perturbation_that_changes_nothing_gives_the_committed_verdicts(replay):
    from rwp.claims import read_claims_csv

    cfg = RobustnessConfig(
        experiments=["fig3_x0_ref8", "fig2_bound85", "fig3_as_printed"],
        perturbations=[
            {"name": "same", "kind": "n_scale", "factor": 1.0, "description": "d"},
            {"name": "same_printed", "kind": "n_scale", "factor": 1.0, "description": "d",
             "family": "printed", "experiments": ["nothing_*", "fig3_*"]},
        ],
    )  # fmt: skip
    table = robustness.perturbed_verdicts(cfg, EXPERIMENTS, RESULTS)
    assert list(table.columns) == list(robustness.TABLE_COLUMNS)
    assert sorted(set(replay)) == ["fig2_bound85", "fig3_as_printed", "fig3_x0_ref8"]
    same = table[table["perturbation"] == "same"]
    printed = table[table["perturbation"] == "same_printed"]
    assert set(same["family"]) == {"arbitrary"} and set(printed["family"]) == {"printed"}
    assert set(same["experiment"]) == {"fig3_x0_ref8", "fig2_bound85", "fig3_as_printed"}
    assert set(printed["experiment"]) == {"fig3_x0_ref8", "fig3_as_printed"}
    committed = read_claims_csv(RESULTS / "claims.csv")
    key = ["claim_id", "setup", "experiment"]
    merged = same.merge(committed, on=key, suffixes=("", "_committed"))
    assert len(merged) == len(same) > 10
    assert (merged["verdict"] == merged["verdict_committed"]).all()
    assert (merged["reason"] == merged["reason_committed"]).all()
    claims = robustness.load_claims(EXPERIMENTS / "claims.yaml").claims
    kinds = {c.id: c.source.kind for c in claims}
    assert {kinds[c] for c in table["claim_id"]} <= {"metrics", "trajectories"}


def test_at_most_twenty_perturbations():
    many = [{"name": f"p{i}", "description": "d", "kind": "reference"} for i in range(21)]
    assert len(RobustnessConfig(perturbations=many[:20]).perturbations) == 20
    with pytest.raises(ValueError):
        RobustnessConfig(perturbations=many)
    with pytest.raises(ValueError):
        RobustnessConfig(perturbations=[])


@needs_results
def test_a_short_horizon_keeps_at_least_two_samples(fig3, recorder):
    spec, _, runs = fig3
    short = spec.model_copy(update={"n_samples": 4})
    p = Perturbation(name="p", description="d", kind="ts_scale", factor=4.0)
    _resimulate(short, runs, p, keep_trajectories=False)
    assert recorder[-1][0].n_samples == 2
