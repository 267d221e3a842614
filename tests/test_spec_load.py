"""Loading specs from YAML: safe parsing and one-line errors naming file, field and line."""

from __future__ import annotations

import contextlib
import copy
import io
import math
import re
from pathlib import Path

import pytest
import yaml
from hypothesis import given, settings
from hypothesis import strategies as st

from rwp import cli
from rwp.cli import experiment_specs
from rwp.spec.load import SpecError, SpecLoader, format_loc, load_spec, validate_spec
from rwp.spec.schema import SimulationSpec

EXPERIMENTS = Path(__file__).resolve().parents[1] / "experiments"

GOOD = """\
title: "small"
setup: as_printed
plant: {a: 78.4, b: 1.08}
metrics: {band: {kind: relative, value: 0.02}}
n_samples: 50
initial_state: {x1: 76.0, x2: 0.0, unit: deg}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {q22: 12e5}
sweep:
  q21: [5e6, 32e6]
"""


def write(tmp_path: Path, text: str, name: str = "spec.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def error_of(path: Path) -> SpecError:
    with pytest.raises(SpecError) as info:
        load_spec(path)
    return info.value


def test_good_spec_loads_with_yaml_12_floats(tmp_path):
    spec = load_spec(write(tmp_path, GOOD))
    assert isinstance(spec, SimulationSpec)
    assert spec.sweep["q21"] == [5e6, 32e6]
    assert spec.controllers[0].params["q22"] == 1.2e6


@pytest.mark.parametrize("path", experiment_specs(EXPERIMENTS), ids=lambda p: p.stem)
def test_every_committed_spec_loads(path):
    spec = load_spec(path)
    if isinstance(spec, SimulationSpec) and spec.setup != "as_printed":
        assert spec.reading and "\n" not in spec.reading


def test_appendix_spec_is_appendix_1():
    spec = load_spec(EXPERIMENTS / "appendix.yaml")
    (c,) = spec.controllers
    assert c.law == "ioc_general" and c.options == {"f_variant": "appendix"}
    assert c.params == {"q11": 12e3, "q12": 2e4, "q21": 32e6, "q22": 12e5}
    assert spec.initial_state.x1 == 76.0 and spec.initial_state.unit == "deg"
    assert spec.u_bound == 10.0 and spec.n_samples == 1000 and spec.plant.Ts == 1e-3


def test_fig2_as_printed_sweeps_the_nine_printed_gains():
    spec = load_spec(EXPERIMENTS / "fig2_as_printed.yaml")
    assert spec.sweep["q21"] == [v * 1e6 for v in (5, 10, 15, 20, 25, 30, 32, 35, 40)]
    assert spec.controllers[0].params == {"q22": 12e5}
    assert spec.figure.kind == "fig2" and spec.reference.enabled


@pytest.mark.parametrize(
    ("old", "new", "field", "line"),
    [
        ("n_samples: 50", "n_samples: 0", "n_samples", 5),
        ("n_samples: 50", "n_samples: .nan", "n_samples", 5),
        ("u_bound: 10.0", "u_bound: -1", "u_bound", 7),
        ("u_bound: 10.0", "u_bound: .inf", "u_bound", 7),
        ("unit: deg}", "unit: degrees}", "initial_state.unit", 6),
        ("law: ioc", "law: pid", "controllers[0].law", 10),
        ("{q22: 12e5}", "{q22: 12e5, k1: 1.0}", "controllers[0].params.k1", 11),
        ("q21: [5e6, 32e6]", "q21: []", "sweep.q21", 13),
        ("q21: [5e6, 32e6]", "zeta: [1.0]", "sweep.zeta", 13),
        ("setup: as_printed", "setup: as_printed\ncolour: red", "colour", None),
    ],
)
def test_validation_errors_are_one_line_with_file_field_and_line(tmp_path, old, new, field, line):
    path = write(tmp_path, GOOD.replace(old, new))
    err = error_of(path)
    text = str(err)
    assert "\n" not in text
    assert text.startswith(f"{path}: {field}")
    assert err.field == field
    if line is not None:
        assert err.line == line and f"(line {line})" in text


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("title: [unclosed\n", "invalid YAML"),
        ("title: x\ntitle: y\n", "duplicate key 'title'"),
        ("a: !!python/object/apply:os.getcwd []\n", "not allowed"),
        ("a: !!python/name:os.system\n", "not allowed"),
        ("a: !custom 3\n", "not allowed"),
        ("- 1\n- 2\n", "top level must be a mapping"),
        ("", "empty"),
        ("\t- bad indentation\n", "invalid YAML"),
    ],
)
def test_yaml_problems_are_one_line(tmp_path, text, needle):
    path = write(tmp_path, text)
    message = str(error_of(path))
    assert "\n" not in message and message.startswith(f"{path}: ") and needle in message


