"""Result tables: shortest round-trip CSV floats, block-by-block writing, Parquet trajectories,
their readers, and the streamed simulation tables against the in-memory computation."""

from __future__ import annotations

import hashlib
import json

import numpy as np
import pandas as pd
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from rwp.runs import cache, simulation, tables
from rwp.runs.executors import SerialExecutor
from rwp.runs.expand import expand, expand_blocks
from rwp.runs.provenance import build_provenance
from rwp.runs.streaming import write_simulation
from rwp.spec.load import load_spec

floats = st.floats(allow_nan=True, allow_infinity=True, width=64)


def _cuts(draw_sizes: list[int], n: int) -> list[slice]:
    edges, at = [0], 0
    for size in draw_sizes:
        at = min(n, at + size)
        edges.append(at)
    edges.append(n)
    return [slice(a, b) for a, b in zip(edges, edges[1:], strict=False) if b > a]


@settings(max_examples=60, deadline=None)
@given(
    values=st.lists(floats, min_size=1, max_size=40),
    sizes=st.lists(st.integers(1, 10), max_size=6),
)
def test_csv_stores_every_float_exactly_whatever_the_blocks(tmp_path_factory, values, sizes):
    folder = tmp_path_factory.mktemp("csv")
    n = len(values)
    frame = pd.DataFrame(
        {
            "run_id": np.arange(n),
            "x": np.array(values, dtype=float),
            "fell": np.arange(n) % 2 == 0,
            "law": ["ioc"] * n,
        }
    )
    with tables.MetricsWriter(folder / tables.METRICS_FILE, list(frame.columns)) as writer:
        for part in _cuts(sizes, n):
            writer.write(frame.iloc[part])
    text = (folder / tables.METRICS_FILE).read_text(encoding="utf-8")
    assert text == tables.csv_text(frame)  # blocks do not change the file
    back = tables.read_metrics(folder)
    stored, computed = back["x"].to_numpy(dtype=float), frame["x"].to_numpy()
    assert np.array_equal(stored, computed, equal_nan=True)
    assert np.array_equal(np.signbit(stored), np.signbit(computed))  # -0.0 stays -0.0
    assert back["fell"].tolist() == frame["fell"].tolist()


def _signals(rng: np.random.Generator, runs: int, n: int, names: list[str]):
    raw = rng.standard_normal((runs, n)) * 10.0 ** rng.integers(-300, 300, (runs, n))
    return {name: raw * (i + 1) for i, name in enumerate(names)}


def test_parquet_trajectories_are_exact_deterministic_and_block_independent(tmp_path):
    rng = np.random.default_rng(1)
    runs, n = 7, 13
    names = tables.trajectory_columns(True)[3:]
    signals = _signals(rng, runs, n, names)
    signals["x1"][2, 3] = np.inf
    signals["u"][4, 5] = np.nan
    Ts = rng.uniform(1e-4, 1e-2, runs)
    ids = np.arange(100, 100 + runs)
    folders = []
    for name, cuts in (
        ("a", [slice(0, runs)]),
        ("b", [slice(0, runs)]),
        ("c", _cuts([2, 3], runs)),
    ):
        folder = tmp_path / name
        folder.mkdir()
        with tables.TrajectoryWriter(folder / tables.TRAJECTORIES_FILE, True) as writer:
            for part in cuts:
                writer.write(ids[part], Ts[part], {k: v[part] for k, v in signals.items()})
        folders.append(folder)
    a, b, c = (f / tables.TRAJECTORIES_FILE for f in folders)
    assert a.read_bytes() == b.read_bytes()  # a rerun writes the same bytes
    frame = tables.read_trajectories(folders[0])
    assert list(frame.columns) == tables.trajectory_columns(True)
    assert frame["run_id"].dtype == np.int64 and frame["k"].dtype == np.int64
    for key in names:
        assert np.array_equal(frame[key].to_numpy(), signals[key].ravel(), equal_nan=True), key
    k = np.arange(n)
    assert np.array_equal(frame["t"].to_numpy(), (k[None, :] * Ts[:, None]).ravel())
    pd.testing.assert_frame_equal(tables.read_trajectories(folders[2]), frame, check_exact=True)
    picked = tables.read_trajectories(folders[0], columns=["run_id", "k", "x1"], run_ids=[103])
    assert list(picked.columns) == ["run_id", "k", "x1"]
    assert picked["run_id"].unique().tolist() == [103]
    assert np.array_equal(picked["x1"].to_numpy(), signals["x1"][3])


