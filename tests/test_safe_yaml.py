"""The shared safe YAML loader: YAML 1.2 meanings, bounded structure, only regular text files,
and the finite checks after unit conversions in the spec."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pytest

from rwp.claims.deviations import load_deviations
from rwp.claims.evaluate import ClaimsError, load_claims
from rwp.spec.load import SpecError, load_spec
from rwp.spec.safe_yaml import MAX_DEPTH, load_yaml_file, parse_yaml_text

GOOD = """\
title: "small"
setup: as_printed
n_samples: 50
initial_state: {x1: 76.0, x2: 0.0, unit: deg}
controllers:
  - {label: IOC, law: ioc, params: {q22: 12e5}}
sweep:
  q21: [5e6, 32e6]
"""


def parse(text: str):
    return parse_yaml_text(text, "f.yaml")[0]


@pytest.mark.parametrize(
    ("text", "value"),
    [("076.5", 76.5), ("1e6", 1e6), ("12", 12), ("0", 0), ("0x1F", 31), ("0o17", 15),
     ("true", True), ("null", None), ("2020-01-01", "2020-01-01"), ("'yes'", "yes"),
     ("n", "n")],  # fmt: skip
)
def test_yaml_12_values(text, value):
    assert parse(f"a: {text}") == {"a": value}


@pytest.mark.parametrize(
    ("text", "needle"),
    [
        ("076", "leading zero"),
        ("0100", "leading zero"),
        ("[032000000]", "leading zero"),
        ("yes", "boolean in YAML 1.1"),
        ("on", "boolean in YAML 1.1"),
        ("Off", "boolean in YAML 1.1"),
        ("1_000", "string in YAML 1.2"),
        ("1:30", "string in YAML 1.2"),
        ("0b101", "string in YAML 1.2"),
        ("9" * 4400, "digits"),
    ],
)
def test_yaml_11_literals_and_huge_integers_are_refused(text, needle):
    with pytest.raises(SpecError, match=needle):
        parse(f"a: {text}")


def _alias_bomb(levels: int = 9) -> str:
    lines = ['a0: &a0 ["lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol", "lol"]']
    for i in range(1, levels + 1):
        lines.append(f"a{i}: &a{i} [" + ", ".join([f"*a{i - 1}"] * 9) + "]")
    return "\n".join(lines) + "\n"


def test_alias_bomb_is_refused_quickly(tmp_path):
    path = tmp_path / "bomb.yaml"
    path.write_text(_alias_bomb(), encoding="utf-8")
    start = time.perf_counter()
    with pytest.raises(SpecError, match="aliases expand") as info:
        load_spec(path)
    assert time.perf_counter() - start < 2.0
    assert len(str(info.value)) < 300


def test_small_aliases_and_recursive_ones():
    assert parse("a: &x [1]\nb: *x") == {"a": [1], "b": [1]}
    with pytest.raises(SpecError, match="refers to the value that contains it"):
        parse("a: &x [*x]")


@pytest.mark.parametrize("opener", ["[", "{a: ", "- "])
def test_deep_nesting_is_refused(opener):
    depth = 3000
    if opener == "- ":
        text = "".join("  " * i + "-\n" for i in range(depth)) + "  " * depth + "1\n"
    else:
        text = opener * depth + "1" + ("]" if opener == "[" else "}") * depth
    with pytest.raises(SpecError, match=f"more than {MAX_DEPTH} levels"):
        parse(text)


def test_long_text_is_refused_before_rendering(tmp_path):
    path = tmp_path / "long.yaml"
    path.write_text(GOOD.replace('"small"', '"' + "x" * 5_000_000 + '"'), encoding="utf-8")
    with pytest.raises(SpecError) as info:
        load_spec(path)
    assert len(str(info.value)) < 300


def test_long_title_within_the_loader_bound_is_refused_by_the_schema(tmp_path):
    path = tmp_path / "title.yaml"
    path.write_text(GOOD.replace('"small"', '"' + "x" * 5000 + '"'), encoding="utf-8")
    with pytest.raises(SpecError, match="title") as info:
        load_spec(path)
    assert len(str(info.value)) < 300


def test_named_pipe_is_refused_without_blocking(tmp_path):
    pipe = tmp_path / "pipe.yaml"
    os.mkfifo(pipe)
    with pytest.raises(SpecError, match="not a regular file"):
        load_spec(pipe)


@pytest.mark.parametrize("loader", [load_spec, load_claims, load_deviations, load_yaml_file])
def test_binary_files_are_refused_by_every_loader(tmp_path, loader):
    path = tmp_path / "data.yaml"
    path.write_bytes(b"claims:\n  - \x00\x01\xff\xfe binary")
    with pytest.raises((SpecError, ClaimsError), match="binary file") as info:
        loader(path)
    assert str(info.value).startswith(str(path)) and "\n" not in str(info.value)


@pytest.mark.parametrize("loader", [load_claims, load_deviations])
def test_claims_and_deviations_refuse_deep_nesting(tmp_path, loader):
    path = tmp_path / "data.yaml"
    path.write_text("x: " + "[" * 3000 + "]" * 3000, encoding="utf-8")
    with pytest.raises(ClaimsError, match="levels"):
        loader(path)


@pytest.mark.parametrize(
    ("state", "needle"),
    [
        ("{x1: 1e308, x2: 0.0, unit: deg}", "initial_state.x1"),
        ("{x1: 400.0, x2: 0.0, unit: deg}", "beyond one turn"),
        ("{x1: -6.5, x2: 0.0, unit: rad}", "beyond one turn"),
        ("{x1: 1.0, x2: 1e308, unit: deg}", "initial_state.x2"),
    ],
)
def test_initial_state_is_finite_in_rad_and_within_a_turn(tmp_path, state, needle):
    path = tmp_path / "s.yaml"
    path.write_text(GOOD.replace("{x1: 76.0, x2: 0.0, unit: deg}", state), encoding="utf-8")
    with pytest.raises(SpecError, match=needle):
        load_spec(path)


@pytest.mark.parametrize(
    "sweep",
    [
        "q21: {start: -1.7e308, stop: 1.7e308, num: 3}",
        "x1_0: [1.0, 1.0e308]",
        "x1_0: {start: 0.0, stop: 720.0, num: 3}",
    ],
)
def test_sweep_values_are_finite_after_conversion(tmp_path, sweep):
    path = tmp_path / "s.yaml"
    path.write_text(GOOD.replace("q21: [5e6, 32e6]", sweep), encoding="utf-8")
    with pytest.raises(SpecError, match="sweep"):
        load_spec(path)


def test_committed_files_load(tmp_path):
    for path in sorted(Path(__file__).resolve().parents[1].glob("experiments/*.yaml")):
        assert load_yaml_file(path) is not None
