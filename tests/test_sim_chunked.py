"""Compiled calls in chunks (rwp.sim.chunked): bit-identical results, and signal handlers
that run between chunks."""

from __future__ import annotations

import signal

import numpy as np
import pytest

from rwp import sim
from rwp.jit import HAVE_NUMBA
from rwp.metrics import Band
from rwp.sim import chunked

pytestmark = pytest.mark.skipif(not HAVE_NUMBA, reason="numba not installed")

#: Runs that settle, saturate, fall, diverge (unbounded, printed scaling) and start hanging
#: near the bottom (simulate() refuses a NaN start).
X0 = np.array([[0.12, 0.0], [1.3, 0.0], [-0.4, 2.0], [3.0, 0.0], [0.05, -0.3]] * 8)
KEYS = ("x1", "x2", "u", "wheel_speed", "diverged_at")


def _run(law="ioc", n=900, **kw):
    kw.setdefault("u_bound", np.repeat([10.0, 10.0, 5.0, 10.0, np.inf], 8))
    return sim.simulate(law, X0, n, backend="numba", wheel_speed0=1.5, **kw)


class _Counting:
    def __init__(self, fn):
        self.fn, self.calls = fn, 0

    def __call__(self, *args, **kw):
        self.calls += 1
        return self.fn(*args, **kw)


@pytest.mark.parametrize(("steps", "law", "options"), [
    (1000, "ioc", None),  # a few runs per chunk
    (300, "ioc", None),  # runs longer than a chunk: spans of samples
    (2, "lyapunov", {"scaling": "printed"}),  # the shortest spans, diverging runs
])  # fmt: skip
def test_chunked_trajectories_equal_one_call_bit_for_bit(monkeypatch, steps, law, options):
    whole = _run(law, options=options)
    spy = _Counting(chunked.trajectories)
    monkeypatch.setattr(chunked, "CHUNK_STEPS", steps)
    driver_calls = []
    real = sim.trajectory_driver

    def counted(batch):
        d = _Counting(real(batch))
        driver_calls.append(d)
        return d

    monkeypatch.setattr(sim, "trajectory_driver", counted)
    monkeypatch.setattr(sim.chunked, "trajectories", spy)
    parts = _run(law, options=options)
    assert spy.calls == 1 and driver_calls[0].calls > 1  # it was chunked
    for key in KEYS:
        np.testing.assert_array_equal(getattr(parts, key), getattr(whole, key), err_msg=key)


def test_chunked_metrics_equal_one_call_bit_for_bit(monkeypatch):
    bands = [Band("relative", 0.02), Band("absolute", 0.01)]
    whole = sim.simulate("ioc", X0, 700, output="metrics", bands=bands, backend="numba")
    monkeypatch.setattr(chunked, "CHUNK_STEPS", 2000)
    assert len(chunked.run_slices(len(X0), 700)) > 1
    parts = sim.simulate("ioc", X0, 700, output="metrics", bands=bands, backend="numba")
    for a, b in zip(whole, parts, strict=True):
        for key in a:
            np.testing.assert_array_equal(a[key], b[key], err_msg=key)


def test_a_signal_is_acted_on_between_chunks(monkeypatch):
    """SIGINT raised while the first chunk runs stops the run after that chunk: the
    handler runs between compiled calls, not when the whole batch returns."""
    monkeypatch.setattr(chunked, "CHUNK_STEPS", 2000)
    real = sim.trajectory_driver
    calls = []

    def interrupting(batch):
        d = real(batch)

        def call(*args):
            calls.append(args[0].shape[0])  # the runs of this call
            d(*args)
            if len(calls) == 1:
                signal.raise_signal(signal.SIGINT)  # delivered when the call returns

        return call

    monkeypatch.setattr(sim, "trajectory_driver", interrupting)
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    try:
        with pytest.raises(KeyboardInterrupt):
            _run(n=900)
    finally:
        signal.signal(signal.SIGINT, previous)
    assert len(calls) == 1 and calls[0] < len(X0)  # the later runs were never started


def test_spans_cover_every_sample_and_share_their_ends():
    for n, steps in ((10, 3), (2, 2), (7, 100), (1000, 250)):
        spans = chunked.sample_spans(n, steps)
        assert spans[0][0] == 0 and spans[-1][1] == n
        assert all(e - s <= max(steps, 2) and e - s >= 2 for s, e in spans if n >= 2)
        assert all(b[0] == a[1] - 1 for a, b in zip(spans, spans[1:], strict=False))
