"""Progress of long steps (``rwp.runs.progress``) and the per-law compile lines
(``rwp.runs.compile``)."""

from __future__ import annotations

import io

import pytest

from rwp.runs import compile as compiling
from rwp.runs import progress


def test_plain_lines_wait_for_the_delay_then_give_counts_an_eta_and_the_end():
    now = [0.0]
    out = io.StringIO()
    with progress.plain_lines(10, "limits", stream=out, delay=5, every=10,
                              clock=lambda: now[0]) as advance:  # fmt: skip
        advance(1)  # at 0 s: quiet
        now[0] = 6.0
        advance(2)  # 3 of 10 after 6 s: 14 s to go
        now[0] = 8.0
        advance(1)  # within 10 s of the last line: quiet
        now[0] = 20.0
    lines = out.getvalue().splitlines()
    assert lines[0] == "rwp: limits: 3/10 (30 %), ETA 0:14"
    assert lines[-1] == "rwp: limits: 4/10 (40 %), done in 0:20"
    assert len(lines) == 2


def test_a_quick_step_prints_nothing_and_labels_are_made_printable():
    out = io.StringIO()
    with progress.plain_lines(3, "a\x1b[2Jb", stream=out, clock=lambda: 0.0) as advance:
        advance(3)
    assert out.getvalue() == ""
    now = [0.0]
    with progress.plain_lines(1, "a\x1b[2Jb", stream=out, delay=0, clock=lambda: now[0]) as adv:
        adv(1)
    assert "\x1b" not in out.getvalue() and "a?[2Jb" in out.getvalue()


def test_no_progress_and_the_factory_for_a_log():
    with progress.no_progress(5, "x") as advance:
        advance(5)
    factory = progress.bars(io.StringIO())  # not a terminal: plain lines
    with factory(2, "step") as advance:
        advance(2)


def test_a_slow_law_gets_a_compile_line_and_a_quick_one_none(monkeypatch):
    pytest.importorskip("numba")
    monkeypatch.setattr(compiling, "NOTICE_AFTER_S", 0.05)
    said: list[str] = []

    def load(law: str) -> None:
        import time

        from numba.core import event

        if law == "slow":  # compiles: numba triggers its compile event
            with event.trigger_event("numba:compile", data={}):
                time.sleep(0.3)
        if law == "cached":  # a slow load from numba's cache: no compile event
            time.sleep(0.3)

    seconds = compiling.prepare(["quick", "slow", "cached"], said.append, load=load)
    assert set(seconds) == {"quick", "slow", "cached"}
    assert said[0].startswith("compiling the slow driver")
    assert said[1].startswith("slow driver compiled in")
    assert said[2] == "loading the cached driver from numba's cache ..."
    assert said[3].startswith("cached driver loaded from numba's cache in")
    assert len(said) == 4


def test_a_real_cache_load_is_not_called_compiling(monkeypatch):
    """A driver numba has compiled (or cached) already is not announced as compiling."""
    pytest.importorskip("numba")
    compiling.prepare(["ioc"], None)  # compiled or loaded once in this process
    monkeypatch.setattr(compiling, "NOTICE_AFTER_S", 0.0)
    said: list[str] = []
    compiling.prepare(["ioc"], said.append)
    assert not any("compil" in line for line in said), said
