"""Runner: expansion into runs, metrics.csv and trajectories.parquet, caching, determinism,
atomicity on failure, dependency order, reconstructed overrides, analysis outputs."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from pydantic import BaseModel, ConfigDict

from rwp import analyses
from rwp.analyses import AnalysisDef, AnalysisOutput
from rwp.analyses.registry import Cost
from rwp.metrics import Band, summarise
from rwp.runs import parallel, runner
from rwp.runs.expand import expand, holding_limit_deg
from rwp.runs.runner import RunError, plan, run_specs
from rwp.runs.tables import METRIC_COLUMNS, metrics_columns, read_metrics, read_trajectories
from rwp.spec.load import SpecError, load_spec
from tests.numpy_sim import simulate

SPEC = """\
title: "runner test"
setup: reading
reading: "a small sweep"
n_samples: {n}
initial_state: {{x1: 0.12, x2: 0.0, unit: rad}}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {{q22: 1.2e+6}}
  - label: Lyapunov
    law: lyapunov
    options: {{scaling: ref8}}
sweep:
  q21: [2.0e+7, 3.2e+7]
  u_bound: [10.0, null]
reference: {{enabled: {ref}}}
outputs: {{trajectories: {traj}}}
"""


def write_spec(folder: Path, name: str = "small", *, n=60, ref="false", traj="false", extra=""):
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.yaml"
    path.write_text(SPEC.format(n=n, ref=ref, traj=traj) + extra, encoding="utf-8")
    return path


def files(folder: Path) -> dict[str, bytes]:
    return {p.name: p.read_bytes() for p in sorted(folder.iterdir()) if p.is_file()}


# ----------------------------------------------------------------------------- expansion


def test_expand_grid_rows_and_columns(tmp_path):
    spec = load_spec(write_spec(tmp_path))
    runs = expand(spec, "small")
    # IOC: 2 q21 x 2 bounds; Lyapunov has no q21: 2 bounds only
    assert list(runs["controller"]) == ["IOC"] * 4 + ["Lyapunov"] * 2
    assert list(runs["run_id"]) == list(range(6))
    assert list(runs["q21"][:4]) == [2e7, 2e7, 3.2e7, 3.2e7]
    assert np.isnan(runs["q21"][4:]).all() and np.isnan(runs["k1"][:4]).all()
    assert list(runs["k1"][4:]) == [3500.0, 3500.0]  # registry default
    assert list(runs["u_bound"]) == [10.0, np.inf] * 3
    assert runs["scaling"][:4].isna().all() and list(runs["scaling"][4:]) == ["ref8"] * 2
    assert list(runs["f_variant"][:4]) == ["paper"] * 4 and runs["f_variant"][4:].isna().all()
    assert np.allclose(runs["x1_0_deg"], np.degrees(0.12))


def test_holding_limit_column():
    got = holding_limit_deg(np.array([78.4, 78.4]), np.array([1.08, 1.08]), np.array([10, np.inf]))
    assert got[0] == pytest.approx(np.degrees(np.arcsin(10.8 / 78.4)))
    assert got[0] == pytest.approx(7.9, abs=0.05) and got[1] == 90.0


# ----------------------------------------------------------------------------- outputs


def test_metrics_match_a_direct_simulation(tmp_path):
    out = tmp_path / "results"
    (outcome,) = run_specs([write_spec(tmp_path / "exp")], out)
    assert outcome.status == "ran" and outcome.n_runs == 6
    folder = out / "small"
    metrics = pd.read_csv(folder / "metrics.csv")
    assert list(metrics.columns) == metrics_columns(False)
    for column in (
        "run_id",
        "controller",
        "law",
        "q21",
        "q22",
        "x1_0_rad",
        "u_bound",
        "settling_time_s",
        "overshoot_pct",
        "fell",
        "diverged",
    ):
        assert column in metrics.columns
    assert not (folder / "trajectories.parquet").exists()
    # independent: one simulate() call per IOC run
    for i in range(4):
        row = metrics.iloc[i]
        traj = simulate(
            "ioc",
            [[0.12, 0.0]],
            60,
            params={"q21": row["q21"], "q22": 1.2e6},
            u_bound=row["u_bound"],
        )
        expected = summarise(traj, Band(), Band())
        for column in METRIC_COLUMNS:
            want = expected[column][0]
            if isinstance(want, np.floating | float):
                assert float(row[column]) == pytest.approx(float(want), rel=1e-9, abs=1e-12)
            else:
                assert str(row[column]) == str(want)
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["name"] == "small" and manifest["kind"] == "simulation"
    assert manifest["setup"] == "reading" and manifest["reading"] == "a small sweep"
    assert [t["file"] for t in manifest["tables"]] == ["metrics.csv"]
    provenance = json.loads((folder / "provenance.json").read_text())
    for key in ("spec_sha256", "code_hash", "git", "packages", "platform", "python"):
        assert key in provenance
    assert "total:" in (folder / "run.log").read_text()


def test_trajectories_long_format_and_reference(tmp_path):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp", n=40, ref="true", traj="true")
    run_specs([spec], out)
    folder = out / "small"
    metrics = read_metrics(folder)
    traj = read_trajectories(folder)
    assert list(metrics.columns) == metrics_columns(True)
    assert (metrics["ref_max_abs_dx1"] >= 0).all() and (metrics["ref_max_abs_dx2"] >= 0).all()
    assert list(traj.columns) == [
        "run_id",
        "k",
        "t",
        "x1",
        "x2",
        "u",
        "wheel_speed",
        "x1_ref",
        "x2_ref",
        "u_ref",
        "wheel_speed_ref",
    ]
    assert len(traj) == 6 * 40
    first = traj[traj["k"] == 0]
    assert np.allclose(first["x1"], 0.12) and np.allclose(first["x1_ref"], 0.12)
    assert np.allclose(traj["t"], traj["k"] * 1e-3)
    # the per-run maximum of |x1 - x1_ref| is the comparison column
    gap = (traj["x1"] - traj["x1_ref"]).abs().groupby(traj["run_id"]).max()
    assert np.allclose(gap.to_numpy(), metrics["ref_max_abs_dx1"].to_numpy(), rtol=1e-6)


# ----------------------------------------------------------------------------- cache, determinism


def test_cache_skips_unchanged_and_force_is_byte_identical(tmp_path):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp", traj="true", n=30)
    run_specs([spec], out)
    before = files(out / "small")
    (again,) = run_specs([spec], out)
    assert again.status == "cached"
    assert files(out / "small") == before
    (forced,) = run_specs([spec], out, force=True)
    assert forced.status == "ran"
    after = files(out / "small")
    for name in before:
        if name.endswith((".csv", ".parquet", ".json", ".svg", ".png")):
            assert after[name] == before[name], name
    assert any(n.endswith(".png") for n in before)  # the figures were compared too
    assert "trajectories.parquet" in before
    spec.write_text(spec.read_text().replace("n_samples: 30", "n_samples: 31"))
    (changed,) = run_specs([spec], out)
    assert changed.status == "ran"


def test_failure_mid_write_keeps_previous_results(tmp_path, monkeypatch):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp")
    run_specs([spec], out)
    before = files(out / "small")
    real = runner.store.Staging.write_text

    def failing(self, relative, text):
        if relative == "manifest.json":
            raise RuntimeError("disk full")
        return real(self, relative, text)

    monkeypatch.setattr(runner.store.Staging, "write_text", failing)
    with pytest.raises(RuntimeError, match="disk full"):
        run_specs([spec], out, force=True)
    assert files(out / "small") == before
    assert list((out / ".cache" / "staging").iterdir()) == []


# ----------------------------------------------------------------------------- dependencies


def test_dependencies_run_first_and_cycles_are_refused(tmp_path):
    folder = tmp_path / "exp"
    write_spec(folder, "base")
    second = write_spec(folder, "second", extra="depends_on: [base]\n")
    order = [p.name for p in plan([second])]
    assert order == ["base", "second"]
    write_spec(folder, "a", extra="depends_on: [b]\n")
    write_spec(folder, "b", extra="depends_on: [a]\n")
    with pytest.raises(SpecError, match="cycle"):
        plan([folder / "a.yaml"])


RECON = """\
reconstructed_from:
  experiment: search
  rank: 2
  apply: {x1_0: setup_x1_0_deg, u_bound: setup_u_bound, f_variant: setup_f_variant}