def test_readers_name_the_file_when_it_is_missing_or_broken(tmp_path):
    with pytest.raises(FileNotFoundError, match="metrics.csv"):
        tables.read_metrics(tmp_path)
    with pytest.raises(FileNotFoundError, match="trajectories.parquet"):
        tables.read_trajectories(tmp_path)
    (tmp_path / tables.TRAJECTORIES_FILE).write_bytes(b"not parquet")
    with pytest.raises(tables.ResultFileError, match="trajectories.parquet"):
        tables.read_trajectories(tmp_path)


def test_a_folder_of_the_older_csv_trajectories_is_still_read(tmp_path):
    old = pd.DataFrame({"run_id": [0, 0, 1], "k": [0, 1, 0], "x1": [0.1, 0.2, 0.3]})
    old.to_csv(tmp_path / tables.LEGACY_TRAJECTORIES_FILE, index=False)
    back = tables.read_trajectories(tmp_path, columns=["run_id", "x1"], run_ids=[0])
    assert back["x1"].tolist() == [0.1, 0.2]


SPEC = """\
title: "Streaming test"
setup: reading
reading: "IOC swept over q21 and q22, and one Lyapunov run"
n_samples: 60
initial_state: {x1: 0.13, x2: 0.0, unit: rad}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
  - label: Lyapunov
    law: lyapunov
sweep:
  q21: [1.0e+7, 3.2e+7, 5.0e+7]
  q22: [3.0e+5, 1.2e+6, 5.0e+6]
reference: {enabled: REF}
outputs: {trajectories: true}
"""


def _streamed(tmp_path, spec, with_reference):
    folder = tmp_path / "streamed"
    folder.mkdir()
    out = write_simulation(
        spec,
        "stream",
        {},
        SerialExecutor(),
        with_reference=with_reference,
        metrics_path=folder / tables.METRICS_FILE,
        trajectories_path=folder / tables.TRAJECTORIES_FILE,
    )
    return folder, out


@pytest.mark.parametrize(
    ("with_reference", "runs_per_block"), [(True, None), (False, None), (False, 3)]
)
def test_streamed_tables_equal_the_in_memory_computation(
    tmp_path, monkeypatch, with_reference, runs_per_block
):
    """The files hold exactly what ``simulate_runs`` computes in memory: one block (with and
    without the reference), and blocks of 3 runs (chunks cut at block edges; no reference,
    whose batch integration depends on the batches)."""
    path = tmp_path / "stream.yaml"
    path.write_text(SPEC.replace("REF", str(with_reference).lower()), encoding="utf-8")
    spec = load_spec(path)
    if runs_per_block is not None:
        monkeypatch.setattr(simulation, "SAMPLES_PER_CHUNK", runs_per_block * spec.n_samples)
    folder, out = _streamed(tmp_path, spec, with_reference)
    runs = expand(spec, "stream")
    assert out.n_runs == len(runs) == 10
    memory = simulation.simulate_runs(spec, runs, SerialExecutor(), with_reference=with_reference)
    text = (folder / tables.METRICS_FILE).read_text(encoding="utf-8")
    assert text == tables.csv_text(memory.metrics)
    assert memory.trajectories is not None
    pd.testing.assert_frame_equal(
        tables.read_trajectories(folder), memory.trajectories, check_exact=True
    )
    stored = tables.read_metrics(folder)
    for column in ("settling_time_s", "overshoot_pct", "final_abs_x1"):
        assert np.array_equal(stored[column], memory.metrics[column], equal_nan=True), column
    blocks = list(expand_blocks(spec, "stream", {}, 4))
    assert [len(b) for b in blocks] == [4, 4, 2]
    # (a block whose option column is all empty holds None in an object column, not NaN
    # in a string column: the same CSV)
    assert tables.csv_text(pd.concat(blocks, ignore_index=True)) == tables.csv_text(runs)


def test_results_of_another_output_format_are_not_served_from_the_cache(tmp_path, monkeypatch):
    spec = tmp_path / "s.yaml"
    spec.write_text("title: x\n", encoding="utf-8")
    folder = tmp_path / "s"
    folder.mkdir()
    provenance = build_provenance("s", spec, {}, code="c")
    assert provenance["output_formats"] == tables.OUTPUT_FORMATS
    (folder / "provenance.json").write_text(json.dumps(provenance), encoding="utf-8")
    digest = hashlib.sha256((folder / "provenance.json").read_bytes()).hexdigest()
    manifest = {"files": {"provenance.json": digest}}
    (folder / "manifest.json").write_text(json.dumps(manifest), encoding="utf-8")
    assert cache.is_current(folder, provenance)
    monkeypatch.setitem(tables.OUTPUT_FORMATS, "trajectories", "csv-%.10g/0")
    assert not cache.is_current(folder, build_provenance("s", spec, {}, code="c"))
