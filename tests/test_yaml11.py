"""A number that YAML 1.1 tools read as text (``2e7``: a float in rwp's YAML 1.2, the string
"2e7" for PyYAML's ``safe_load`` and many editors) gets one warning line naming the file,
the field and the line, and the spelling both versions read alike."""

from __future__ import annotations

from pathlib import Path

import yaml
from hypothesis import given
from hypothesis import strategies as st

from rwp import cli
from rwp.spec.load import load_merged
from rwp.spec.safe_yaml import parse_yaml_text
from rwp.spec.yaml11 import both_versions_spelling, yaml11_strings

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"
SPEC = """\
title: "mine"
setup: exploration
n_samples: 40
initial_state: {x1: 0.12, unit: rad}
u_bound: 8e1
controllers:
  - label: IOC
    law: ioc
    params: {q21: 2e7, q22: 1.2e+6}
figure: {kind: none}
outputs: {trajectories: false}
"""


def warnings_of(err: str) -> list[str]:
    return [line for line in err.splitlines() if line.startswith("rwp: warning:")]


def test_rwp_run_warns_once_per_such_number_naming_file_field_and_line(tmp_path, capsys):
    spec = tmp_path / "mine.yaml"
    spec.write_text(SPEC, encoding="utf-8")
    assert cli.main(["run", str(spec), "--out", str(tmp_path / "out"), "--jobs", "1"]) == 0
    first, second = warnings_of(capsys.readouterr().err)
    assert first.startswith(f"rwp: warning: {spec}: u_bound (line 5): 8e1 is the number 80.0")
    assert first.endswith("write 8.0e+1 for both")
    assert second.startswith(f"rwp: warning: {spec}: controllers[0].params.q21 (line 9): 2e7")
    assert "the string '2e7' for YAML 1.1 readers" in second


def test_rwp_resolve_warns_too_and_prints_the_spec(tmp_path, capsys):
    spec = tmp_path / "mine.yaml"
    spec.write_text(SPEC, encoding="utf-8")
    assert cli.main(["resolve", str(spec)]) == 0
    out, err = capsys.readouterr()
    assert len(warnings_of(err)) == 2
    assert yaml.safe_load(out)["controllers"][0]["params"]["q21"] == 2.0e7  # a YAML 1.1 reader


def test_quoted_numbers_and_both_version_spellings_give_no_warning():
    text = 'a: "2e7"\nb: 2.0e+7\nc: 20000000.0\nd: [1.5, 0.001, .5e+3]\ne: 2\n'
    assert yaml11_strings(parse_yaml_text(text, "x.yaml")[1]) == []


def test_the_committed_specs_need_no_warning():
    for path in sorted(EXPERIMENTS.glob("*.yaml")):
        assert yaml11_strings(load_merged(path)[1]) == [], path.name


@given(st.from_regex(r"[-+]?([0-9]{1,3}(\.[0-9]{0,3})?|\.[0-9]{1,3})[eE][-+]?[0-9]{1,2}",
                     fullmatch=True))  # fmt: skip
def test_a_flagged_number_is_spelled_so_both_versions_read_the_same_value(text):
    node = parse_yaml_text(f"v: {text}\n", "x.yaml")
    (value,) = node[0].values()
    assert isinstance(value, float)  # YAML 1.2
    flagged = yaml11_strings(node[1])
    assert bool(flagged) == isinstance(yaml.safe_load(f"v: {text}\n")["v"], str)
    spelled = both_versions_spelling(text)
    assert yaml.safe_load(f"v: {spelled}\n")["v"] == value  # YAML 1.1
    assert parse_yaml_text(f"v: {spelled}\n", "x.yaml")[0]["v"] == value  # YAML 1.2
