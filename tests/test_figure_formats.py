"""Figure formats: PNG always, SVG only where a spec asks (``outputs: {svg: true}``), every
figure written by the one policy of ``rwp.report.figures.figure_bytes`` (deterministic bytes,
no date or software stamp), and the spec field part of the cache key (it is in the spec)."""

from __future__ import annotations

import json

import pytest
from test_runner import SPEC, files

from rwp.runs.runner import run_specs
from rwp.spec.load import SpecError, load_spec


def _spec(tmp_path, svg: str | None):
    text = SPEC.format(n=30, ref="false", traj="true")
    if svg is not None:
        text = text.replace(
            "outputs: {trajectories: true}", f"outputs: {{trajectories: true, svg: {svg}}}"
        )
    path = tmp_path / "exp" / "small.yaml"
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(text)
    return path


def test_png_only_by_default(tmp_path):
    out = tmp_path / "results"
    run_specs([_spec(tmp_path, None)], out)
    names = set(files(out / "small"))
    assert {n for n in names if n.endswith(".png")}
    assert not {n for n in names if n.endswith(".svg")}
    manifest = json.loads((out / "small" / "manifest.json").read_text())
    assert manifest["figures"] and all("svg" not in e for e in manifest["figures"])


def test_svg_when_the_spec_asks_and_the_cache_follows(tmp_path):
    out = tmp_path / "results"
    run_specs([_spec(tmp_path, None)], out)
    png = files(out / "small")
    (outcome,) = run_specs([_spec(tmp_path, "true")], out)  # a changed spec: run again
    assert outcome.status == "ran"
    written = files(out / "small")
    svgs = sorted(n for n in written if n.endswith(".svg"))
    assert svgs and all(b"<dc:date>" not in written[n] for n in svgs)
    assert all(written[n] == png[n] for n in png if n.endswith(".png"))  # same PNG bytes
    manifest = json.loads((out / "small" / "manifest.json").read_text())
    assert [e["svg"] for e in manifest["figures"]] == svgs


def test_svg_must_be_a_boolean(tmp_path):
    with pytest.raises(SpecError, match="svg"):
        load_spec(_spec(tmp_path, '"yes"'))