def test_object_tags_are_never_constructed(tmp_path):
    target = tmp_path / "made_by_yaml"
    path = write(tmp_path, f"a: !!python/object/apply:os.mkdir [{str(target)!r}]\n")
    err = error_of(path)
    assert not target.exists()
    assert err.line == 1


def test_unreadable_files(tmp_path):
    assert "not found" in str(error_of(tmp_path / "missing.yaml"))
    raw = tmp_path / "latin1.yaml"
    raw.write_bytes("title: caf\xe9\n".encode("latin-1"))
    assert "UTF-8" in str(error_of(raw))


def test_self_dependency_is_refused(tmp_path):
    path = write(tmp_path, GOOD + "depends_on: [me]\n", name="me.yaml")
    assert error_of(path).field == "depends_on"


def test_format_loc():
    assert format_loc(("controllers", 0, "params", "q21")) == "controllers[0].params.q21"
    assert format_loc(()) == ""


# ----------------------------------------------------------------------------- property test

BASE = yaml.safe_load(GOOD.replace("12e5", "1.2e+6").replace("[5e6, 32e6]", "[5.0e+6, 3.2e+7]"))

#: (path, values that are invalid there)
BAD_VALUES = {
    ("plant", "Ts"): [0, -1e-3, math.nan, math.inf, "fast", True, [1e-3], None],
    ("plant", "a"): [-78.4, 0, math.nan, "a", False, {"v": 1}],
    ("n_samples",): [0, 1, -5, 2.5, 1e7, "many", math.nan, None, [1000]],
    ("u_bound",): [0, -10, math.inf, math.nan, "ten", [10]],
    ("initial_state", "x1"): [math.nan, math.inf, "76", None, [76]],
    ("initial_state", "unit"): ["degree", "", 1, None],
    ("controllers",): [[], {}, "IOC", None, [1]],
    ("controllers", 0, "law"): ["", "pid", 3, None],
    ("controllers", 0, "label"): ["", 5, None, "  padded  "],
    ("controllers", 0, "params"): [{"q21": math.nan}, {"k1": 1.0}, {"q21": "x"}, [1], "q"],
    ("controllers", 0, "options"): [{"f_variant": "sideways"}, {"scaling": "ref8"}, [1]],
    ("sweep",): [
        [],
        "q21",
        {"zeta": [1.0]},
        {"q21": []},
        {"q21": 1.0},
        {"q21": {"start": 0, "stop": 1}},
        {"k1": [1.0]},
        {"q21": {"start": 0.0, "stop": 1.0, "num": 3_000_000}},
        {"q21": [1.0, math.inf]},
    ],
    ("setup",): ["guess", None, 1],
    ("title",): [None, "", 3, "two\nlines"],
    ("kind",): ["experiment", 1, None],
    ("metrics", "band"): [{"kind": "percent"}, {"value": 0}, {"value": -0.02}],
    ("reference",): [{"enabled": "yes"}, {"rtol": 0}, {"atol": math.nan}, "on"],
    ("figure",): [{"kind": "fig4"}, "fig2"],
}


def _set(data, path, value):
    node = data
    for part in path[:-1]:
        node = node.setdefault(part, {}) if isinstance(node, dict) else node[part]
    node[path[-1]] = value


