"""The verdict-robustness perturbations (:mod:`rwp.claims.robustness`), piece by piece.

The declaration (:class:`Perturbation`, :class:`RobustnessConfig`) with its exact refusals;
``_resimulate`` with the simulator replaced by a recorder (what would be simulated is
checked against each perturbation's declared change); the continuous reference's metrics
against :func:`rwp.metrics.summarise` of each run's own reference trajectory; and
:func:`perturbed_verdicts` on the committed results of one Fig. 2 experiment and the
appendix, with the simulator replaced by the committed runs themselves (a perturbation
that changes nothing must give the verdicts of the base results). The specs used draw no
LQR law, so no control-design library is loaded: the file runs in a few seconds.
"""

from __future__ import annotations

import contextlib
import re
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest
from pydantic import ValidationError

from rwp.claims import robustness
from rwp.claims.evaluate import ResultFiles, discover_specs, evaluate, load_claims
from rwp.claims.robustness import (
    Perturbation,
    RobustnessConfig,
    _as_read,
    _on_reference,
    _resimulate,
    _runs_table,
    perturbed_verdicts,
)
from rwp.metrics import Band, summarise
from rwp.runs import tables
from rwp.runs.tables import csv_text
from rwp.sim.batch import Trajectories
from rwp.spec.load import load_spec

REPO = Path(__file__).resolve().parents[1]
RESULTS = REPO / "results"
EXPERIMENTS = REPO / "experiments"
FIG2 = "fig2_x0_ref8"

pytestmark = pytest.mark.skipif(
    not (RESULTS / FIG2 / "metrics.csv").is_file()
    or not (RESULTS / "appendix" / "metrics.csv").is_file(),
    reason="no committed results/: run `make reproduce`",
)


def perturbation(**fields) -> Perturbation:
    return Perturbation(name=fields.pop("name", "p"), description="d", **fields)


# ----------------------------------------------------------------------------- the declaration


@pytest.mark.parametrize(
    "fields",
    [
        {"kind": "reference"},
        {"kind": "band_scale", "factor": 0.5},
        {"kind": "band_scale", "factor": 2.0},
        {"kind": "ts_scale", "factor": 0.5},
        {"kind": "ts_scale", "factor": 0.1},
        {"kind": "n_scale", "factor": 1.0},
        {"kind": "n_scale", "factor": 1.5},
        {"kind": "n_scale", "factor": 2.0},
        {"kind": "band_kind", "values": {"relative": 0.02, "absolute": 0.01}},
        {"kind": "x1_0_shift", "shift_deg": 0.0},
        {"kind": "x1_0_shift", "shift_deg": -1.0},
        {"kind": "scaling", "scaling": "other"},
        {"kind": "scaling", "scaling": "ref8", "family": "reading"},
    ],
)
def test_a_perturbation_with_its_own_argument_is_accepted(fields):
    p = perturbation(**fields)
    assert p.kind == fields["kind"]


@pytest.mark.parametrize(
    ("fields", "message"),
    [
        ({"kind": "n_scale"}, "n_scale: factor is needed"),
        ({"kind": "band_scale"}, "band_scale: factor is needed"),
        ({"kind": "reference", "factor": 2.0}, "reference: factor is not used"),
        ({"kind": "band_kind"}, "band_kind: values (relative, absolute) only for band_kind"),
        (
            {"kind": "reference", "values": {"relative": 0.02, "absolute": 0.01}},
            "reference: values (relative, absolute) only for band_kind",
        ),
        ({"kind": "x1_0_shift"}, "x1_0_shift: shift_deg only (and always) for x1_0_shift"),
        (
            {"kind": "reference", "shift_deg": 1.0},
            "reference: shift_deg only (and always) for x1_0_shift",
        ),
        ({"kind": "scaling"}, "scaling: scaling only (and always) for kind scaling"),
        (
            {"kind": "reference", "scaling": "other"},
            "reference: scaling only (and always) for kind scaling",
        ),
        (
            {"kind": "band_kind", "values": {"relative": 0.02}},
            "band_kind: values needs both relative and absolute",
        ),
        ({"kind": "n_scale", "factor": 0.5}, "n_scale: factor must be at least 1"),
        ({"kind": "n_scale", "factor": 0.999}, "n_scale: factor must be at least 1"),
    ],
)
def test_a_perturbation_without_its_argument_or_with_another_is_refused(fields, message):
    with pytest.raises(ValidationError, match=re.escape(message)):
        perturbation(**fields)


