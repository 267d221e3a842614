"""The one door to a results folder (rwp.folder): its rules, and that the runner, the reports,
the claims and the caches go through it.

The audit hook of ``tests/door_audit.py`` watches a results folder while a run, a cached
run, a forced run, both reports and the claims check work in it: any file operation by
path there that does not come from ``rwp/folder.py`` fails the operation and the test.
Property tests put links, named pipes and edited files at random places and depths.
"""

from __future__ import annotations

import contextlib
import hashlib
import io
import json
import os
import shutil
import string
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rwp import cli
from rwp.folder import Cache, Folder, FolderError, parts_of
from rwp.report.render import render_report
from rwp.report.results import ReportInputError
from rwp.report.single import render_single
from rwp.runs.runner import run_specs
from tests import door_audit
from tests.spec_helpers import small_spec, write_spec

SPEC = small_spec("door test").replace("trajectories: false", "trajectories: true")


def run_cli(*argv: str) -> tuple[int, str]:
    err = io.StringIO()
    with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
        code = cli.main(list(argv))
    return code, err.getvalue()


def snapshot(folder: Path) -> dict[str, bytes | str]:
    """Every entry under ``folder`` (links as their target, files as bytes), not followed."""
    out: dict[str, bytes | str] = {}
    for base, dirs, files in os.walk(folder):
        for name in [*dirs, *files]:
            path = Path(base) / name
            rel = path.relative_to(folder).as_posix()
            if path.is_symlink():
                out[rel] = "-> " + os.readlink(path)
            elif path.is_file():
                out[rel] = path.read_bytes()
    return out


# ----------------------------------------------------------------------------- the audit hook


def test_the_audit_hook_refuses_an_open_outside_the_door(tmp_path):
    """The hook itself: a plain open of a path in a watched folder fails and is recorded;
    the same bytes through the door pass."""
    (tmp_path / "a.txt").write_text("x")
    with door_audit.watching(tmp_path) as found:
        with pytest.raises(door_audit.OutsideTheDoor):
            (tmp_path / "a.txt").read_bytes()
        assert Folder(tmp_path).read_bytes("a.txt") == b"x"
    assert [event for event, _, _ in found] == ["open"]


def test_a_run_its_cache_both_reports_and_the_claims_pass_through_the_door(tmp_path):
    """Every file operation of rwp in the results folder comes from rwp/folder.py: a run,
    a cached run, a forced run, the experiment's report, the IPOPT solve cache and the
    claims of the run (an audit hook refuses any other)."""
    spec = write_spec(tmp_path / "exp", "small", SPEC)
    out = tmp_path / "results"
    out.mkdir()
    with door_audit.watching(out) as found:
        assert [o.status for o in run_specs([spec], out)] == ["ran"]
        assert [o.status for o in run_specs([spec], out)] == ["cached"]
        assert [o.status for o in run_specs([spec], out, force=True)] == ["ran"]
        md, html = render_single(out / "small")
        from rwp.limits.solve_cache import Stored, open_cache

        cache = open_cache(out / ".cache")
        assert cache is not None
        import numpy as np

        cache.store("a" * 64, Stored(np.arange(3.0), "ok", 2, 0.5))
        assert cache.load("a" * 64, 3).status == "ok"
        from rwp.claims.evaluate import ResultFiles

        files = ResultFiles()
        assert files.has(out / "small" / "metrics.csv")
        assert len(files.read(out / "small" / "metrics.csv")) == 2
        assert len(files.read(out / "small" / "trajectories.parquet")) > 0
    assert found == []
    assert md.is_file() and html.is_file()


def test_the_replication_report_passes_through_the_door(tmp_path, tmp_path_factory):
    from test_report_tree import copy_of_tree

    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    with door_audit.watching(results) as found:
        render_report(results, experiments)
        render_report(results, experiments)  # the second from the figures' cache
    assert found == []


# ----------------------------------------------------------------------------- the report


@pytest.fixture()
def reported(tmp_path, tmp_path_factory):
    from test_report_tree import copy_of_tree

    results, experiments = copy_of_tree(tmp_path_factory, tmp_path)
    render_report(results, experiments)
    return results, experiments


def test_the_report_never_writes_through_nor_cleans_a_linked_figures_folder(reported, tmp_path):
    """figures/ replaced by a link to a folder of someone else's pages: the report refuses
    with one line (exit 2) and writes or deletes nothing there."""
    results, experiments = reported
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (elsewhere / "notes.md").write_text("mine")
    (elsewhere / "notes.html").write_text("mine")
    shutil.rmtree(results / "figures")
    (results / "figures").symlink_to(elsewhere)
    before = snapshot(elsewhere)
    with pytest.raises(FolderError, match="figures: is a symbolic link"):
        render_report(results, experiments)
    code, err = run_cli("report", "--out", str(results))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert snapshot(elsewhere) == before