"""


def _ranked(out: Path, **columns):
    (out / "search").mkdir(parents=True, exist_ok=True)
    pd.DataFrame(columns).to_csv(out / "search" / "ranked.csv", index=False)


def test_reconstructed_from_applies_the_ranked_row(tmp_path):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp", extra=RECON)
    _ranked(
        out,
        rank=[1, 2],
        setup_x1_0_deg=[76.0, 5.0],
        setup_u_bound=[10.0, "inf"],
        setup_f_variant=["paper", "appendix"],
    )
    run_specs([spec], out)
    metrics = pd.read_csv(out / "small" / "metrics.csv")
    # spec unit is rad: 5 deg converted; u_bound inf (from the table) for the unswept runs;
    # the sweep still overrides u_bound afterwards
    assert np.allclose(metrics["x1_0_deg"], 5.0)
    assert np.allclose(metrics["x1_0_rad"], np.radians(5.0))
    assert set(metrics.loc[metrics["law"] == "ioc", "f_variant"]) == {"appendix"}
    provenance = json.loads((out / "small" / "provenance.json").read_text())
    assert "search/ranked.csv" in provenance["inputs"]
    # a changed table re-runs the experiment
    _ranked(
        out,
        rank=[1, 2],
        setup_x1_0_deg=[76.0, 6.0],
        setup_u_bound=[10.0, 10.0],
        setup_f_variant=["paper", "paper"],
    )
    (outcome,) = run_specs([spec], out)
    assert outcome.status == "ran"
    assert np.allclose(pd.read_csv(out / "small" / "metrics.csv")["x1_0_deg"], 6.0)


@pytest.mark.parametrize(
    ("columns", "needle"),
    [
        (None, "not found"),
        (
            {"rank": [1, 2], "setup_x1_0_deg": [1.0, 2.0], "setup_u_bound": [1.0, 1.0]},
            "setup_f_variant",
        ),
        (
            {
                "rank": [1],
                "setup_x1_0_deg": [1.0],
                "setup_u_bound": [1.0],
                "setup_f_variant": ["paper"],
            },
            "rank 2",
        ),
        (
            {
                "rank": [1, 2],
                "setup_x1_0_deg": [1.0, 2.0],
                "setup_u_bound": [1.0, -3.0],
                "setup_f_variant": ["paper", "paper"],
            },
            "positive",
        ),
    ],
)
def test_reconstructed_from_problems_are_clear(tmp_path, columns, needle):
    out = tmp_path / "results"
    spec = write_spec(tmp_path / "exp", extra=RECON)
    if columns is not None:
        _ranked(out, **columns)
    with pytest.raises(RunError, match=needle) as info:
        run_specs([spec], out)
    assert "\n" not in str(info.value) and "reconstructed_from" in str(info.value)
    assert not (out / "small").exists()


# ----------------------------------------------------------------------------- analyses


class _TableConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    n: int = 3


def _table_analysis(config: _TableConfig, context) -> AnalysisOutput:
    import matplotlib.figure

    fig = matplotlib.figure.Figure(figsize=(2, 2))
    fig.add_subplot().plot(np.arange(config.n))
    table = pd.DataFrame({"i": np.arange(config.n), "sq": np.arange(config.n) ** 2 / 3})
    return AnalysisOutput(
        tables={"squares": table},
        figures={"line": fig},
        summary={"n": config.n, "root": str(context.results_root.name)},
        captions={"squares": "i and i^2/3", "line": "a line"},
    )


def _no_cost(config, spec_path):
    """A test analysis's declared cost: nothing simulated, nothing held."""
    return Cost()