def test_a_declared_perturbation_cannot_be_changed():
    p = perturbation(kind="n_scale", factor=2.0)
    with pytest.raises(ValidationError):
        p.factor = 0.5
    assert p.factor == 2.0


def test_a_config_holds_one_to_twenty_uniquely_named_perturbations():
    one = {"name": "p0", "description": "d", "kind": "reference"}
    cfg = RobustnessConfig(perturbations=[one])
    assert [p.name for p in cfg.perturbations] == ["p0"]
    assert cfg.experiments == ["fig2_*", "fig3_*", "appendix"]
    many = [{**one, "name": f"p{i}"} for i in range(21)]
    assert len(RobustnessConfig(perturbations=many[:20]).perturbations) == 20
    for bad in (many, []):
        with pytest.raises(ValidationError):
            RobustnessConfig(perturbations=bad)
    with pytest.raises(ValidationError, match="perturbations: names must be unique"):
        RobustnessConfig(perturbations=[one, {**one, "kind": "n_scale", "factor": 2.0}])


# ----------------------------------------------------------------------------- the runs


@pytest.fixture(scope="module")
def fig2():
    spec = load_spec(EXPERIMENTS / f"{FIG2}.yaml")
    metrics = tables.read_metrics(RESULTS / FIG2)
    return spec, metrics


def test_the_runs_table_is_the_run_description_columns(fig2):
    """Every column ``expand`` wrote before the measured ones (the first is the settling
    time): no summary, horizon or reference-comparison column."""
    _, metrics = fig2
    runs = _runs_table(metrics)
    first_measured = list(metrics.columns).index("settling_time_s")
    assert list(runs.columns) == list(metrics.columns[:first_measured])
    assert "holding_limit_deg" in runs.columns and "decided_outcome" not in runs.columns
    pd.testing.assert_frame_equal(runs, metrics[runs.columns])


def test_a_metrics_frame_is_seen_as_the_check_reads_it_back(fig2, tmp_path):
    """What the check would read from the file the frame makes (here with labels that a
    CSV reader takes for missing: "NA", "None")."""
    _, metrics = fig2
    frame = metrics.copy()
    frame["controller"] = ["NA", "None", *frame["controller"][2:]]
    frame.loc[3, "overshoot_pct"] = np.nan
    (tmp_path / "metrics.csv").write_text(csv_text(frame))
    pd.testing.assert_frame_equal(_as_read(frame), tables.read_metrics(tmp_path))
    assert _as_read(frame)["controller"][:2].isna().all()


@pytest.fixture
def recorder(monkeypatch):
    """The runner's simulator replaced: ``(spec, runs, with_reference)`` recorded, the runs
    returned as the metrics."""
    seen: list[tuple] = []

    def fake(spec, runs, executor, *, with_reference):
        seen.append((spec, runs.copy(), with_reference))
        return SimpleNamespace(metrics=runs.copy(), trajectories=None)

    monkeypatch.setattr("rwp.runs.simulation.simulate_runs", fake)
    return seen


@pytest.fixture
def runs(fig2) -> pd.DataFrame:
    """The Fig. 2 runs, three of them given a gain scaling (one printed, one ref. [8], one
    empty text), two different band values."""
    out = _runs_table(fig2[1])
    out["scaling"] = out["scaling"].astype(object)
    out.loc[0, "scaling"] = "printed"
    out.loc[1, "scaling"] = "ref8"
    out.loc[2, "scaling"] = ""
    out.loc[5, "band_value"] = 0.05
    return out


def simulated(fig2, runs, recorder, keep=False, spec=None, **fields):
    spec = spec if spec is not None else fig2[0]
    metrics, traj = _resimulate(spec, runs, perturbation(**fields), keep_trajectories=keep)
    changed, new, with_reference = recorder[-1]
    assert with_reference is False and traj is None
    pd.testing.assert_frame_equal(metrics, new)
    return spec, changed, new


