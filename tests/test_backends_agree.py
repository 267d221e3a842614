"""The numpy and compiled backends agree on every run of every committed simulation spec.

Both run the same scalar source of each law and of eq. (4), so trajectories agree bit for
bit. Runs whose loop chatters between the saturation bounds (printed scaling of eqs.
(34)-(35), high gain) are the "sensitive" class of the region-of-attraction study: there a
last-bit difference would grow into a different run, so bit-identity is what makes the two
backends interchangeable on them; they are counted and reported, never excused.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

from rwp import sim
from rwp.cli import experiment_specs
from rwp.jit import HAVE_NUMBA
from rwp.runs.expand import expand
from rwp.runs.simulation import chunk_jobs
from rwp.spec.load import load_spec
from rwp.spec.schema import SimulationSpec

ROOT = Path(__file__).resolve().parents[1]
SPECS = [p for p in experiment_specs(ROOT / "experiments")
         if isinstance(load_spec(p), SimulationSpec)]  # fmt: skip

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")


def _chattering(traj) -> np.ndarray:
    """Runs whose input switches from one bound to the other more than 10 times."""
    u, U = traj.u, traj.u_bound[:, None]
    at_hi, at_lo = u >= U, u <= -U
    flips = np.sum(at_hi[:, 1:] & at_lo[:, :-1], axis=1) + np.sum(at_lo[:, 1:] & at_hi[:, :-1], 1)
    return flips > 10


@pytest.mark.parametrize("path", SPECS, ids=[p.stem for p in SPECS])
def test_backends_agree_on_every_run_of_the_spec(path):
    spec = load_spec(path)
    runs = expand(spec, path.stem)
    n_runs = n_sensitive = 0
    for job in chunk_jobs(spec, runs, with_reference=False):
        kw = dict(params=job.params, options=job.options, plant=job.plant, u_bound=job.u_bound)
        a = sim.simulate(job.law, job.x0, job.n_samples, backend="numpy", **kw)
        b = sim.simulate(job.law, job.x0, job.n_samples, backend="numba", **kw)
        for key in ("x1", "x2", "u", "wheel_speed", "diverged_at"):
            np.testing.assert_array_equal(getattr(a, key), getattr(b, key), err_msg=key)
        n_runs += job.x0.shape[0]
        n_sensitive += int(_chattering(a).sum())
    assert n_runs == len(runs)
    print(f"{path.stem}: {n_runs} runs equal bit for bit, {n_sensitive} of them chattering")