if "runner_test_table" not in analyses.names():
    analyses.register(
        AnalysisDef("runner_test_table", _TableConfig, _table_analysis, cost=_no_cost)
    )


def test_analysis_outputs_are_written(tmp_path):
    spec = tmp_path / "exp" / "squares_study.yaml"
    spec.parent.mkdir()
    spec.write_text(
        "kind: analysis\nanalysis: runner_test_table\ntitle: sq\nconfig: {n: 4}\n"
        "outputs: {svg: true}\n"
    )
    out = tmp_path / "results"
    run_specs([spec], out)
    folder = out / "squares_study"
    assert {
        "squares.csv",
        "line.png",
        "line.svg",
        "summary.json",
        "manifest.json",
        "provenance.json",
        "run.log",
    } <= set(files(folder))
    assert (
        folder / "squares.csv"
    ).read_text() == "i,sq\n0,0.0\n1,0.3333333333333333\n2,1.3333333333333333\n3,3.0\n"
    assert json.loads((folder / "summary.json").read_text()) == {"n": 4, "root": "results"}
    manifest = json.loads((folder / "manifest.json").read_text())
    assert manifest["kind"] == "analysis"
    assert manifest["tables"] == [{"file": "squares.csv", "caption": "i and i^2/3"}]
    assert manifest["figures"] == [{"file": "line.png", "svg": "line.svg", "caption": "a line"}]
    assert b"<dc:date>" not in (folder / "line.svg").read_bytes()