def test_the_band_scaled_by_its_factor_and_nothing_else(fig2, runs, recorder):
    for factor in (0.5, 2.0):
        spec, changed, new = simulated(fig2, runs, recorder, kind="band_scale", factor=factor)
        assert new["band_value"].tolist() == pytest.approx(list(runs["band_value"] * factor))
        assert changed.n_samples == spec.n_samples and (new["n_samples"] == spec.n_samples).all()
        assert changed.metrics.band == spec.metrics.band
        assert new["Ts"].tolist() == runs["Ts"].tolist()
        assert new["x1_0_deg"].tolist() == runs["x1_0_deg"].tolist()
        assert new["scaling"].tolist() == runs["scaling"].tolist()


def test_the_other_band_kind_takes_its_declared_value(fig2, runs, recorder):
    values = {"relative": 0.03, "absolute": 0.01}
    spec, changed, new = simulated(fig2, runs, recorder, kind="band_kind", values=values)
    assert spec.metrics.band.kind == "relative"
    assert (changed.metrics.band.kind, changed.metrics.band.value) == ("absolute", 0.01)
    assert (new["band_kind"] == "absolute").all() and (new["band_value"] == 0.01).all()
    band = spec.metrics.band.model_copy(update={"kind": "absolute"})
    absolute = spec.model_copy(update={"metrics": spec.metrics.model_copy(update={"band": band})})
    _, back, back_runs = simulated(
        fig2, runs, recorder, spec=absolute, kind="band_kind", values=values
    )
    assert (back.metrics.band.kind, back.metrics.band.value) == ("relative", 0.03)
    assert (back_runs["band_kind"] == "relative").all() and (back_runs["band_value"] == 0.03).all()


def test_ts_scaled_keeps_the_horizon_in_seconds(fig2, runs, recorder):
    for factor in (0.5, 0.1):
        spec, changed, new = simulated(fig2, runs, recorder, kind="ts_scale", factor=factor)
        assert new["Ts"].tolist() == pytest.approx(list(runs["Ts"] * factor))
        assert changed.n_samples == round(spec.n_samples / factor)
        assert (new["n_samples"] == changed.n_samples).all()
        assert new["band_value"].tolist() == runs["band_value"].tolist()


def test_n_scaled_scales_n_and_nothing_else(fig2, runs, recorder):
    spec, changed, new = simulated(fig2, runs, recorder, kind="n_scale", factor=2.0)
    assert changed.n_samples == 2 * spec.n_samples and (new["n_samples"] == 2000).all()
    assert new["Ts"].tolist() == runs["Ts"].tolist()
    assert changed.metrics.band == spec.metrics.band


def test_a_short_horizon_keeps_at_least_two_samples(fig2, runs, recorder):
    spec = fig2[0]
    for n, fields, want in (
        (4, {"kind": "ts_scale", "factor": 4.0}, 2),
        (2, {"kind": "n_scale", "factor": 1.0}, 2),
        (2, {"kind": "n_scale", "factor": 1.5}, 3),
        (9, {"kind": "ts_scale", "factor": 2.0}, 4),
    ):
        short = spec.model_copy(update={"n_samples": n})
        _, changed, new = simulated(fig2, runs, recorder, spec=short, **fields)
        assert changed.n_samples == want, (n, fields)
        assert (new["n_samples"] == want).all()


def test_the_gain_scaling_swapped_or_set_where_a_run_has_one(fig2, runs, recorder):
    before = runs["scaling"].tolist()
    _, _, new = simulated(fig2, runs, recorder, kind="scaling", scaling="other")
    after = new["scaling"].tolist()
    assert after[:3] == ["ref8", "printed", ""]
    assert all(pd.isna(v) for v in after[3:]) and all(pd.isna(v) for v in before[3:])
    for target in ("printed", "ref8"):
        _, _, set_to = simulated(fig2, runs, recorder, kind="scaling", scaling=target)
        assert set_to["scaling"].tolist()[:3] == [target, target, ""]
        assert all(pd.isna(v) for v in set_to["scaling"].tolist()[3:])
    assert runs["scaling"].tolist()[:3] == before[:3]  # the base runs are not modified
    without = runs.drop(columns=["scaling"])
    _, _, new = simulated(fig2, without, recorder, kind="scaling", scaling="other")
    assert "scaling" not in new.columns
    assert new["x1_0_deg"].tolist() == runs["x1_0_deg"].tolist()