def test_the_report_cleans_only_the_pages_it_wrote(reported):
    """A stale page the previous report wrote is deleted; a page of someone else's in
    figures/ is kept."""
    results, experiments = reported
    record = json.loads((results / "figures" / "report.inputs.json").read_text())
    page = next(r for r in record["written"] if r.startswith("figures/") and r.endswith(".md"))
    theirs = results / "figures" / "theirs.md"
    theirs.write_text("not rwp's")
    record["written"].append("figures/gone.md")  # as if the last report wrote it
    (results / "figures" / "gone.md").write_text("stale")
    (results / "figures" / "report.inputs.json").write_text(json.dumps(record))
    render_report(results, experiments)
    assert (results / page).is_file()
    assert not (results / "figures" / "gone.md").exists()
    assert theirs.read_text() == "not rwp's"


def test_a_linked_experiment_folder_is_refused_not_followed(reported, tmp_path):
    results, experiments = reported
    moved = tmp_path / "moved"
    shutil.move(results / "fig2_as_printed", moved)
    (results / "fig2_as_printed").symlink_to(moved)
    before = snapshot(moved)
    with pytest.raises(ReportInputError, match="fig2_as_printed.*symbolic link"):
        render_report(results, experiments)
    assert snapshot(moved) == before


@pytest.mark.parametrize("name", ["../../secret.png", "/etc/passwd", "sub/../../x.png"])
def test_a_figure_named_upward_or_absolute_is_never_embedded(reported, tmp_path, name):
    """A manifest entry naming a file outside its folder: one line, exit 2, nothing read
    from outside (the secret never reaches the page)."""
    results, _ = reported
    secret = tmp_path / "secret.png"
    secret.write_bytes(b"\x89PNG secret-of-the-environment")
    manifest_path = results / "fig2_as_printed" / "manifest.json"
    manifest = json.loads(manifest_path.read_text())
    manifest["figures"][0]["file"] = name
    manifest["files"][name] = hashlib.sha256(secret.read_bytes()).hexdigest()
    manifest_path.write_text(json.dumps(manifest))
    code, err = run_cli("report", "--out", str(results))
    assert code == 2 and len(err.strip().splitlines()) == 1, err
    assert "secret-of-the-environment" not in (results / "report.html").read_text()


def test_a_figure_replaced_by_a_link_or_edited_is_refused(reported, tmp_path):
    results, experiments = reported
    figure = next((results / "fig2_as_printed").glob("*.png"))
    original = figure.read_bytes()
    figure.write_bytes(original + b"edited")
    with pytest.raises(ReportInputError, match="changed since it was written"):
        render_report(results, experiments)
    outside = tmp_path / "outside.png"
    outside.write_bytes(original)
    figure.unlink()
    figure.symlink_to(outside)
    with pytest.raises(ReportInputError, match="symbolic link"):
        render_report(results, experiments)


def test_an_edited_metrics_file_is_refused_by_the_report(reported):
    """The report renders verified files only: a metrics file edited after its run is
    refused in one line naming it (exit 2), as ``rwp check`` calls it stale."""
    results, _ = reported
    metrics = results / "fig2_as_printed" / "metrics.csv"
    metrics.write_bytes(metrics.read_bytes().replace(b"True", b"False"))
    code, err = run_cli("report", "--out", str(results))
    assert code == 2 and "fig2_as_printed/metrics.csv: changed since it was written" in err


def test_an_edited_figure_of_the_reports_cache_is_drawn_again(reported):
    """The report's figure cache (figures/<key>.inputs.json) holds each file's SHA-256: an
    edited figure is not served from it but drawn again, to the same bytes as before."""
    results, experiments = reported
    records = [
        p for p in (results / "figures").glob("*.inputs.json") if p.name != "report.inputs.json"
    ]
    key = records[0].name.removesuffix(".inputs.json")
    png = results / "figures" / f"{key}.png"
    good = png.read_bytes()
    png.write_bytes(good[:-1] + bytes([good[-1] ^ 1]))
    render_report(results, experiments)
    assert png.read_bytes() == good


# ----------------------------------------------------------------------------- property tests

NAME_CHARS = string.ascii_letters + string.digits + "._-/~\\ \0"
names = st.text(alphabet=NAME_CHARS, min_size=0, max_size=24) | st.sampled_from(
    ["..", "../x", "a/../../x", "/abs", "~/x", "a/./b", "a//b", ".", "", "a/\0"]
)


