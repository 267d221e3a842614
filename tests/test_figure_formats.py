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


# ------------------------------------------------------------------ --formats, one option


def _stems(folder, suffix):
    return sorted(p.stem for p in folder.iterdir() if p.suffix == suffix)


def _each_figure_in(folder, formats):
    """Every figure of ``folder`` (its PNGs) is there in each of ``formats``, deterministic."""
    pngs = _stems(folder, ".png")
    assert pngs
    for fmt in formats:
        assert _stems(folder, f".{fmt}") == pngs, fmt
    for stem in pngs:
        if "pdf" in formats:
            data = (folder / f"{stem}.pdf").read_bytes()
            assert data.startswith(b"%PDF") and b"/CreationDate" not in data
        if "svg" in formats:
            assert b"<dc:date>" not in (folder / f"{stem}.svg").read_bytes()
    absent = {"png", "svg", "pdf"} - set(formats) - {"png"}
    for fmt in absent:
        assert not _stems(folder, f".{fmt}"), fmt


def test_rwp_run_formats_writes_each_format_and_the_cache_follows(tmp_path):
    from rwp import cli

    spec, out = _spec(tmp_path, None), tmp_path / "results"
    assert cli.main(["run", str(spec), "--out", str(out), "--formats", "png,svg,pdf"]) == 0
    _each_figure_in(out / "small", ("png", "svg", "pdf"))
    manifest = json.loads((out / "small" / "manifest.json").read_text())
    assert all(e["pdf"] == e["file"][:-4] + ".pdf" for e in manifest["figures"])
    first = files(out / "small")
    (outcome,) = run_specs([spec], out, formats=("pdf", "svg"))  # the same formats: kept
    assert outcome.status == "cached"
    (outcome,) = run_specs([spec], out, formats=("pdf",))  # fewer formats: written again
    assert outcome.status == "ran"
    _each_figure_in(out / "small", ("png", "pdf"))
    again = files(out / "small")
    assert all(again[n] == first[n] for n in again if n.endswith((".png", ".pdf")))


def test_a_spec_lists_its_formats_and_svg_true_is_the_older_spelling(tmp_path):
    assert load_spec(_spec(tmp_path, "true")).outputs.figure_formats() == ("png", "svg")
    path = _spec(tmp_path, None)
    text = path.read_text()
    listed = "outputs: {trajectories: true, formats: [%s]}"
    path.write_text(text.replace("outputs: {trajectories: true}", listed % "pdf"))
    assert load_spec(path).outputs.figure_formats() == ("png", "pdf")
    path.write_text(text.replace("outputs: {trajectories: true}", listed % "jpg"))
    with pytest.raises(SpecError, match="formats"):
        load_spec(path)


@pytest.mark.parametrize("command", ["run", "reproduce", "report"])
def test_an_unknown_format_is_refused_with_a_hint(command, capsys):
    from rwp import cli

    argv = [command, *(["x.yaml"] if command == "run" else []), "--formats", "png,pfd"]
    with pytest.raises(SystemExit) as info:
        cli.main(argv)
    assert info.value.code == 2
    err = capsys.readouterr().err
    assert "unknown figure format 'pfd' (did you mean 'pdf'?); known: png, svg, pdf" in err


def test_reproduce_and_report_formats_reach_the_experiments_and_the_reports_figures(tmp_path):
    from rwp import cli

    folder = tmp_path / "exp"
    spec = _spec(tmp_path, None)  # tmp_path/exp/small.yaml
    spec.write_text(spec.read_text() + "figure: {kind: fig3}\n")
    out = tmp_path / "results"
    argv = ["--out", str(out), "--experiments", str(folder)]
    assert cli.main(["reproduce", *argv, "--formats", "png,pdf"]) == 0
    _each_figure_in(out / "small", ("png", "pdf"))
    _each_figure_in(out / "figures", ("png", "pdf"))
    assert cli.main(["report", *argv, "--formats", "svg"]) == 0
    assert _stems(out / "figures", ".svg") == _stems(out / "figures", ".png")
    assert cli.main(["report", *argv, "--svg"]) == 0  # the older spelling, the same files
    assert _stems(out / "figures", ".svg") == _stems(out / "figures", ".png")