def test_the_initial_angle_shifted_in_degrees_and_radians(fig2, runs, recorder):
    for shift in (1.0, -1.0, 0.0):
        _, _, new = simulated(fig2, runs, recorder, kind="x1_0_shift", shift_deg=shift)
        want = runs["x1_0_deg"].astype(float) + shift
        assert new["x1_0_deg"].tolist() == pytest.approx(list(want))
        assert new["x1_0_rad"].tolist() == pytest.approx(list(np.radians(want)))
        assert new["scaling"].tolist()[:3] == ["printed", "ref8", ""]
        assert new["band_value"].tolist() == runs["band_value"].tolist()


def test_trajectories_are_kept_only_when_asked(fig2, runs, recorder):
    _, changed, _ = simulated(fig2, runs, recorder, keep=True, kind="n_scale", factor=1.0)
    assert changed.outputs.trajectories is True
    _, changed, _ = simulated(fig2, runs, recorder, keep=False, kind="n_scale", factor=1.0)
    assert changed.outputs.trajectories is False


# ----------------------------------------------------------------------------- the reference


@pytest.fixture(scope="module")
def fig2_traj() -> pd.DataFrame:
    return tables.read_trajectories(RESULTS / FIG2)


def _own_reference(spec, row, traj: pd.DataFrame) -> dict:
    """``summarise`` of one run's own reference trajectory, built here."""
    one = traj[traj["run_id"] == row["run_id"]].sort_values("k")

    def signal(name: str) -> np.ndarray:
        return one[f"{name}_ref"].to_numpy(float)[None, :]

    x1 = signal("x1")
    finite = bool(np.isfinite(x1).all())
    ref = Trajectories(
        x1=x1, x2=signal("x2"), u=signal("u"), wheel_speed=signal("wheel_speed"),
        Ts=np.array([row["Ts"]], float), u_bound=np.array([row["u_bound"]], float),
        diverged=np.array([not finite]), diverged_at=np.array([-1]),
    )  # fmt: skip
    x2_band = Band(spec.metrics.x2_band.kind, spec.metrics.x2_band.value)
    cols = summarise(ref, Band(spec.metrics.band.kind, float(row["band_value"])), x2_band)
    return {k: v[0] for k, v in cols.items()}


def test_the_reference_metrics_land_on_their_own_runs_with_their_own_bands(fig2, fig2_traj):
    """Rows of metrics.csv in another order, two band values, one reference diverging half
    way: each run's metrics are those of its own reference trajectory and band."""
    spec, metrics = fig2
    metrics = metrics.iloc[::-1].reset_index(drop=True)
    metrics.loc[metrics["run_id"] == 4, "band_value"] = 0.2
    traj = fig2_traj.sample(frac=1.0, random_state=1).copy()
    gone = (traj["run_id"] == 6) & (traj["k"] >= 500)
    traj.loc[gone, ["x1_ref", "x2_ref"]] = np.nan
    out, new_traj = _on_reference(spec, metrics, traj)
    assert out["run_id"].tolist() == metrics["run_id"].tolist()
    outcomes = set()
    n = int(traj["k"].max()) + 1
    for _, row in out.iterrows():
        want = _own_reference(spec, row, traj)
        for key in ("settling_time_s", "overshoot_pct", "peak_abs_u", "ise_x1"):
            assert row[key] == pytest.approx(want[key], nan_ok=True), (row["run_id"], key)
        assert row["outcome"] == want["outcome"] and row["diverged"] == want["diverged"]
        outcomes.add(row["outcome"])
        if row["outcome"] != "not settled within N":
            assert row["decided_outcome"] == row["outcome"]
            assert row["decided_settled"] == row["settled"]
            assert row["decided_settling_time_s"] == pytest.approx(row["settling_time_s"])
            assert not bool(row["horizon_extended"])
            assert row["decided_horizon_s"] == pytest.approx(n * float(row["Ts"]))
    assert {"settled", "diverged"} <= outcomes
    assert out.loc[out["run_id"] == 6, "diverged"].item()
    ordered = traj.sort_values(["run_id", "k"])
    assert list(new_traj.columns) == ["run_id", "k", "t", "x1", "x2", "u", "wheel_speed"]
    for s in ("x1", "x2", "u", "wheel_speed"):
        assert np.array_equal(
            new_traj[s].to_numpy(), ordered[f"{s}_ref"].to_numpy(), equal_nan=True
        )


