"""Unicode format characters (category Cf: bidi overrides and isolates, zero-width spaces
and joiners, the byte-order mark ...) and the line and paragraph separators are refused in
every text of a spec, like control characters: one line naming the file and the field."""

from __future__ import annotations

import re
import sys
import unicodedata

import pytest
import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rwp.spec import schema
from rwp.spec.load import load_spec
from rwp.spec.safe_yaml import SpecError

FORMAT = [chr(c) for c in range(sys.maxunicode + 1) if unicodedata.category(chr(c)) == "Cf"]
SEPARATORS = ["\u2028", "\u2029"]
SPOOFING = ["\u202e", "\u202d", "\u2066", "\u2067", "\u2068", "\u2069", "\u200b", "\u200d",
            "\u200e", "\ufeff", "\U000e0041"]  # fmt: skip

#: (where in the spec, the field the message names)
FIELDS = [
    (("title",), "title"),
    (("reading",), "reading"),
    (("description",), "description"),
    (("controllers", 0, "label"), "controllers[0].label"),
]


def _spec(path: tuple, text: str) -> dict:
    data = {
        "title": "format characters",
        "setup": "reading",
        "reading": "a reading",
        "description": "line one\nline two",
        "n_samples": 40,
        "initial_state": {"x1": 0.12, "unit": "rad"},
        "controllers": [{"label": "IOC", "law": "ioc"}],
    }
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = text
    return data


def test_the_patterns_cover_every_format_character_of_the_bmp():
    """The JSON Schema's ranges hold every Cf character of this Python's Unicode in the
    Basic Multilingual Plane (beyond it the validator asks unicodedata)."""
    line = re.compile(schema._LINE_PATTERN)
    assert [
        f"U+{ord(c):04X}" for c in FORMAT + SEPARATORS if ord(c) <= 0xFFFF and line.match(c)
    ] == []


@pytest.mark.parametrize("char", FORMAT + SEPARATORS, ids=lambda c: f"U+{ord(c):04X}")
def test_every_format_character_is_refused_by_the_validators(char):
    for check in (schema._one_line, schema._text, schema._name):
        with pytest.raises(ValueError, match=f"U\\+{ord(char):04X}"):
            check(f"a{char}b")


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(
    char=st.sampled_from(SPOOFING + SEPARATORS + FORMAT[::7]),
    field=st.sampled_from(FIELDS),
    before=st.text(alphabet="abc XYZ-é中", max_size=8),
    after=st.text(alphabet="abc XYZ-é中", max_size=8),
)
def test_a_format_character_anywhere_in_a_text_is_one_line_naming_file_and_field(
    tmp_path, char, field, before, after
):
    path, name = field
    text = f"x{before}{char}{after}x"
    spec = tmp_path / "spoof.yaml"
    spec.write_text(yaml.safe_dump(_spec(path, text), allow_unicode=True), encoding="utf-8")
    with pytest.raises(SpecError) as info:
        load_spec(spec)
    message = str(info.value)
    assert "\n" not in message
    assert message.startswith(f"{spec}: {name} ") and f"U+{ord(char):04X}" in message, message


@pytest.mark.parametrize("text", ["Fig. 2 (é, λ, 中文)", "x1 ≤ 7.9°", "IOC — as printed"])
def test_ordinary_non_ascii_text_is_accepted(tmp_path, text):
    spec = tmp_path / "fine.yaml"
    data = _spec(("title",), text)
    data["controllers"][0]["label"] = text
    spec.write_text(yaml.safe_dump(data, allow_unicode=True), encoding="utf-8")
    assert load_spec(spec).title == text
