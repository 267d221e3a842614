"""A property of ``rwp run`` over spec values and result-file contents (hypothesis): whatever
the values and whatever was done to the files of a previous run, the command ends with
status 0, 1 or 2, at most one line of error and no traceback, within a time bound, and
nothing outside the output folder is read into it or changed."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path

import yaml
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rwp import analyses, cli  # noqa: F401 - loaded once, before any fork
from rwp.runs import runner  # noqa: F401 - loaded once, before any fork
from tests import limited_cli

#: Wall-time limit per command (the modules are loaded; a small spec runs in about 1 s).
SECONDS = 60

values = st.fixed_dictionaries(
    {
        "n_samples": st.one_of(st.integers(-5, 300), st.sampled_from([0, 1, 2, 10**9])),
        "Ts": st.one_of(
            st.sampled_from([1e-3, 5e-3, 1e-9, 0.0, -1e-3, 1e3]),
            st.floats(1e-6, 1e-1),
        ),
        "x1": st.one_of(st.floats(-4.0, 4.0), st.sampled_from([1e300, -0.0])),
        "q21": st.lists(st.one_of(st.floats(1.0, 1e9), st.just(-1.0)), min_size=1, max_size=3),
        "trajectories": st.booleans(),
    }
)
DAMAGE = [
    "none",
    "truncate-manifest",
    "garbage-provenance",
    "deep-manifest",
    "absolute-entry",
    "fifo-metrics",
    "link-metrics",
    "non-utf8-manifest",
    "link-cache",
    "empty-metrics",
]


def _spec(v: dict) -> str:
    return yaml.safe_dump(
        {
            "title": "property",
            "setup": "as_printed",
            "n_samples": v["n_samples"],
            "plant": {"Ts": v["Ts"]},
            "initial_state": {"x1": v["x1"], "unit": "rad"},
            "controllers": [{"label": "IOC", "law": "ioc"}],
            "sweep": {"q21": v["q21"]},
            "outputs": {"trajectories": v["trajectories"]},
        }
    )


def _damage(out: Path, outside: Path, kind: str) -> None:
    folder = out / "prop"
    if kind == "link-cache":
        cache = out / ".cache"
        if cache.is_dir() and not cache.is_symlink():
            for entry in ("lock", "staging"):
                path = cache / entry
                if path.is_symlink() or path.is_file():
                    path.unlink()
                elif path.is_dir():
                    os.rename(path, cache / f"{entry}-moved")
            (cache / "lock").symlink_to(outside / "secret.txt")
        return
    if not folder.is_dir():
        return
    manifest, metrics = folder / "manifest.json", folder / "metrics.csv"
    if kind == "truncate-manifest":
        manifest.write_bytes(manifest.read_bytes()[:17])
    elif kind == "garbage-provenance":
        (folder / "provenance.json").write_bytes(b"\x00\xff{]")
    elif kind == "deep-manifest":
        manifest.write_text("[" * 100_000 + "]" * 100_000)
    elif kind == "absolute-entry":
        text = manifest.read_text().replace('"metrics.csv"', f'"{outside / "secret.txt"}"')
        manifest.write_text(text)
    elif kind == "fifo-metrics":
        metrics.unlink(missing_ok=True)
        os.mkfifo(metrics)
    elif kind == "link-metrics":
        metrics.unlink(missing_ok=True)
        metrics.symlink_to(outside / "secret.txt")
    elif kind == "non-utf8-manifest":
        manifest.write_bytes(b'{"name": "\xff\xfe"}')
    elif kind == "empty-metrics":
        metrics.write_bytes(b"")


def _snapshot(folder: Path) -> dict[str, tuple[str, bytes]]:
    found = {}
    for path in sorted(folder.rglob("*")):
        if path.is_symlink():
            found[path.name] = ("link", os.readlink(path).encode())
        elif path.is_file():
            found[path.name] = ("file", path.read_bytes())
    return found


def run_limited(argv: list[str], err_file: Path) -> tuple[int, float]:
    """``rwp argv`` limited to :data:`SECONDS` of wall time (:mod:`tests.limited_cli`)."""
    return limited_cli.run_limited(argv, err_file, SECONDS)


def _check(code: int, seconds: float, err: str) -> None:
    assert code in (0, 1, 2), (code, err)
    assert seconds < SECONDS
    assert "Traceback" not in err, err
    errors = [line for line in err.splitlines() if line.strip() and not line.startswith("rwp: ")]
    assert len(errors) <= 1, err
    if code:
        assert err.strip(), "a failure says why"


@settings(
    max_examples=10,
    deadline=None,
    suppress_health_check=[HealthCheck.too_slow, HealthCheck.function_scoped_fixture],
)
@given(values=values, damage=st.sampled_from(DAMAGE))
def test_any_values_and_any_damage_end_in_0_1_or_2_with_one_line(values, damage):
    with tempfile.TemporaryDirectory() as tmp:
        root = Path(tmp)
        outside = root / "outside"
        outside.mkdir()
        (outside / "secret.txt").write_text("private")
        spec = root / "exp" / "prop.yaml"
        spec.parent.mkdir()
        spec.write_text(_spec(values))
        out = root / "out"
        before = _snapshot(outside)
        argv = ["run", str(spec), "--out", str(out), "--jobs", "1", "--sample-budget", "1e9"]
        code, seconds = run_limited(argv, root / "err1")
        _check(code, seconds, (root / "err1").read_text())
        _damage(out, outside, damage)
        code, seconds = run_limited(argv, root / "err2")
        err = (root / "err2").read_text()
        _check(code, seconds, err)
        assert _snapshot(outside) == before
        assert "private" not in err
        for path in out.rglob("*") if out.is_dir() else []:
            if path.is_file() and not path.is_symlink() and path.stat().st_size < 10**6:
                assert b"private" not in path.read_bytes(), path