def test_a_decided_reference_ends_the_euler_runs_extended_horizon(fig2, fig2_traj):
    """A run whose Euler run needed an extended horizon (20 s) and whose reference decides
    within N: the decided columns are the reference's, over N samples, not extended."""
    spec, metrics = fig2
    metrics = metrics.copy()
    metrics.loc[1, ["horizon_extended", "decided_horizon_s"]] = [True, 20.0]
    metrics.loc[1, ["decided_outcome", "decided_settled"]] = ["fell", False]
    out, _ = _on_reference(spec, metrics, fig2_traj)
    row = out.iloc[1]
    assert row["outcome"] == "settled"
    assert (row["decided_outcome"], bool(row["decided_settled"])) == ("settled", True)
    assert not bool(row["horizon_extended"])
    assert row["decided_horizon_s"] == pytest.approx(spec.n_samples * float(row["Ts"]))


def test_undecided_reference_runs_keep_the_euler_decision(fig2, fig2_traj):
    spec, metrics = fig2
    traj = fig2_traj.copy()
    still = traj["run_id"] == metrics["run_id"].iloc[1]
    traj.loc[still, "x1_ref"] = traj.loc[still, "x1_ref"].iloc[0]  # never settles
    out, _ = _on_reference(spec, metrics, traj)
    undecided = out["outcome"] == "not settled within N"
    assert undecided[1] and undecided.sum() < len(out)
    for i in np.flatnonzero(undecided):
        for column in ("decided_outcome", "decided_settled", "decided_horizon_s",
                       "horizon_extended", "decided_settling_time_s"):  # fmt: skip
            assert str(out.iloc[i][column]) == str(metrics.iloc[i][column]), (i, column)
    decided = out[~undecided]
    assert (decided["decided_outcome"] == decided["outcome"]).all()


@pytest.mark.parametrize("present", [(), ("x1",), ("x1", "x2", "u")])
def test_no_reference_unless_every_reference_signal_is_there(fig2, present):
    spec, metrics = fig2
    traj = pd.DataFrame({"run_id": [0], "k": [0], "t": [0.0], "x1": [0.1]})
    for s in present:
        traj[f"{s}_ref"] = [0.1]
    assert _on_reference(spec, metrics, traj) is None


# ----------------------------------------------------------------------------- the table


CLAIMS = """\
claims:
  - id: fastest
    where: {section: "Section 4.1", quote: "about 400 ms"}
    statement: "The fastest settling time is about 0.4 s."
    source: {kind: metrics, experiments: ["fig2_*"]}
    measure:
      select: {column: settling_time_s, where: {law: ioc}, aggregate: min}
    compare: {op: approx, value: 0.4, rel: 0.10}
    unit: s
    tolerance_note: "+-10 %"
  - id: starts_small
    where: {section: "Section 4.1", quote: "0.12 rad"}
    statement: "Every run starts below 1 rad."
    source: {kind: trajectories, experiments: ["fig2_*"]}
    measure:
      select: {column: x1, where: {k: 0}, aggregate: max}
    compare: {op: le, value: 1.0}
    unit: rad
    tolerance_note: "exact"
  - id: appendix_settles
    where: {section: "Appendix 1", quote: "to regulate"}
    statement: "The appendix script regulates x1."
    source: {kind: metrics, experiments: ["appendix*"]}
    measure:
      select: {column: settled, aggregate: all}
    compare: {op: eq, value: true}
    fallen_runs: ignore
    setups: [as_printed]
    tolerance_note: "Exact."
  - id: q_printed_symmetric
    where: {section: "Section 3", quote: "Q = Q^T > 0"}
    statement: "The printed Q is symmetric."
    source: {kind: summary, analysis: theory_checks, key: q_printed_symmetric}
    compare: {op: eq, value: true}
    setups: [as_printed]
    tolerance_note: "Exact."
"""