def test_parallel_experiments_match_serial_ones(tmp_path):
    folder = tmp_path / "exp"
    specs = [
        write_spec(folder, "one"),
        write_spec(folder, "two", n=45),
        write_spec(folder, "three", extra="depends_on: [one]\n"),
    ]
    serial = run_specs(specs, tmp_path / "serial", jobs=1)
    parallel = run_specs(specs, tmp_path / "parallel", jobs=2)
    assert [o.name for o in serial] == [o.name for o in parallel] == ["one", "two", "three"]
    for name in ("one", "two", "three"):
        a, b = files(tmp_path / "serial" / name), files(tmp_path / "parallel" / name)
        for file in ("metrics.csv", "manifest.json"):
            assert a[file] == b[file]


def test_parallel_starts_one_experiment_per_free_worker_and_a_ready_dependent_first(tmp_path):
    """With two workers at most two experiments are started at a time, and one that becomes
    ready later (a dependent of a long chain) starts before queued experiments of lower rank."""
    folder = tmp_path / "exp"
    specs = [write_spec(folder, "head")]
    specs += [write_spec(folder, f"short{i}") for i in range(4)]
    specs.append(write_spec(folder, "tail", extra="depends_on: [head]\n"))
    log: list[str] = []
    out = tmp_path / "out"
    run_specs(specs, out)
    for name, seconds in (("head", 9.0), ("tail", 30.0)):  # earlier runs' times: a long chain
        (out / name / "run.log").write_text(f"total: {seconds} s\n")
    run_specs(specs, out, jobs=2, force=True, progress=log.append)
    started = [line for line in log if line.startswith("started ")]
    assert started[0].startswith("started head ")
    ended = [line for line in log if line.startswith("[")]
    events = [("start" if line.startswith("started ") else "end") for line in log
              if line.startswith(("started ", "["))]  # fmt: skip
    running = peak = 0
    for e in events:
        running += 1 if e == "start" else -1
        peak = max(peak, running)
    assert peak <= 2
    # completion lines are numbered as the experiments end: 1, 2, ... in the order printed
    assert [int(line[1:].split("/")[0]) for line in ended] == list(range(1, len(specs) + 1))
    order = [line.split(" ")[1] for line in started]
    head_done = next(i for i, line in enumerate(log) if "head:" in line)
    after = [line.split(" ")[1] for line in log[head_done:] if line.startswith("started ")]
    assert after[0] == "tail", (order, after)


def test_current_experiments_are_kept_without_a_worker_and_dependents_follow(tmp_path, monkeypatch):
    """With every result current no worker process starts (the cache is verified in this
    process); a changed experiment runs, and so does what depends on it, not the rest."""
    folder = tmp_path / "exp"
    specs = [
        write_spec(folder, "one"),
        write_spec(folder, "two", n=45),
        write_spec(folder, "three", extra="depends_on: [one]\n"),
    ]
    out = tmp_path / "results"
    assert [o.status for o in run_specs(specs, out, jobs=2)] == ["ran"] * 3

    def no_pool(*args, **kwargs):
        raise AssertionError("a worker pool was started")

    with monkeypatch.context() as patch:
        patch.setattr(parallel.concurrent.futures, "ProcessPoolExecutor", no_pool)
        assert [o.status for o in run_specs(specs, out, jobs=2)] == ["cached"] * 3
    specs[0].write_text(specs[0].read_text().replace("n_samples: 60", "n_samples: 61"))
    assert [o.status for o in run_specs(specs, out, jobs=2)] == ["ran", "cached", "ran"]


if "runner_test_reads_file" not in analyses.names():
    analyses.register(
        AnalysisDef(
            "runner_test_reads_file",
            _TableConfig,
            _table_analysis,
            input_files=("side.yaml",),
            cost=_no_cost,
        )
    )


def test_a_declared_input_file_enters_the_cache_key(tmp_path):
    spec = tmp_path / "exp" / "reads.yaml"
    spec.parent.mkdir()
    spec.write_text("kind: analysis\nanalysis: runner_test_reads_file\ntitle: r\nconfig: {n: 2}\n")
    side = spec.parent / "side.yaml"
    side.write_text("a: 1\n")
    out = tmp_path / "results"
    assert [o.status for o in run_specs([spec], out)] == ["ran"]
    assert [o.status for o in run_specs([spec], out)] == ["cached"]
    side.write_text("a: 2\n")
    assert [o.status for o in run_specs([spec], out)] == ["ran"]
    stored = json.loads((out / "reads" / "provenance.json").read_text())
    assert set(stored["inputs"]) == {"side.yaml"}