@settings(max_examples=300, deadline=None)
@given(name=names)
def test_a_name_is_confined_or_refused(name):
    try:
        parts = parts_of(name)
    except ValueError:
        return
    assert ".." not in parts and "" not in parts and "." not in parts
    assert not name.startswith(("/", "~")) and "\0" not in name


#: A random tree: depth, then at each level a folder, a link to a folder outside, a link to
#: a file outside, or a named pipe.
layers = st.lists(st.sampled_from(["dir", "dirlink", "filelink", "fifo"]), min_size=1, max_size=4)


def _build(root: Path, outside: Path, kinds: list[str]) -> list[str]:
    """Make ``root/d0/d1/...`` with the last element of the given kind; names on the way."""
    here, rel = root, []
    for depth, kind in enumerate(kinds):
        name = f"d{depth}"
        rel.append(name)
        target = here / name
        last = depth == len(kinds) - 1
        if kind == "dir" or not last:
            target.mkdir(exist_ok=True)
        elif kind == "dirlink":
            target.symlink_to(outside)
        elif kind == "filelink":
            target.symlink_to(outside / "secret.txt")
        else:
            os.mkfifo(target)
        here = target
    return rel


@settings(
    max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture]
)
@given(kinds=layers, tail=st.lists(st.sampled_from(["secret.txt", "x.csv", "sub"]), max_size=2))
def test_links_and_pipes_at_random_depths_are_never_followed(tmp_path_factory, kinds, tail):
    """Whatever lies on the way (a link to a folder or a file outside, a named pipe, at any
    depth), reading, hashing, listing, writing and removing through the door touch nothing
    outside and read nothing from outside; a read of a link or a pipe is refused."""
    base = tmp_path_factory.mktemp("prop")
    root, outside = base / "results", base / "outside"
    root.mkdir()
    outside.mkdir()
    (outside / "secret.txt").write_text("SECRET")
    (outside / "x.csv").write_text("a\n1\n")
    rel = "/".join(_build(root, outside, kinds) + tail)
    before = snapshot(outside)
    door = Folder(root)
    crossing = kinds[-1] != "dir"  # a link or a pipe is on the way (or is the name)
    for action in ("read", "sha", "list", "write", "remove", "tree", "kind"):
        try:
            if action == "read":
                data = door.read_bytes(rel)
                assert b"SECRET" not in data
            elif action == "sha":
                door.sha256(rel)
            elif action == "list":
                assert all(n not in ("secret.txt", "x.csv") or not crossing
                           for n, _ in door.entries(rel))  # fmt: skip
            elif action == "write":
                door.write_bytes(rel, b"new")
            elif action == "remove":
                door.remove(rel)
            elif action == "tree":
                door.remove_tree(rel)
            else:
                door.kind(rel)
        except FolderError as exc:
            assert exc.exit_code in (1, 2)
        assert snapshot(outside) == before, action
    if crossing and not tail and kinds[-1] != "dir":
        with pytest.raises(FolderError):
            Folder(root).read_bytes("/".join(f"d{i}" for i in range(len(kinds))))


@settings(max_examples=60, deadline=None)
@given(
    data=st.binary(min_size=1, max_size=200), spot=st.integers(min_value=0), bit=st.integers(0, 7)
)
def test_an_edited_file_is_never_served(tmp_path_factory, data, spot, bit):
    """A file read with the digest of what was written: any flipped bit is refused; a cache
    entry with any flipped bit is deleted and reported absent."""
    root = tmp_path_factory.mktemp("edit")
    door = Folder(root)
    door.write_bytes("f.bin", data)
    digest = hashlib.sha256(data).hexdigest()
    assert door.read_bytes("f.bin", digest=digest) == data
    i = spot % len(data)
    edited = data[:i] + bytes([data[i] ^ (1 << bit)]) + data[i + 1 :]
    (root / "f.bin").write_bytes(edited)
    with pytest.raises(FolderError, match="changed since it was written"):
        door.read_bytes("f.bin", digest=digest)
    cache = Cache(door.sub("cache"))
    cache.put("k", data)
    assert cache.get("k") == data
    entry = root / "cache" / "k.entry"
    raw = entry.read_bytes()
    j = spot % len(raw)
    entry.write_bytes(raw[:j] + bytes([raw[j] ^ (1 << bit)]) + raw[j + 1 :])
    assert cache.get("k") is None
    assert not entry.exists()  # deleted, to be recomputed
