"""``extends:``: a spec that states only how it differs from another, deep-merged, validated
after merging, and recorded (merged) in provenance."""

from __future__ import annotations

import json
import shutil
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
    assert spec.title == "[inherited from base.yaml] base" and spec.setup == "reading"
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
    assert load_spec(tmp_path / "s8.yaml").title == "[inherited from s0.yaml] base"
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


def test_controllers_merge_by_label():
    base = {"controllers": [{"label": "A", "law": "ioc", "params": {"q21": 1.0, "q22": 2.0}},
                            {"label": "B", "law": "lqr"}]}  # fmt: skip
    leaf = {"controllers": [{"label": "A", "params": {"q22": 3.0}}, {"label": "C", "law": "lqr"}]}
    assert deep_merge(base, leaf)["controllers"] == [
        {"label": "A", "law": "ioc", "params": {"q21": 1.0, "q22": 3.0}},
        {"label": "B", "law": "lqr"},
        {"label": "C", "law": "lqr"},
    ]
    assert base["controllers"][0]["params"] == {"q21": 1.0, "q22": 2.0}  # not modified
    nested = {"config": {"controllers": [{"label": "A", "law": "ioc"}]}}
    assert deep_merge(nested, {"config": {"controllers": [{"label": "B"}]}}) == {
        "config": {"controllers": [{"label": "B"}]}  # only the spec's own list merges by label
    }


IOC = {"label": "IOC", "law": "ioc", "params": {"q21": 3.2e7, "q22": 1.2e6}}
LYAPUNOV = {"label": "Lyapunov", "law": "lyapunov", "params": {"k1": 3500.0, "k2": 135.0}}
IDAPBC = {"label": "IDA-PBC", "law": "idapbc",
          "params": {"j1": -1.0, "alpha": 3500.0, "r2": 135.0}}  # fmt: skip
LQR = {"label": "LQR", "law": "lqr", "params": {"q1": 1.0e4, "q2": 1.0e2, "r": 1.0},
       "options": {}}  # fmt: skip
#: The controllers the readings repeated in full before they stated only their change.
RESOLVED = {
    "fig2_appendix_f": [{**IOC, "params": {"q22": 1.2e6}, "options": {"f_variant": "appendix"}}],
    "fig3_appendix_f": [
        {**IOC, "options": {"f_variant": "appendix"}},
        {**LYAPUNOV, "options": {"scaling": "printed"}},
        {**IDAPBC, "options": {"scaling": "printed"}},
        LQR,
    ],
    "fig3_scaling_ref8": [
        {**IOC, "options": {"f_variant": "paper"}},
        {**LYAPUNOV, "options": {"scaling": "ref8"}},
        {**IDAPBC, "options": {"scaling": "ref8"}},
        LQR,
    ],
}


@pytest.mark.parametrize("stem", list(RESOLVED))
def test_a_committed_reading_states_only_the_controllers_it_changes(stem):
    path = EXPERIMENTS / f"{stem}.yaml"
    text = path.read_text(encoding="utf-8")
    assert "law:" not in text and "params:" not in text
    spec = load_spec(path)
    assert [c.model_dump() for c in spec.controllers] == RESOLVED[stem]


def test_a_spec_anywhere_extends_a_replication_spec(tmp_path):
    leaf = write(tmp_path / "mine", "leaf.yaml",
                 'extends: fig3_as_printed\nsetup: exploration\nu_bound: 85.0\n'
                 "controllers:\n  - {label: IOC, params: {q21: 3.0e+7}}\n")  # fmt: skip
    spec = load_spec(leaf)
    printed = load_spec(EXPERIMENTS / "fig3_as_printed.yaml")
    assert spec.u_bound == 85.0 and spec.setup == "exploration"
    assert spec.controllers[0].params == {"q21": 3.0e7, "q22": 1.2e6}
    assert spec.controllers[1:] == printed.controllers[1:]
    assert spec.plant == printed.plant and spec.sweep == printed.sweep


def test_a_spec_beside_comes_before_the_replication_one(tmp_path):
    write(tmp_path, "fig3_as_printed.yaml", BASE)
    leaf = write(tmp_path, "leaf.yaml", "extends: fig3_as_printed\n")
    assert load_spec(leaf).title == "[inherited from fig3_as_printed.yaml] base"