def _delete(data, path):
    node = data
    for part in path[:-1]:
        node = node[part]
    del node[path[-1]]


mutation = st.one_of(
    st.sampled_from(sorted(BAD_VALUES, key=str)).flatmap(
        lambda p: st.tuples(st.just("set"), st.just(p), st.sampled_from(BAD_VALUES[p]))
    ),
    st.tuples(
        st.just("delete"),
        st.sampled_from(
            [
                ("title",),
                ("setup",),
                ("initial_state",),
                ("controllers",),
                ("initial_state", "unit"),
                ("controllers", 0, "law"),
                ("controllers", 0, "label"),
            ]
        ),
        st.none(),
    ),
    st.tuples(
        st.just("extra"),
        st.sampled_from([(), ("plant",), ("initial_state",), ("controllers", 0), ("metrics",)]),
        st.text("abcdefghijklmnopqrstuvwxyz_", min_size=1, max_size=8).map(lambda s: "zz" + s),
    ),
)

RAW_BAD = [
    "title: [unclosed\n",
    "title: x\n  bad: indent\n",
    "a: !!python/object/apply:os.system ['true']\n",
    "a: !!python/object:collections.OrderedDict {}\n",
    "key: value\nkey: again\n",
    "- just\n- a list\n",
    "42\n",
    "",
    "{a: 1\n",
]


def _dump(data) -> str:
    return yaml.safe_dump(data, sort_keys=False, allow_unicode=True)


FIELD_MESSAGE = re.compile(r"^[A-Za-z_][A-Za-z0-9_.\[\]]*( \(line \d+\))?: \S")
YAML_MESSAGE = re.compile(r"^(line \d+: invalid YAML: |the spec is empty|top level must be)")


@settings(max_examples=1000)
@given(mutation, st.booleans(), st.sampled_from([None, *RAW_BAD]))
def test_malformed_specs_exit_2_with_one_line_and_write_nothing(
    tmp_path_factory, change, second, raw
):
    data = copy.deepcopy(BASE)
    op, path, value = change
    if op == "set":
        _set(data, path, value)
    elif op == "delete":
        _delete(data, path)
    else:
        node = data
        for part in path:
            node = node[part]
        node[value] = 1
    if second:
        data["n_samples"] = 0
    text = _dump(data) if raw is None else raw
    folder = tmp_path_factory.mktemp("m")
    spec_path = folder / "bad_spec.yaml"
    spec_path.write_text(text, encoding="utf-8")
    out = folder / "results"
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(["run", str(spec_path), "--out", str(out), "--jobs", "1"])
    message = err.getvalue()
    assert code == 2
    assert message.count("\n") == 1 and "Traceback" not in message
    assert message.startswith(f"{spec_path}: ")
    rest = message[len(f"{spec_path}: ") :]
    assert (FIELD_MESSAGE if raw is None else YAML_MESSAGE).match(rest), rest
    assert not out.exists()


def test_validate_spec_accepts_parsed_data(tmp_path):
    spec = validate_spec(copy.deepcopy(BASE), tmp_path / "x.yaml")
    assert spec.n_samples == 50


THEORY = EXPERIMENTS / "theory.yaml"


@pytest.mark.skipif(not THEORY.is_file(), reason="no theory.yaml")
@pytest.mark.parametrize(
    "q",
    [
        [[1.0, 2.0], [3.0]],
        [[1.0, 2.0, 3.0], [4.0, 5.0, 6.0]],
        [1.0, 2.0],
        [[math.nan, 1.0], [1.0, 1.0]],
        "Q",
    ],
)
def test_analysis_config_errors_name_the_config_field(tmp_path, q):
    data = yaml.load(THEORY.read_text(encoding="utf-8"), Loader=SpecLoader)  # noqa: S506
    data["config"]["q"] = q
    path = tmp_path / "theory.yaml"
    path.write_text(_dump(data), encoding="utf-8")
    message = str(error_of(path))
    assert message.startswith(f"{path}: config") and "\n" not in message
    assert "Value error" not in message
