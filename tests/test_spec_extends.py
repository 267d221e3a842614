"""``extends:``: a spec that states only how it differs from another, deep-merged, validated
after merging, and recorded (merged) in provenance."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from rwp.claims.evaluate import discover_specs
from rwp.runs.provenance import sha256_file
from rwp.runs.runner import run_specs
from rwp.spec.load import SpecError, deep_merge, load_spec

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

BASE = """\
title: "base"
setup: as_printed
n_samples: 40
plant: {a: 78.4, b: 1.08}
initial_state: {x1: 0.12, unit: rad}
controllers:
  - {label: IOC, law: ioc}
sweep:
  q21: [2.0e+7, 3.0e+7]
figure: {kind: fig3, title: "base figure"}
outputs: {trajectories: false}
"""


def write(folder: Path, name: str, text: str) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / name
    path.write_text(text, encoding="utf-8")
    return path


def test_deep_merge_merges_mappings_and_replaces_the_rest():
    base = {"a": {"x": 1, "y": [1, 2]}, "b": [1], "c": 1}
    assert deep_merge(base, {"a": {"y": [3]}, "b": [], "d": None}) == {
        "a": {"x": 1, "y": [3]}, "b": [], "c": 1, "d": None,
    }  # fmt: skip
    assert base == {"a": {"x": 1, "y": [1, 2]}, "b": [1], "c": 1}  # not modified


def test_a_reading_states_only_what_differs(tmp_path):
    write(tmp_path, "base.yaml", BASE)
    leaf = write(
        tmp_path,
        "leaf.yaml",
        'extends: base.yaml\nsetup: reading\nreading: "b = 2"\nplant: {b: 2.0}\n'
        'figure: {title: "leaf figure"}\n',
    )
    spec = load_spec(leaf)
    assert (spec.plant.a, spec.plant.b) == (78.4, 2.0)
    assert (spec.figure.kind, spec.figure.title) == ("fig3", "leaf figure")
    assert spec.title == "base" and spec.setup == "reading"
    assert spec.sweep["q21"] == [2.0e7, 3.0e7]


def test_validated_after_merging(tmp_path):
    write(tmp_path, "base.yaml", BASE)
    leaf = write(tmp_path, "leaf.yaml", "extends: base.yaml\nsetup: reading\n")
    with pytest.raises(SpecError, match="reading"):  # a reading setup needs its reading
        load_spec(leaf)
    leaf.write_text("extends: base.yaml\nplant: {d: 1.0}\n")
    with pytest.raises(SpecError, match=r"leaf.yaml: plant.d \(line 2\): unknown field"):
        load_spec(leaf)


@pytest.mark.parametrize(
    ("target", "needle"),
    [
        ("../base.yaml", "must name a spec file in the same folder"),
        ("/etc/passwd", "must name a spec file in the same folder"),
        ("[base.yaml]", "must name a spec file in the same folder"),
        ("nowhere.yaml", "nowhere.yaml not found beside this spec"),
        ("leaf.yaml", "extends itself: leaf.yaml -> leaf.yaml"),
    ],
)
def test_bad_extends_are_one_line_errors(tmp_path, target, needle):
    write(tmp_path, "base.yaml", BASE)
    leaf = write(tmp_path, "leaf.yaml", f"extends: {target}\n")
    with pytest.raises(SpecError, match="leaf.yaml: extends") as info:
        load_spec(leaf)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_cycles_and_long_chains_are_refused(tmp_path):
    write(tmp_path, "a.yaml", "extends: b.yaml\n")
    write(tmp_path, "b.yaml", "extends: a.yaml\n")
    with pytest.raises(SpecError, match=r"extends itself: a.yaml -> b.yaml -> a.yaml"):
        load_spec(tmp_path / "a.yaml")
    write(tmp_path, "s0.yaml", BASE)
    for i in range(1, 11):
        write(tmp_path, f"s{i}.yaml", f"extends: s{i - 1}.yaml\n")
    assert load_spec(tmp_path / "s8.yaml").title == "base"
    with pytest.raises(SpecError, match="a chain of more than 8 extends"):
        load_spec(tmp_path / "s10.yaml")


def test_merged_spec_in_provenance_and_a_changed_base_reruns(tmp_path):
    folder = tmp_path / "exp"
    base = write(folder, "base.yaml", BASE)
    leaf = write(folder, "leaf.yaml", 'extends: base.yaml\nsetup: reading\nreading: "r"\n')
    out = tmp_path / "results"
    run_specs([leaf], out)
    provenance = json.loads((out / "leaf" / "provenance.json").read_text())
    assert provenance["spec"]["plant"]["b"] == 1.08 and provenance["spec"]["setup"] == "reading"
    assert [f.rsplit("/", 1)[-1] for f in provenance["extends"]] == ["base.yaml"]
    assert list(provenance["extends"].values()) == [sha256_file(base)]
    (outcome,) = run_specs([leaf], out)
    assert outcome.status == "cached"
    base.write_text(BASE.replace("b: 1.08", "b: 1.2"))
    (outcome,) = run_specs([leaf], out)
    assert outcome.status == "ran"
    provenance = json.loads((out / "leaf" / "provenance.json").read_text())
    assert provenance["spec"]["plant"]["b"] == 1.2


def test_the_committed_readings_extend_their_as_printed_spec():
    stems = {info.stem: info for info in discover_specs(EXPERIMENTS)}
    for path in sorted(EXPERIMENTS.glob("fig[23]_*.yaml")):
        if path.stem.endswith("as_printed"):
            continue
        text = path.read_text(encoding="utf-8")
        assert f"extends: {path.stem[:4]}_as_printed.yaml" in text, path.name
        assert "controllers" not in text or "appendix_f" in path.stem or "scaling" in path.stem
        spec = load_spec(path)
        assert spec.setup in ("reading", "reconstructed")
        assert stems[path.stem].figure == path.stem[:4]  # inherited where not restated