@pytest.mark.parametrize(
    ("target", "needle"),
    [
        ("fig3_as_printd", "not found beside this spec nor in the replication "
                           "(did you mean 'fig3_as_printed'?)"),  # fmt: skip
        ("claims", "not found beside this spec nor in the replication"),
        ("fig3_as_printd.yaml", "fig3_as_printd.yaml not found beside this spec nor in the "
                                "replication (did you mean 'fig3_as_printed'?)"),  # fmt: skip
        ("nothing_like_it", "name a spec beside this one or a replication spec by its stem "
                            "(e.g. fig3_as_printed;"),  # fmt: skip
        ("../experiments/fig3_as_printed", "not a path"),
        ("experiments/fig3_as_printed.yaml", "not a path"),
        (str(EXPERIMENTS / "fig3_as_printed.yaml"), "not a path"),
        (".hidden", "not a path"),
    ],
)
def test_extends_outside_the_folder_only_by_a_replication_stem(tmp_path, target, needle):
    leaf = write(tmp_path, "leaf.yaml", f"extends: {target}\n")
    with pytest.raises(SpecError, match="leaf.yaml: extends") as info:
        load_spec(leaf)
    assert needle in str(info.value) and "\n" not in str(info.value)


def test_a_linked_base_is_refused(tmp_path):
    (tmp_path / "base.yaml").symlink_to(EXPERIMENTS / "fig3_as_printed.yaml")
    leaf = write(tmp_path, "leaf.yaml", "extends: base.yaml\n")
    with pytest.raises(SpecError, match="base.yaml is a symbolic link"):
        load_spec(leaf)


@pytest.mark.parametrize("stem", ["fig3_bound85", "fig2_x0_7p6deg", "fig3_scaling_ref8"])
def test_a_replication_spec_copied_out_of_the_repository_runs_as_it_is(tmp_path, stem):
    """Its ``extends: fig?_as_printed.yaml`` names a file that is not beside the copy: the
    replication's spec of that stem is the base, and the copy loads as the original."""
    copy = tmp_path / "elsewhere" / f"{stem}.yaml"
    copy.parent.mkdir()
    shutil.copy(EXPERIMENTS / f"{stem}.yaml", copy)
    assert "extends: fig" in copy.read_text(encoding="utf-8")
    assert load_spec(copy) == load_spec(EXPERIMENTS / f"{stem}.yaml")


def test_the_hint_for_a_base_not_found_is_never_the_other_figure(tmp_path):
    leaf = write(tmp_path, "leaf.yaml", "extends: fig3_as_printd.yaml\n")
    with pytest.raises(SpecError) as info:
        load_spec(leaf)
    assert "'fig3_as_printed'" in str(info.value) and "fig2" not in str(info.value)


VARIANT = "extends: fig3_bound85\nsetup: exploration\nu_bound: 50.0\n"


def test_a_variant_marks_the_prose_it_inherits_and_drops_the_reading(tmp_path):
    """An exploration variant of a reading: the base's title, description and figure title
    are kept marked as the base's, its reading (of a setup the variant is not) dropped."""
    base = load_spec(EXPERIMENTS / "fig3_bound85.yaml")
    spec = load_spec(write(tmp_path, "mine.yaml", VARIANT))
    mark = "[inherited from fig3_bound85.yaml] "
    assert spec.title == mark + base.title
    assert spec.description == mark + base.description
    assert spec.figure.title == mark + base.figure.title
    assert spec.figure.kind == base.figure.kind and spec.reading == ""
    assert spec.u_bound == 50.0


def test_prose_a_variant_states_is_its_own_and_a_reading_variant_marks_the_reading(tmp_path):
    own = write(tmp_path, "own.yaml", VARIANT + 'title: "mine"\ndescription: ""\n'
                'figure: {title: "my figure"}\n')  # fmt: skip
    spec = load_spec(own)
    assert (spec.title, spec.description, spec.figure.title) == ("mine", "", "my figure")
    reading = load_spec(write(tmp_path, "r.yaml", "extends: fig3_bound85\nu_bound: 90.0\n"))
    assert reading.setup == "reading"
    assert reading.reading.startswith("[inherited from fig3_bound85.yaml] bound |u| <= 85")


def test_a_long_inherited_title_stays_within_the_line_limit(tmp_path):
    write(tmp_path, "base.yaml", BASE.replace('title: "base"', f'title: "{"t" * 300}"'))
    spec = load_spec(write(tmp_path, "leaf.yaml", "extends: base.yaml\n"))
    assert len(spec.title) == 300 and spec.title.endswith("\u2026")


def test_the_variants_report_prints_the_inherited_prose_marked(tmp_path):
    from rwp.report.single import render_single

    spec = write(tmp_path, "mine.yaml", VARIANT.replace("u_bound: 50.0", "n_samples: 60"))
    out = tmp_path / "runs"
    run_specs([spec], out)
    markdown, _ = render_single(spec, out)
    text = markdown.read_text(encoding="utf-8")
    assert "\\[inherited from fig3_bound85.yaml\\] Section 4.2" in text
    assert "reading: bound" not in text and "**reading**" not in text
