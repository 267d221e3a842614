"""The numpy backend of the Euler model eq. (4), under the historical name ``simulate``.

:func:`simulate` is ``rwp.sim.simulate(..., backend="numpy")``: the scalar equations of
:mod:`rwp.model` and the law's own source, evaluated on arrays (vectorised over runs,
looping over samples). Sample convention (Appendix 1, lines 11-25): sample ``k`` is time
``k Ts``; ``x[0] = x0``; for ``k = 0 .. N-2``: ``u[k] = sat(law(x[k]))`` and
``x[k+1] = f(x[k]) + g u[k]`` (eq. (5)). The last control ``u[N-1]`` is the law at
``x[N-1]`` (Appendix 1 leaves it at 0 because its loop stops one sample earlier). The wheel
speed follows ``theta'' = c u`` with the same Euler step, ``w[k+1] = w[k] + Ts c u[k]``.

A run whose state becomes non-finite or exceeds ``divergence_threshold`` is flagged
``diverged`` at that sample; its later samples are NaN in the trajectory arrays and it no
longer contributes to the computation. Metrics treat it explicitly (see ``rwp.metrics``).
"""

from __future__ import annotations

from typing import Any

from numpy.typing import ArrayLike

from rwp import sim
from rwp.model import DIVERGENCE_THRESHOLD
from rwp.sim.batch import Trajectories, plant_batch
from rwp.sim.batch import per_run as _batch

__all__ = ["DIVERGENCE_THRESHOLD", "Trajectories", "_batch", "plant_batch", "simulate"]


def simulate(controller: str, x0: ArrayLike, n_samples: int, **setup: Any) -> Trajectories:
    """``rwp.sim.simulate`` on the numpy backend, Euler model eq. (4).

    ``setup``: the keyword arguments of :func:`rwp.sim.batch.prepare` (``params``,
    ``options``, ``plant``, ``design``, ``u_bound``, ``wheel_speed0``,
    ``divergence_threshold``). Defaults (see :func:`rwp.sim.batch.prepare`): the paper's
    plant, the law's registered parameters, **no input bound** (``u_bound = inf``), the
    wheel at rest.
    """
    return sim.simulate(controller, x0, n_samples, backend="numpy", **setup)
