"""Short spellings of ``rwp.sim.simulate`` for the tests: the numpy backend, and metrics."""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

from rwp import sim
from rwp.metrics import Band

BAND = Band()


def simulate(law: Any, x0: Any, n_samples: int, **kw: Any) -> Any:
    """``rwp.sim.simulate`` on the numpy backend (the law's source evaluated on arrays)."""
    kw.setdefault("backend", "numpy")
    return sim.simulate(law, x0, n_samples, **kw)


def simulate_metrics(law: Any, x0: Any, n_samples: int, *, band: Band = BAND, **kw: Any):
    """The metrics columns of one x1 band (default backend: ``"auto"``)."""
    return sim.simulate(law, x0, n_samples, output="metrics", bands=[band], **kw)[0]


def simulate_metrics_bands(
    law: Any, x0: Any, n_samples: int, *, bands: Sequence[Band] = (Band(),), **kw: Any
):
    """One metrics dict per x1 band of ``bands`` (default backend: ``"auto"``)."""
    return sim.simulate(law, x0, n_samples, output="metrics", bands=bands, **kw)
