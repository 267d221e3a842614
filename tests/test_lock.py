"""requirements.lock: every requirement pinned exactly and hashed, and the reviewed pins."""

from __future__ import annotations

import re
from pathlib import Path

LOCK = Path(__file__).resolve().parents[1] / "requirements.lock"


def _requirements() -> dict[str, tuple[str, list[str]]]:
    """``{name: (version, hashes)}`` of the lock (continuation lines joined)."""
    text = LOCK.read_text(encoding="utf-8").replace("\\\n", " ")
    found = {}
    for line in text.splitlines():
        line = line.split("#", 1)[0].strip()
        if not line:
            continue
        # name==version, an optional environment marker, the hashes
        match = re.match(
            r"^([A-Za-z0-9_.-]+)==([^\s;]+)(?:\s*;[^-]+?)?((?:\s+--hash=sha256:[0-9a-f]{64})*)\s*$",
            line,
        )
        assert match, f"not an exact, hashed pin: {line!r}"
        hashes = re.findall(r"sha256:([0-9a-f]{64})", match[3])
        found[match[1].lower().replace("_", "-")] = (match[2], hashes)
    return found


def test_every_requirement_is_pinned_with_a_hash():
    requirements = _requirements()
    assert len(requirements) > 100
    assert all(hashes for _, hashes in requirements.values())


def test_lock_holds_the_tools_and_the_reviewed_pins():
    requirements = _requirements()
    for name, version in {
        "casadi": "3.8.2",
        "pyarrow": "26.0.1",
        "python-dateutil": "2.9.0.post0",
        "py-cpuinfo": "9.0.0",
        "pytest-benchmark": "5.2.3",
    }.items():
        assert requirements[name][0] == version, name
    for name in ("mypy", "jupyterlab", "ipywidgets", "nbconvert", "six"):
        assert name in requirements
    assert "py-cpuinfo2" not in requirements  # installs the same `cpuinfo` module


def test_makefile_installs_with_required_hashes():
    makefile = (LOCK.parent / "Makefile").read_text(encoding="utf-8")
    assert "--require-hashes -r requirements.lock" in makefile


def test_lock_holds_the_wheels_of_every_supported_python():
    """Compiled with ``--universal``: a compiled package carries the hashes of its wheels for
    every CPython and platform (one hash per wheel), not just of the Python that made it, so
    ``--require-hashes`` installs on 3.11, 3.12 and 3.13 alike (CI runs 3.11 and 3.12)."""
    requirements = _requirements()
    for name in ("numpy", "scipy", "numba", "llvmlite", "pyarrow", "pydantic-core", "casadi"):
        assert len(requirements[name][1]) >= 3, name
