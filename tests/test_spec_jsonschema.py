"""The JSON Schema of ``rwp schema``: every committed spec passes it (check-jsonschema, and
jsonschema on the YAML 1.2 loader's data), a wrong spec fails it where the loader refuses
it too, and every spec writes its numbers so that YAML 1.1 and 1.2 read the same value."""

from __future__ import annotations

import copy
import json
import shutil
import subprocess
import sys
from pathlib import Path

import jsonschema
import pytest
import yaml

from rwp.replication import experiment_specs
from rwp.spec.json_schema import DIALECT, SCHEMA_ID
from rwp.spec.json_schema import spec_json_schema as json_schema
from rwp.spec.load import SpecError, load_spec
from rwp.spec.safe_yaml import SafeLoader12, load_yaml_file

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SPECS = experiment_specs(EXPERIMENTS)
CHECK_JSONSCHEMA = shutil.which("check-jsonschema") or str(
    Path(sys.executable).parent / "check-jsonschema"
)


@pytest.fixture(scope="module")
def schema() -> dict:
    return json_schema()


@pytest.fixture(scope="module")
def validator(schema):
    jsonschema.Draft202012Validator.check_schema(schema)
    return jsonschema.Draft202012Validator(schema)


def test_the_schema_names_its_dialect_and_id(schema):
    assert schema["$schema"] == DIALECT == "https://json-schema.org/draft/2020-12/schema"
    assert schema["$id"] == SCHEMA_ID


@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_every_committed_spec_passes_the_schema(validator, path):
    errors = [e.message for e in validator.iter_errors(load_yaml_file(path))]
    assert errors == []


def test_the_committed_specs_include_extends_and_analyses():
    texts = [p.read_text(encoding="utf-8") for p in SPECS]
    assert sum("\nextends:" in t for t in texts) >= 10
    assert sum("kind: analysis" in t for t in texts) >= 5


@pytest.mark.skipif(not Path(CHECK_JSONSCHEMA).is_file(), reason="check-jsonschema not installed")
def test_check_jsonschema_passes_the_specs_and_fails_a_misspelt_key(schema, tmp_path):
    schema_file = tmp_path / "spec.schema.json"
    schema_file.write_text(json.dumps(schema), encoding="utf-8")
    run = [CHECK_JSONSCHEMA, "--schemafile", str(schema_file)]
    done = subprocess.run([*run, *map(str, SPECS)], capture_output=True, text=True, timeout=120)
    assert done.returncode == 0, done.stdout + done.stderr
    text = (EXPERIMENTS / "fig3_as_printed.yaml").read_text(encoding="utf-8")
    bad = tmp_path / "misspelt.yaml"
    bad.write_text(text.replace("u_bound:", "u_bond:"), encoding="utf-8")
    leaf = tmp_path / "leaf.yaml"
    leaf.write_text("extends: fig3_as_printed\nn_sample: 500\n", encoding="utf-8")
    for path, key in ((bad, "u_bond"), (leaf, "n_sample")):
        done = subprocess.run([*run, str(path)], capture_output=True, text=True, timeout=120)
        assert done.returncode == 1 and key in done.stdout, done.stdout + done.stderr


def _base() -> dict:
    return load_yaml_file(EXPERIMENTS / "fig3_as_printed.yaml")


def _set(path: tuple, value) -> dict:
    data = copy.deepcopy(_base())
    node = data
    for part in path[:-1]:
        node = node[part]
    node[path[-1]] = value
    return data


def _rename(old: str, new: str) -> dict:
    data = _base()
    data[new] = data.pop(old)
    return data


LEAF = {"extends": "fig3_as_printed", "setup": "reading", "reading": "r"}
CASES = {
    "as printed": (_base(), True),
    "a reading": ({**LEAF, "controllers": [{"label": "IOC", "options": {"f_variant": "appendix"}}]},
                  True),  # fmt: skip
    "misspelt key": (_rename("u_bound", "u_bond"), False),
    "misspelt nested key": (_set(("plant", "Tss"), 1.0e-3), False),
    "misspelt key under extends": ({**LEAF, "n_sample": 5}, False),
    "unknown law": (_set(("controllers", 3, "law"), "lqrr"), False),
    "another law's parameter": (_set(("controllers", 1, "params"), {"q21": 1.0}), False),
    "bad option value": (_set(("controllers", 1, "options"), {"scaling": "half"}), False),
    "option of another law": (_set(("controllers", 3, "options"), {"scaling": "ref8"}), False),
    "parameter outside its domain": (_set(("controllers", 3, "params", "r"), 0.0), False),
    "q22 not positive": (_set(("controllers", 0, "params", "q22"), -1.0), False),
    "Ts too large": (_set(("plant", "Ts"), 0.5), False),
    "a not positive": (_set(("plant", "a"), 0.0), False),
    "u_bound too large": (_set(("u_bound",), 1.0e9), False),
    "control character in a title": (_set(("title",), "Fig. 3 \x1b[31mred"), False),
    "newline in a label": (_set(("controllers", 0, "label"), "I\nOC"), False),
    "unknown sweep key": (_set(("sweep",), {"zeta": [1.0]}), False),
    "extends a path": ({**LEAF, "extends": "../fig3_as_printed.yaml"}, False),
    "unknown analysis": ({"kind": "analysis", "analysis": "serch", "title": "t"}, False),
    "analysis config key": (
        {**load_yaml_file(EXPERIMENTS / "roa.yaml"), "config": {"symetric": True}}, False
    ),
}


@pytest.mark.parametrize("name", list(CASES))
def test_the_schema_and_the_loader_agree(validator, tmp_path, name):
    data, valid = CASES[name]
    path = tmp_path / "case.yaml"
    path.write_text(yaml.safe_dump(data, allow_unicode=True), encoding="utf-8")
    schema_ok = validator.is_valid(load_yaml_file(path))
    try:
        load_spec(path)
        loader_ok = True
    except SpecError as exc:
        loader_ok = False
        assert "\n" not in str(exc) and str(path) in str(exc)
    assert (schema_ok, loader_ok) == (valid, valid)


def _tags(node: yaml.Node, out: list) -> list:
    if isinstance(node, yaml.ScalarNode):
        out.append((node.start_mark.line + 1, node.value, node.tag))
    elif isinstance(node, yaml.SequenceNode):
        for child in node.value:
            _tags(child, out)
    elif isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            _tags(key, out)
            _tags(value, out)
    return out


def _differences(text: str) -> list:
    """Plain scalars that YAML 1.1 (PyYAML's safe loader) and YAML 1.2 resolve differently."""
    old = _tags(yaml.compose(text, Loader=yaml.SafeLoader), [])
    new = _tags(SafeLoader12(text).get_single_node(), [])
    return [(line, value, tag_12) for (line, value, tag_11), (_, _, tag_12) in
            zip(old, new, strict=True) if tag_11 != tag_12]  # fmt: skip


YAML_FILES = sorted(EXPERIMENTS.glob("*.yaml"))  # specs, the manifest, claims, deviations


@pytest.mark.parametrize("path", YAML_FILES, ids=[p.name for p in YAML_FILES])
def test_numbers_read_the_same_in_yaml_1_1_and_1_2(path):
    assert _differences(path.read_text(encoding="utf-8")) == []


def test_the_number_scan_finds_a_yaml_1_2_only_float():
    found = _differences("q: [12.0e3, 1.2e+4, 12000.0]\n")
    assert found == [(1, "12.0e3", "tag:yaml.org,2002:float")]


def test_rwp_schema_prints_this_schema(schema, capsys):
    from rwp import cli

    assert cli.main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == schema