@pytest.fixture(scope="module")
def experiments(tmp_path_factory) -> Path:
    """The Fig. 2 and appendix specs, a spec without results and the claims above."""
    exp = tmp_path_factory.mktemp("robustness") / "experiments"
    exp.mkdir()
    for name in (FIG2, "appendix", "theory"):
        shutil.copy(EXPERIMENTS / f"{name}.yaml", exp / f"{name}.yaml")
    shutil.copy(EXPERIMENTS / f"{FIG2}.yaml", exp / "fig2_never_run.yaml")
    (exp / "claims.yaml").write_text(CLAIMS)
    return exp


@pytest.fixture
def replay(monkeypatch):
    """The simulator replaced by the committed results of the same runs: metrics (and
    trajectories where asked) of the experiment named in the runs."""
    seen: list[tuple[str, int, bool]] = []

    def fake(spec, runs, executor, *, with_reference):
        folder = RESULTS / str(runs["experiment"].iloc[0])
        base = tables.read_metrics(folder)
        measured = [c for c in base.columns if c not in runs.columns or c == "run_id"]
        metrics = runs.merge(base[measured], on="run_id", how="left")
        keep = bool(spec.outputs.trajectories)
        traj = tables.read_trajectories(folder) if keep else None
        seen.append((folder.name, len(runs), keep))
        return SimpleNamespace(metrics=metrics, trajectories=traj)

    monkeypatch.setattr("rwp.runs.simulation.simulate_runs", fake)
    return seen


def same(name: str = "same", **fields) -> dict:
    return {"name": name, "kind": "n_scale", "factor": 1.0, "description": "d", **fields}


def config(*perturbations, experiments=(FIG2, "appendix")) -> RobustnessConfig:
    return RobustnessConfig(experiments=list(experiments), perturbations=list(perturbations))


def base_table(experiments: Path, stems=(FIG2, "appendix")) -> pd.DataFrame:
    claims = load_claims(experiments / "claims.yaml")
    specs = [s for s in discover_specs(experiments) if s.stem in stems]
    table = evaluate(claims, specs, RESULTS)
    return table[table["experiment"].isin(stems)]


KEY = ["claim_id", "setup", "experiment"]


def test_a_perturbation_that_changes_nothing_gives_the_base_verdicts(experiments, replay):
    table = perturbed_verdicts(config(same()), experiments, RESULTS)
    assert list(table.columns) == list(robustness.TABLE_COLUMNS)
    assert table.index.equals(pd.RangeIndex(len(table)))
    assert sorted(replay) == [("appendix", 1, False), (FIG2, 9, True)]
    assert set(table["claim_id"]) == {"fastest", "starts_small", "appendix_settles"}
    assert set(table["perturbation"]) == {"same"} and set(table["family"]) == {"arbitrary"}
    base = base_table(experiments)
    merged = table.merge(base, on=KEY, suffixes=("", "_base"))
    assert len(merged) == len(table) == len(base) >= 3
    for column in ("verdict", "reason"):
        assert (merged[column] == merged[f"{column}_base"]).all(), column
    assert merged["measured"].tolist() == merged["measured_base"].tolist()
    starts = merged[merged["claim_id"] == "starts_small"]
    assert (starts["verdict"] == "reproduced").all()


def test_each_perturbation_applies_to_its_experiments_in_its_family(experiments, replay):
    cfg = config(
        same("everywhere"),
        same("fig2_only", family="printed", experiments=["nothing_*", "fig2_*"]),
        same("nowhere", experiments=["nothing_*"]),
    )
    table = perturbed_verdicts(cfg, experiments, RESULTS)
    by = {name: set(rows["experiment"]) for name, rows in table.groupby("perturbation")}
    assert by == {"everywhere": {FIG2, "appendix"}, "fig2_only": {FIG2}}
    assert set(table.loc[table["perturbation"] == "fig2_only", "family"]) == {"printed"}
    assert table.index.equals(pd.RangeIndex(len(table)))


def test_the_experiments_are_the_simulations_matching_a_glob_with_results(experiments, replay):
    """``theory`` (an analysis) and ``fig2_never_run`` (no results) are left out, whatever
    the globs say; of two globs, either matches."""
    cfg = config(same(), experiments=["nothing_*", "fig2_*", "theory"])
    table = perturbed_verdicts(cfg, experiments, RESULTS)
    assert set(table["experiment"]) == {FIG2}
    assert [s for s, _, _ in replay] == [FIG2]
    empty = perturbed_verdicts(config(same(), experiments=["nothing_*"]), experiments, RESULTS)
    assert list(empty.columns) == list(robustness.TABLE_COLUMNS) and empty.empty


