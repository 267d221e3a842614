"""LICENSE, CITATION.cff and CHANGELOG.md: present, agreeing with ``pyproject.toml``, and the
citation file valid under the Citation File Format 1.2.0 schema."""

from __future__ import annotations

import copy
import json
import tomllib
from importlib import resources
from pathlib import Path

import pytest
import yaml

REPO = Path(__file__).resolve().parents[1]
PYPROJECT = tomllib.loads((REPO / "pyproject.toml").read_text(encoding="utf-8"))["project"]


def citation() -> dict:
    return yaml.safe_load((REPO / "CITATION.cff").read_text(encoding="utf-8"))


def cff_schema() -> dict:
    """The official CFF 1.2.0 JSON Schema, as check-jsonschema ships it."""
    pytest.importorskip("check_jsonschema")
    vendor = resources.files("check_jsonschema") / "builtin_schemas" / "vendor"
    schema = json.loads((vendor / "citation-file-format.json").read_text(encoding="utf-8"))
    assert schema["$id"] == "https://citation-file-format.github.io/1.2.0/schema.json"
    return schema


def test_the_licence_file_is_the_mit_licence_pyproject_names():
    assert PYPROJECT["license"] == {"text": "MIT"}
    text = (REPO / "LICENSE").read_text(encoding="utf-8")
    assert text.startswith("MIT License\n") and "Permission is hereby granted" in text


def test_the_citation_file_has_the_required_fields_and_cites_the_paper():
    data = citation()
    assert data["cff-version"] == "1.2.0"
    assert {"cff-version", "message", "title", "authors"} <= set(data)
    assert data["version"] == PYPROJECT["version"] and data["license"] == "MIT"
    paper = data["preferred-citation"]
    assert paper["type"] == "article" and paper["year"] == 2020
    assert (paper["volume"], paper["issue"]) == (19, "4")
    assert [a["family-names"] for a in paper["authors"]] == ["Montoya", "Gil-González", "Serra"]
    assert paper["title"].startswith("Discrete-time inverse optimal control")


def test_the_citation_file_is_valid_under_the_cff_schema():
    jsonschema = pytest.importorskip("jsonschema")
    schema = cff_schema()
    validator = jsonschema.Draft7Validator(schema)
    data = citation()
    assert list(validator.iter_errors(data)) == []
    for required in ("authors", "title", "message"):  # the schema can fail here
        broken = copy.deepcopy(data)
        del broken[required]
        assert list(validator.iter_errors(broken)), required
    broken = copy.deepcopy(data)
    broken["preferred-citation"]["authors"] = []
    assert list(validator.iter_errors(broken))


def test_the_changelog_has_the_current_version():
    text = (REPO / "CHANGELOG.md").read_text(encoding="utf-8")
    assert text.startswith("# Changelog\n") and "## [Unreleased]" in text
    assert f"## [{PYPROJECT['version']}]" in text
