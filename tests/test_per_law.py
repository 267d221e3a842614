"""The per-law compiled drivers: cached on disk across processes, same results as the
law-argument drivers, and a fallback where their folder cannot be written."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from rwp import controllers, sim
from rwp.jit import HAVE_NUMBA

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")

ROOT = Path(__file__).resolve().parents[1]
PROBE = (
    "from rwp import controllers, sim; from rwp.sim.per_law import drivers; "
    "sim.simulate('lqr', [[0.1, 0.0]], 50, u_bound=10.0, backend='numba'); "
    "print(sum(drivers(controllers.get('lqr')).trajectories_serial.stats.cache_hits.values()))"
)


def _probe(env: dict[str, str]) -> int:
    res = subprocess.run([sys.executable, "-c", PROBE], capture_output=True, text=True, env=env,
                         cwd=ROOT, check=True)  # fmt: skip
    return int(res.stdout.split()[-1])


def test_a_second_process_loads_the_driver_from_the_disk_cache(tmp_path):
    env = dict(os.environ, RWP_CACHE_DIR=str(tmp_path), NUMBA_CACHE_DIR=str(tmp_path / "nb"))
    env["PYTHONPATH"] = os.pathsep.join([str(ROOT), env.get("PYTHONPATH", "")])
    assert _probe(env) == 0  # empty cache: compiled
    assert _probe(env) == 1  # fresh process: loaded, not compiled
    assert (tmp_path / "drivers" / "lqr.py").is_file()


def test_the_written_module_is_rewritten_only_when_its_source_changes(tmp_path):
    from rwp.sim import per_law

    path = tmp_path / "ioc.py"
    text = per_law.source("ioc", "rwp.controllers.ioc")
    per_law._write(path, text)
    stamp = path.stat().st_mtime_ns
    os.utime(path, ns=(stamp - 10**9, stamp - 10**9))
    per_law._write(path, text)
    assert path.stat().st_mtime_ns == stamp - 10**9  # unchanged: numba's cache stays valid
    per_law._write(path, text + "# changed\n")
    assert path.read_text().endswith("# changed\n")


@pytest.mark.parametrize("law", ["ioc", "lyapunov", "swing_ioc"])
def test_per_law_and_law_argument_drivers_agree_bit_for_bit(law):
    from rwp.sim import euler_numba
    from rwp.sim.per_law import drivers

    x0 = np.column_stack([np.linspace(-0.2, 0.2, 7), np.zeros(7)])
    b = sim.prepare(law, x0, 300, u_bound=10.0)
    W = np.ascontiguousarray(0.02 * np.abs(x0[:, 0])[None])
    args = (b.x0, b.P, b.K, W, b.threshold, 300, 1, 0.02, np.pi / 2, 1e-9)
    d = drivers(controllers.get(law))
    for name in ("metrics", "metrics_serial"):
        ours, ref = getattr(d, name)(*args), getattr(euler_numba, name)(b.law.kernel, *args)
        for a, r in zip(ours, ref, strict=True):
            np.testing.assert_array_equal(a, r)


def test_an_unwritable_folder_falls_back_to_the_law_argument_drivers(tmp_path, monkeypatch):
    from rwp.sim import per_law

    blocker = tmp_path / "file"
    blocker.write_text("")
    monkeypatch.setenv("RWP_CACHE_DIR", str(blocker))  # drivers/ cannot be made under a file
    per_law._module.cache_clear()
    try:
        definition = controllers.get("idapbc")
        assert isinstance(per_law.drivers(definition), per_law._Bound)
        x0 = [[0.1, 0.0], [-0.05, 0.0]]
        got = sim.simulate("idapbc", x0, 100, u_bound=10.0, backend="numba")
        want = sim.simulate("idapbc", x0, 100, u_bound=10.0, backend="numpy")
        np.testing.assert_array_equal(got.x1, want.x1)
    finally:
        per_law._module.cache_clear()