def test_the_claims_specs_and_files_given_are_the_ones_used(experiments, replay):
    claims = load_claims(experiments / "claims.yaml")
    only = claims.model_copy(update={"claims": [c for c in claims.claims if c.id == "fastest"]})
    table = perturbed_verdicts(config(same()), experiments, RESULTS, claims=only)
    assert set(table["claim_id"]) == {"fastest"}
    specs = [s for s in discover_specs(experiments) if s.stem == "appendix"]
    table = perturbed_verdicts(config(same()), experiments, RESULTS, specs=specs)
    assert set(table["experiment"]) == {"appendix"}
    metrics = tables.read_metrics(RESULTS / FIG2)
    held = {RESULTS / FIG2 / "metrics.csv": metrics.iloc[:3].reset_index(drop=True)}
    replay.clear()
    perturbed_verdicts(config(same(), experiments=[FIG2]), experiments, RESULTS,
                       files=ResultFiles(held))  # fmt: skip
    assert replay == [(FIG2, 3, True)]


def test_trajectories_are_resimulated_only_for_a_trajectories_claim(experiments, replay):
    claims = load_claims(experiments / "claims.yaml")
    metrics_only = claims.model_copy(
        update={"claims": [c for c in claims.claims if c.source.kind == "metrics"]}
    )
    perturbed_verdicts(config(same()), experiments, RESULTS, claims=metrics_only)
    assert sorted(replay) == [("appendix", 1, False), (FIG2, 9, False)]
    replay.clear()
    appendix_traj = next(c for c in claims.claims if c.id == "starts_small").model_copy(
        update={"id": "appendix_starts", "source": claims.claims[1].source.model_copy(
            update={"experiments": ["appendix*"]})}
    )  # fmt: skip
    both = claims.model_copy(update={"claims": [*claims.claims, appendix_traj]})
    specs = [s for s in discover_specs(experiments) if s.stem == FIG2]
    perturbed_verdicts(config(same()), experiments, RESULTS, claims=both, specs=specs)
    assert replay == [(FIG2, 9, True)]


def test_the_progress_bar_advances_once_per_perturbation(experiments, replay):
    steps: list[tuple[int, str, int]] = []

    @contextlib.contextmanager
    def bar(total: int, label: str):
        yield lambda n=1: steps.append((total, label, n))

    cfg = config(same("a"), same("b", experiments=["nothing_*"]), same("c"))
    perturbed_verdicts(cfg, experiments, RESULTS, bar)
    assert steps == [(3, "verdict robustness (perturbations)", 1)] * 3


def test_the_reference_perturbation_reads_the_reference_not_the_simulator(
    experiments, replay, tmp_path, fig2, fig2_traj
):
    ref = {"name": "ref", "kind": "reference", "description": "d"}
    table = perturbed_verdicts(config(ref), experiments, RESULTS)
    assert replay == []
    assert set(table["experiment"]) == {FIG2, "appendix"}
    spec, metrics = fig2
    on_ref, traj = _on_reference(spec, metrics, fig2_traj)
    fastest = table[(table["claim_id"] == "fastest")]
    ioc = on_ref[on_ref["law"] == "ioc"]["settling_time_s"]
    assert fastest["measured"].tolist() == pytest.approx([ioc.min()])
    # no trajectories file, or trajectories without the reference: no row
    results = tmp_path / "results"
    (results / FIG2).mkdir(parents=True)
    shutil.copy(RESULTS / FIG2 / "metrics.csv", results / FIG2 / "metrics.csv")
    (results / "appendix").mkdir()
    shutil.copy(RESULTS / "appendix" / "metrics.csv", results / "appendix" / "metrics.csv")
    plain = tables.read_trajectories(RESULTS / "appendix")
    plain = plain[[c for c in plain.columns if not c.endswith("_ref")]]
    held = ResultFiles({results / "appendix" / "trajectories.parquet": plain})
    none = perturbed_verdicts(config(ref), experiments, results, files=held)
    assert none.empty and list(none.columns) == list(robustness.TABLE_COLUMNS)
