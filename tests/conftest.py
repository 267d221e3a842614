"""Shared test configuration: a deterministic hypothesis profile, a seeded generator, and
SIGINT as a process started in the foreground has it."""

from __future__ import annotations

import signal

import numpy as np
import pytest
from hypothesis import HealthCheck, settings

settings.register_profile(
    "rwp",
    max_examples=60,
    deadline=None,
    derandomize=True,
    suppress_health_check=[HealthCheck.too_slow],
)
settings.load_profile("rwp")


@pytest.fixture
def rng() -> np.random.Generator:
    """A seeded generator, fresh for every test."""
    return np.random.default_rng(20200419)


def pytest_configure(config: pytest.Config) -> None:
    """A suite started in the background (``make test &``, nohup, a job runner) begins with
    SIGINT ignored, which every process it starts inherits and which rwp keeps ignored on
    purpose (:func:`rwp.interrupts.handled`). The tests of what Ctrl-C does need a process
    Ctrl-C reaches: Python's default handler is put back for the session, so the commands
    and workers the tests start get the default too (a caught signal is reset by exec)."""
    if signal.getsignal(signal.SIGINT) is signal.SIG_IGN:
        signal.signal(signal.SIGINT, signal.default_int_handler)
