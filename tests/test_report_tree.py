"""A small results tree in the contract's layout, built from real simulations, for the
report tests; and tests of the tree reader ``rwp.report.results``.

The tree is written the way the runner writes it (metrics.csv with shortest round-trip
floats, long-format trajectories.parquet, manifest.json, provenance.json, figures as PNG+SVG).
"""

from __future__ import annotations

import hashlib
import json
import shutil
from pathlib import Path
from types import SimpleNamespace

import numpy as np
import pandas as pd
import pytest

from rwp.metrics import Band, summarise
from rwp.model import Plant
from rwp.report.figures import experiment_captions, experiment_figures, save_figure
from rwp.report.results import (
    ReportInputError,
    load_claims,
    load_deviations,
    load_experiments,
)
from rwp.runs.tables import TRAJECTORIES_FILE, csv_text
from tests.numpy_sim import simulate

N_SAMPLES = 300
PLANT = Plant()

#: (name, setup, figure kind, x1_0 deg, u_bound, controllers [(label, law, params, options)],
#:  q21 sweep or None, reference on, trajectories on)
SIMULATIONS = (
    (
        "fig2_as_printed",
        "as_printed",
        "fig2",
        76.0,
        10.0,
        [("IOC", "ioc", {"q22": 1.2e6}, {"f_variant": "paper"})],
        [5e6, 20e6, 35e6],
        True,
        True,
    ),
    (
        "fig2_small_angle",
        "reading",
        "fig2",
        np.degrees(0.12),
        10.0,
        [("IOC", "ioc", {"q22": 1.2e6}, {"f_variant": "paper"})],
        [5e6, 20e6, 35e6],
        False,
        True,
    ),
    (
        "fig3_as_printed",
        "as_printed",
        "fig3",
        76.0,
        10.0,
        [
            ("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {"f_variant": "paper"}),
            ("Lyapunov", "lyapunov", {"k1": 3500.0, "k2": 135.0}, {"scaling": "printed"}),
            (
                "IDA-PBC",
                "idapbc",
                {"j1": -1.0, "alpha": 3500.0, "r2": 135.0},
                {"scaling": "printed"},
            ),
        ],
        None,
        True,
        True,
    ),
    (
        "fig3_reconstructed",
        "reconstructed",
        "fig3",
        np.degrees(0.12),
        10.0,
        [
            ("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {"f_variant": "paper"}),
            ("Lyapunov", "lyapunov", {"k1": 3500.0, "k2": 135.0}, {"scaling": "ref8"}),
        ],
        None,
        False,
        True,
    ),
    (
        "bound_sweep",
        "reading",
        "none",
        np.degrees(0.12),
        None,
        [("IOC", "ioc", {"q21": 32e6, "q22": 1.2e6}, {"f_variant": "paper"})],
        None,
        False,
        False,
    ),
)

SETUP_TEXT = {
    "as_printed": "every number as printed in Section 4 and Appendix 1",
    "reading": "x1(0) = 0.12 rad as in ref. [8]",
    "reconstructed": "found after the fact by the reconstruction search",
}


def expand_runs(controllers, q21s, x1_0_deg, u_bound):
    """Expand controllers x q21 into (label, law, params, options) runs."""
    out = []
    for label, law, params, options in controllers:
        for q21 in q21s or [None]:
            p = dict(params)
            if q21 is not None:
                p["q21"] = q21
            out.append((label, law, p, options))
    return out


def simulate_experiment(name, setup, x1_0_deg, u_bound, runs, with_ref, n=N_SAMPLES):
    """metrics rows and long-format trajectories for a list of runs."""
    rows, trajs = [], []
    U = np.inf if u_bound is None else u_bound
    for run_id, (label, law, params, options) in enumerate(runs):
        x0 = np.array([[np.radians(x1_0_deg), 0.0]])
        tr = simulate(law, x0, n, params=params, options=options, plant=PLANT, u_bound=U)
        summary = {key: value[0] for key, value in summarise(tr, Band(), Band()).items()}
        row = {
            "run_id": run_id,
            "experiment": name,
            "setup": setup,
            "controller": label,
            "law": law,
            "f_variant": options.get("f_variant", ""),
            "scaling": options.get("scaling", ""),
            "q21": params.get("q21", np.nan),
            "q22": params.get("q22", np.nan),
            "k1": params.get("k1", np.nan),
            "x1_0_rad": np.radians(x1_0_deg),
            "x1_0_deg": x1_0_deg,
            "x2_0": 0.0,
            "u_bound": U,
            "a": PLANT.a,
            "b": PLANT.b,
            "c": PLANT.c,
            "Ts": PLANT.Ts,
            "n_samples": n,
            "band_kind": "relative",
            "band_value": 0.02,
            "holding_limit_deg": np.degrees(np.arcsin(PLANT.b * 10.0 / PLANT.a)),
            **summary,
        }
        k = np.arange(n)
        frame = {
            "run_id": run_id,
            "k": k,
            "t": k * PLANT.Ts,
            "x1": tr.x1[0],
            "x2": tr.x2[0],
            "u": tr.u[0],
            "wheel_speed": tr.wheel_speed[0],
        }
        if with_ref:
            wobble = 1e-3 * np.sin(k / 20.0)
            for sig in ("x1", "x2", "u", "wheel_speed"):
                frame[f"{sig}_ref"] = frame[sig] + wobble
            row.update(
                ref_settling_time_s=summary["settling_time_s"],
                ref_overshoot_pct=summary["overshoot_pct"],
                ref_max_abs_dx1=1e-3,
                ref_max_abs_dx2=1e-3,
                ref_d_settling_time_s=0.0 if np.isfinite(summary["settling_time_s"]) else np.nan,
                ref_d_overshoot_pct=0.0,
            )
        rows.append(row)
        trajs.append(pd.DataFrame(frame))
    return pd.DataFrame(rows), pd.concat(trajs, ignore_index=True)


def write_manifest(folder: Path, manifest: dict) -> None:
    """``manifest.json`` of a hand-made experiment folder, with the ``files`` digests the
    runner records (the report reads only files listed there with their digest)."""
    files = {
        p.relative_to(folder).as_posix(): hashlib.sha256(p.read_bytes()).hexdigest()
        for p in sorted(folder.rglob("*"))
        if p.is_file() and p.name not in ("manifest.json", "run.log")
    }
    (folder / "manifest.json").write_text(json.dumps({**manifest, "files": files}, indent=2))


def _write_csv(df: pd.DataFrame, path: Path) -> None:
    path.write_text(csv_text(df), encoding="utf-8")


def _provenance(name: str, inputs: dict | None = None) -> dict:
    """A record shaped like ``rwp.runs.provenance.build_provenance``'s."""
    return {
        "experiment": name,
        "spec_file": f"experiments/{name}.yaml",
        "spec_sha256": hashlib.sha256(name.encode()).hexdigest(),
        "code_hash": "feedfacecafe",
        "inputs": inputs or {},
        "rwp_version": "0.1.0",
        "git": {"commit": "0123456789abcdef0123456789abcdef01234567", "dirty": False},
        "python": "3.11.9",
        "platform": {"system": "Linux", "machine": "x86_64"},
        "packages": {"numpy": "2.4.0", "matplotlib": "3.11.2", "numba": None},
    }


def build_tree(
    root: Path,
    *,
    claims: bool = True,
    deviations: bool = True,
) -> tuple[Path, Path]:
    """Write ``root/results`` and ``root/experiments``; returns both folders."""
    results = root / "results"
    experiments = root / "experiments"
    results.mkdir(parents=True)
    experiments.mkdir(parents=True)
    for name, setup, kind, x1_0, U, ctrls, q21s, with_ref, with_traj in SIMULATIONS:
        folder = results / name
        folder.mkdir()
        runs = expand_runs(ctrls, q21s, x1_0, U)
        metrics, traj = simulate_experiment(name, setup, x1_0, U, runs, with_ref)
        _write_csv(metrics, folder / "metrics.csv")
        title = name.replace("_", " ").capitalize()
        spec = SimpleNamespace(
            title=title,
            setup=setup,
            reading=SETUP_TEXT[setup],
            figure=SimpleNamespace(kind=kind, title=None),
        )
        figures = []
        if with_traj:
            traj.to_parquet(folder / TRAJECTORIES_FILE, index=False, compression="zstd")
            captions = experiment_captions(spec, metrics)
            for key, fig in experiment_figures(spec, metrics, traj).items():
                png, svg = save_figure(fig, folder, key)
                figures.append({"file": png.name, "svg": svg.name, "caption": captions[key]})
        manifest = {
            "name": name,
            "title": title,
            "kind": "simulation",
            "setup": setup,
            "reading": SETUP_TEXT[setup],
            "description": f"Description of {name}.\n\nUses Ts*a*x2 + x1, <b>not markup</b>, "
            "_under_ and [8].",
            "spec_file": f"experiments/{name}.yaml",
            "tables": [],
            "figures": figures,
        }
        (folder / "provenance.json").write_text(json.dumps(_provenance(name), indent=2))
        write_manifest(folder, manifest)
    _write_analysis(results / "ts_study")
    if claims:
        _write_csv(_claims(), results / "claims.csv")
    if deviations:
        (experiments / "deviations.yaml").write_text(DEVIATIONS_YAML)
    return results, experiments


def copy_of_tree(
    tmp_path_factory: pytest.TempPathFactory,
    dest: Path,
    *,
    claims: bool = True,
    deviations: bool = True,
) -> tuple[Path, Path]:
    """A copy of one tree built once per test session: ``dest/results``, ``dest/experiments``."""
    master = tmp_path_factory.getbasetemp() / "report-tree-master"
    if not (master / "complete").exists():
        shutil.rmtree(master, ignore_errors=True)
        build_tree(master)
        (master / "complete").touch()
    results, experiments = dest / "results", dest / "experiments"
    shutil.copytree(master / "results", results)
    shutil.copytree(master / "experiments", experiments)
    if not claims:
        (results / "claims.csv").unlink()
    if not deviations:
        (experiments / "deviations.yaml").unlink()
    return results, experiments


def _write_analysis(folder: Path) -> None:
    from matplotlib.figure import Figure

    folder.mkdir()
    ts = np.array([1e-3, 5e-4, 1e-4])
    table = pd.DataFrame({"Ts": ts, "max_abs_dx1": 0.3 * ts, "observed_order": [np.nan, 1.0, 1.0]})
    _write_csv(table, folder / "order.csv")
    fig = Figure()
    ax = fig.subplots()
    ax.loglog(ts, 0.3 * ts, "o-")
    png, svg = save_figure(fig, folder, "order")
    manifest = {
        "name": "ts_study",
        "title": "Discretisation study",
        "kind": "analysis",
        "setup": "",
        "reading": "",
        "description": "Euler error against the continuous reference for three Ts.",
        "spec_file": "experiments/ts_study.yaml",
        "tables": [{"file": "order.csv", "caption": "Observed order of the Euler error."}],
        "figures": [{"file": png.name, "svg": svg.name, "caption": "Error against Ts."}],
    }
    (folder / "summary.json").write_text(json.dumps({"observed_order": 1.0, "n_ts": 3}))
    inputs = {"fig2_as_printed/metrics.csv": hashlib.sha256(b"m").hexdigest()}
    (folder / "provenance.json").write_text(json.dumps(_provenance("ts_study", inputs)))
    write_manifest(folder, manifest)


def _claims() -> pd.DataFrame:
    return pd.DataFrame(
        [
            (
                "fig3_ioc_370ms",
                "as_printed",
                "fig3_as_printed",
                "370 ms",
                "inf",
                "not reproduced",
                "IOC does not settle: the bar falls",
            ),
            (
                "fig3_ioc_370ms",
                "reconstructed",
                "fig3_reconstructed",
                "370 ms",
                "0.371",
                "reproduced",
                "within 10 %",
            ),
            (
                "q_printed_symmetric",
                "as_printed",
                "ts_study",
                "Q = Q^T > 0",
                "q12 != q21",
                "not applicable",
                "printed Q is not symmetric",
            ),
        ],
        columns=["claim_id", "setup", "experiment", "published", "measured", "verdict", "reason"],
    )


DEVIATIONS_YAML = """\
- id: appendix_f_row1
  where: "Appendix 1, line 12"
  paper_says: "f1 = Ts x2 + x1 (Eq. (6))"
  other_says: "fxk(1) = Ts a x2 + x1 | typo"
  effect: "unsaturated run diverges"
  experiment: fig3_as_printed
- id: initial_angle
  where: "Section 4 and Appendix 1"
  paper_says: "x1(0) = 76 deg"
  effect: "beyond the holding limit of 7.9 deg"
  experiment: fig2_as_printed
  note: "an extra key"
"""


@pytest.fixture(scope="module")
def tree(tmp_path_factory) -> tuple[Path, Path]:
    return copy_of_tree(tmp_path_factory, tmp_path_factory.mktemp("tree"))


def test_experiments_come_simulations_first_in_setup_order(tree):
    results, _ = tree
    exps = load_experiments(results)
    assert [e.name for e in exps] == [
        "fig2_as_printed",
        "fig3_as_printed",
        "bound_sweep",
        "fig2_small_angle",
        "fig3_reconstructed",
        "ts_study",
    ]
    kinds = {e.name: e.figure_kind() for e in exps}
    assert kinds["fig2_as_printed"] == "fig2"
    assert kinds["fig3_reconstructed"] == "fig3"
    assert kinds["bound_sweep"] is None


def test_metrics_read_back_inf_and_booleans(tree):
    results, _ = tree
    exp = {e.name: e for e in load_experiments(results)}["fig2_as_printed"]
    metrics = exp.metrics()
    assert metrics["fell"].dtype == bool
    assert metrics["fell"].all()  # 76 deg is beyond the 7.9 deg holding limit
    assert np.isinf(metrics["settling_time_s"]).all()
    assert exp.trajectories()["run_id"].nunique() == 3


def test_optional_inputs_absent_are_none(tmp_path):
    assert load_claims(tmp_path) is None
    assert load_deviations(tmp_path) is None


def test_deviations_keep_every_key(tree):
    _, experiments = tree
    entries = load_deviations(experiments)
    assert [e["id"] for e in entries] == ["appendix_f_row1", "initial_angle"]
    assert entries[1]["note"] == "an extra key"


@pytest.mark.parametrize(
    ("text", "message"),
    [("- [1, 2]\n", "entry 0 must be a mapping"), ("a: [\n", "invalid YAML"), ("7\n", "list")],
)
def test_bad_deviations_name_the_file(tmp_path, text, message):
    (tmp_path / "deviations.yaml").write_text(text)
    with pytest.raises(ReportInputError, match=message) as info:
        load_deviations(tmp_path)
    assert "deviations.yaml" in str(info.value)
    assert "\n" not in str(info.value)


def test_claims_without_verdict_column_are_refused(tmp_path):
    pd.DataFrame({"claim_id": ["x"], "setup": ["s"]}).to_csv(tmp_path / "claims.csv")
    with pytest.raises(ReportInputError, match="claims.csv: missing column 'published'"):
        load_claims(tmp_path)


def test_manifest_without_title_is_refused(tmp_path):
    (tmp_path / "exp").mkdir()
    (tmp_path / "exp" / "manifest.json").write_text(json.dumps({"name": "exp", "kind": "x"}))
    with pytest.raises(ReportInputError, match="manifest.json: missing field 'title'"):
        load_experiments(tmp_path)
