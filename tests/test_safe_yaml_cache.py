"""The parse memo of the safe YAML loader: each text parsed once per process, every caller
its own copy of the data, a read-only node tree, never a stale answer for a changed file,
and errors that still name the file they came from."""

from __future__ import annotations

import os

import pytest
import yaml

from rwp.spec.load import SpecError, load_merged, load_spec
from rwp.spec.safe_yaml import _parse_once, load_yaml_file, parse_yaml_text
from rwp.spec.schema import _lqr_problem_of
from tests.spec_helpers import small_spec, write_spec

TEXT = "a: {b: [1, 2.5, x]}\nshared: &s {k: 1}\nagain: *s\n"


def test_a_text_is_parsed_once_and_each_caller_gets_its_own_data():
    _parse_once.cache_clear()
    first, _ = parse_yaml_text(TEXT, "one.yaml")
    first["a"]["b"].append("changed by the first caller")
    first["new"] = 1
    second, _ = parse_yaml_text(TEXT, "two.yaml")
    assert second == {"a": {"b": [1, 2.5, "x"]}, "shared": {"k": 1}, "again": {"k": 1}}
    assert second["shared"] is second["again"]  # an alias stays one value, as parsed
    info = _parse_once.cache_info()
    assert (info.misses, info.hits) == (1, 1)


def test_the_shared_node_tree_is_read_only():
    _, root = parse_yaml_text(TEXT, "f.yaml")
    _, again = parse_yaml_text(TEXT, "f.yaml")
    assert again is root
    assert isinstance(root, yaml.MappingNode)
    key, value = root.value[0]
    assert (key.value, value.start_mark.line) == ("a", 0)
    with pytest.raises(AttributeError, match="read-only"):
        root.value = ()
    with pytest.raises(AttributeError, match="read-only"):
        key.value = "other"
    with pytest.raises(AttributeError, match="read-only"):
        value.start_mark.line = 7
    with pytest.raises(TypeError):
        root.value[0] = (key, key)  # type: ignore[index]


def test_a_changed_file_is_read_anew_even_with_the_same_size_and_time(tmp_path):
    path = tmp_path / "f.yaml"
    path.write_text("value: 1\n", encoding="utf-8")
    stamp = os.stat(path).st_mtime_ns
    assert load_yaml_file(path) == {"value": 1}
    path.write_text("value: 2\n", encoding="utf-8")
    os.utime(path, ns=(stamp, stamp))
    assert load_yaml_file(path) == {"value": 2}


def test_a_changed_base_spec_reaches_the_spec_that_extends_it(tmp_path):
    write_spec(tmp_path, "base", small_spec("first title"))
    child = write_spec(tmp_path, "child", "extends: base\nn_samples: 60\n")
    mark = "[inherited from base.yaml] "  # prose the child does not restate
    assert load_spec(child).title == mark + "first title"
    write_spec(tmp_path, "base", small_spec("second title"))
    spec = load_spec(child)
    assert (spec.title, spec.n_samples) == (mark + "second title", 60)
    data, _, bases = load_merged(child)
    assert data["title"] == mark + "second title" and bases == [tmp_path / "base.yaml"]


def test_the_same_bad_text_names_each_file_it_is_read_from(tmp_path):
    bad = "a: 1\na: 2\n"
    for name in ("one.yaml", "two.yaml", "one.yaml"):
        with pytest.raises(SpecError, match=rf"^{name}: line 2: invalid YAML: duplicate key"):
            parse_yaml_text(bad, name)


def test_the_safety_limits_hold_on_every_read(tmp_path):
    bomb = "a: &a [1, 1, 1, 1, 1, 1, 1, 1, 1, 1]\n" + "".join(
        f"{n}: &{n} [{', '.join(['*' + p] * 10)}]\n"
        for p, n in zip("abcdefg", "bcdefgh", strict=True)
    )
    for _ in range(2):
        with pytest.raises(SpecError, match="aliases expand to more than"):
            parse_yaml_text(bomb, "bomb.yaml")


def test_the_lqr_design_check_is_remembered_and_still_refuses_bad_weights():
    _lqr_problem_of.cache_clear()
    assert _lqr_problem_of(78.4, 1.08, 0.01, 1.0, 1.0, 1.0) is None
    assert _lqr_problem_of(78.4, 1.08, 0.01, 1.0, 1.0, 1.0) is None
    assert _lqr_problem_of.cache_info().hits == 1
    bad = _lqr_problem_of(78.4, 1.08, 0.01, 1e300, 1.0, 1e-300)
    assert bad is not None and "LQR gain" in bad
