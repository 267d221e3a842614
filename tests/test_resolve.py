"""``rwp resolve FILE``: the merged spec (extends applied), as it will run, in a form the
JSON Schema of ``rwp schema`` checks; errors point into the user's own file."""

from __future__ import annotations

import json
from pathlib import Path

import jsonschema
import pytest
import yaml

from rwp.cli import main
from rwp.spec.json_schema import spec_json_schema
from rwp.spec.load import load_merged, load_spec

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
READINGS = sorted(p.stem for p in EXPERIMENTS.glob("fig[23]_*.yaml") if "as_printed" not in p.stem)


def resolve(capsys, *args: str) -> tuple[int, str, str]:
    code = main(["resolve", *args])
    captured = capsys.readouterr()
    return code, captured.out, captured.err


def schema_errors(data: object) -> list[str]:
    validator = jsonschema.Draft202012Validator(spec_json_schema())
    return [e.message for e in validator.iter_errors(data)]


@pytest.mark.parametrize("stem", READINGS)
def test_a_committed_reading_resolves_to_a_full_spec_the_schema_accepts(capsys, tmp_path, stem):
    path = EXPERIMENTS / f"{stem}.yaml"
    code, out, _ = resolve(capsys, str(path))
    assert code == 0 and out.startswith(f"# {stem}.yaml resolved (extends applied): ")
    data = yaml.safe_load(out)  # PyYAML's own loader is YAML 1.1: it reads the same values
    assert data == load_merged(path)[0] and "extends" not in data
    assert schema_errors(data) == []
    flat = tmp_path / f"{stem}.yaml"  # the resolved text, run as a spec of its own
    flat.write_text(out, encoding="utf-8")
    assert load_spec(flat) == load_spec(path)
    code, out, _ = resolve(capsys, "--json", str(path))
    assert code == 0 and json.loads(out) == data


def test_a_spec_without_extends_resolves_to_itself(capsys):
    code, out, _ = resolve(capsys, str(EXPERIMENTS / "fig3_as_printed.yaml"))
    assert code == 0 and not out.startswith("#")
    assert yaml.safe_load(out) == load_merged(EXPERIMENTS / "fig3_as_printed.yaml")[0]


WRONG_CASE = "extends: fig3_as_printed\nsetup: exploration\ncontrollers:\n  - label: ioc\n" \
    "    params: {q22: 5.0}\n"  # fmt: skip


def test_a_wrong_case_label_is_reported_at_its_index_in_the_users_file(capsys, tmp_path):
    """The merged list appends the unmatched entry as controllers[4]; the error names the
    file's controllers[0], its line, and the label it probably meant."""
    spec = tmp_path / "mine.yaml"
    spec.write_text(WRONG_CASE, encoding="utf-8")
    code, out, err = resolve(capsys, str(spec))
    assert code == 2 and out == ""
    (line,) = err.splitlines()
    assert line.startswith(f"{spec}: controllers[0].law (line 4): field required")
    assert "did you mean 'IOC'? labels are case-sensitive" in line
    code, out, _ = resolve(capsys, "--unchecked", "--json", str(spec))
    assert code == 0
    assert any("'law' is a required property" in e for e in schema_errors(json.loads(out)))


def test_an_error_in_a_changed_controller_names_the_users_index_and_line(tmp_path):
    spec = tmp_path / "mine.yaml"
    spec.write_text(
        "extends: fig3_as_printed\nsetup: exploration\ncontrollers:\n"
        "  - label: LQR\n    params: {r: -1.0}\n",
        encoding="utf-8",
    )
    with pytest.raises(Exception, match=r"mine.yaml: controllers\[0\]\.params\.r \(line 5\)"):
        load_spec(spec)


def test_a_bad_base_is_one_line_naming_the_users_file(capsys, tmp_path):
    spec = tmp_path / "mine.yaml"
    spec.write_text("extends: fig3_as_printd\n", encoding="utf-8")
    code, out, err = resolve(capsys, str(spec))
    assert code == 2 and out == ""
    assert err.startswith(f"{spec}: extends (line 1):") and err.count("\n") == 1


@pytest.mark.parametrize(
    ("entry", "schema_says", "loader_says"),
    [
        ("{label: IOC, params: {k1: 3.0}}", "'k1' was unexpected", "has no parameter 'k1'"),
        ("{label: IOC, params: {q22: -1.0}}", "less than or equal to the minimum", "domain"),
        ("{label: IOC, options: {f_variant: nope}}", "'nope' is not one of", "not allowed"),
    ],
)
def test_what_the_schema_cannot_see_in_a_partial_spec_it_sees_resolved(
    capsys, tmp_path, entry, schema_says, loader_says
):
    """Another law's parameter, a value out of its domain, a bad option: the partial spec
    (label only, no law) passes the schema; its resolved form does not, and ``rwp resolve``
    names the field at its index and line in the user's file."""
    spec = tmp_path / "mine.yaml"
    text = f"extends: fig3_as_printed\nsetup: exploration\ncontrollers:\n  - {entry}\n"
    spec.write_text(text, encoding="utf-8")
    assert schema_errors(yaml.safe_load(text)) == []  # the gap resolve closes
    code, out, _ = resolve(capsys, "--unchecked", "--json", str(spec))
    assert code == 0
    assert any(schema_says in e for e in schema_errors(json.loads(out)))
    code, out, err = resolve(capsys, str(spec))
    assert code == 2 and out == ""
    assert err.startswith(f"{spec}: controllers[0].") and "(line 4)" in err
    assert loader_says in err
