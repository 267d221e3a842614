"""IPOPT solves cached by the digest of their inputs (rwp.limits.solve_cache)."""

from __future__ import annotations

import io
import math
import os
from dataclasses import replace

import numpy as np
import pytest

from rwp.folder import CACHE_MAGIC
from rwp.limits.solve_cache import FOLDER, SUFFIX, open_cache
from rwp.limits.timeopt import Case, TimeOptimal

CASE = Case(78.4, 1.08, 1e-3, 10.0, (3.0 * math.pi / 180, 0.0))
H = 300


def _nlp(cache, case=CASE, horizon=H):
    return TimeOptimal(case, horizon, "origin", max_iter=200, cache=cache)


def _no_ipopt(*args, **kwargs):
    raise AssertionError("IPOPT was called for a cached solve")


class _Counting:
    """A CasADi solver that counts its calls."""

    def __init__(self, solver):
        self.solver, self.calls = solver, 0

    def __call__(self, **kw):
        self.calls += 1
        return self.solver(**kw)

    def stats(self):
        return self.solver.stats()


def _same(a, b):
    assert (a.status, a.iterations, a.feasible, a.n) == (b.status, b.iterations, b.feasible, b.n)
    assert a.seconds == b.seconds
    np.testing.assert_array_equal(a.residual, b.residual)
    np.testing.assert_array_equal(a.violation, b.violation)
    if a.x is not None:
        np.testing.assert_array_equal(a.x, b.x)
        np.testing.assert_array_equal(a.u, b.u)


def test_a_repeated_solve_comes_from_the_cache_bit_for_bit(tmp_path):
    cache = open_cache(tmp_path / ".cache")
    assert cache is not None
    first = _nlp(cache)
    m1 = first.minimum()
    assert m1.n_star is not None and len(list((tmp_path / ".cache" / FOLDER).glob("*" + SUFFIX)))
    again = _nlp(cache)
    again._solver = _no_ipopt  # every solve must be served from the cache
    m2 = again.minimum()
    assert (m1.n_star, m1.status) == (m2.n_star, m2.status)
    assert len(m1.solves) == len(m2.solves)
    for a, b in zip(m1.solves, m2.solves, strict=True):
        _same(a, b)
    third = _nlp(cache)
    third.minimum()
    assert third._built is None  # all from the cache: no NLP built
    # without the cache the same solves are recomputed to the same values
    plain = _nlp(None).minimum()
    for a, b in zip(m1.solves, plain.solves, strict=True):
        assert a.status == b.status and a.iterations == b.iterations
        if a.x is not None:
            np.testing.assert_array_equal(a.x, b.x)


def test_another_problem_is_not_served_from_the_cache(tmp_path):
    cache = open_cache(tmp_path / ".cache")
    nlp = _nlp(cache)
    guess = nlp.linear_guess(200)
    nlp.solve(200, guess)
    other = _nlp(cache, case=Case(78.4, 1.08, 1e-3, 9.0, CASE.x0))
    other._solver = _no_ipopt
    with pytest.raises(AssertionError, match="IPOPT was called"):
        other.solve(200, guess)
    longer = _nlp(cache, horizon=H + 1)
    longer._solver = _no_ipopt
    with pytest.raises(AssertionError, match="IPOPT was called"):
        longer.solve(200, longer.linear_guess(200))


def test_a_corrupt_or_linked_entry_is_recomputed_never_followed(tmp_path):
    cache = open_cache(tmp_path / ".cache")
    nlp = _nlp(cache)
    guess = nlp.linear_guess(200)
    want = nlp.solve(200, guess)
    (entry,) = (tmp_path / ".cache" / FOLDER).glob("*" + SUFFIX)
    entry.write_bytes(b"not an npz file")
    recomputed = _nlp(cache).solve(200, guess)  # differs from the stored one in its seconds
    _same(replace(recomputed, seconds=want.seconds), want)
    # a link in place of the entry is not read (and not written through)
    outside = tmp_path / "outside.npz"
    outside.write_bytes(entry.read_bytes())
    entry.unlink()
    entry.symlink_to(outside)
    before = outside.read_bytes()
    again = _nlp(cache)
    again._solver = _Counting(again._solver)
    again.solve(200, guess)
    assert again._solver.calls == 1 and outside.read_bytes() == before


def _counted_solve(cache, guess):
    nlp = _nlp(cache)
    nlp._solver = _Counting(nlp._solver)
    return nlp.solve(200, guess), nlp._solver.calls


@pytest.mark.parametrize("damage", ["flipped bit", "edited point", "truncated"])
def test_a_damaged_entry_is_deleted_and_recomputed_never_served(tmp_path, damage):
    """An entry whose content no longer has its recorded digest (one flipped bit, a point
    edited into a valid .npz under the old header, a cut) is recomputed, not served, and
    does not fail the run; the recomputed entry replaces it."""
    cache = open_cache(tmp_path / ".cache")
    nlp = _nlp(cache)
    guess = nlp.linear_guess(200)
    want = nlp.solve(200, guess)
    (entry,) = (tmp_path / ".cache" / FOLDER).glob("*" + SUFFIX)
    data = entry.read_bytes()
    head, _, content = data.partition(b"\n")
    assert head.startswith(CACHE_MAGIC)
    if damage == "flipped bit":
        spot = len(head) + 1 + len(content) // 2
        damaged = data[:spot] + bytes([data[spot] ^ 0x01]) + data[spot + 1 :]
    elif damage == "edited point":
        with np.load(io.BytesIO(content), allow_pickle=False) as z:
            w, meta = np.array(z["w"]) + 1e-3, z["meta"]
            buffer = io.BytesIO()
            np.savez(buffer, w=w, meta=meta)
        damaged = head + b"\n" + buffer.getvalue()
    else:
        damaged = data[: len(data) // 2]
    entry.write_bytes(damaged)
    got, calls = _counted_solve(cache, guess)
    assert calls == 1  # recomputed by IPOPT, not taken from the damaged entry
    _same(replace(got, seconds=want.seconds), want)
    assert entry.read_bytes() != damaged  # replaced by a good entry
    _, calls = _counted_solve(cache, guess)
    assert calls == 0  # and that one is served


def test_a_linked_cache_folder_is_not_used(tmp_path):
    elsewhere = tmp_path / "elsewhere"
    elsewhere.mkdir()
    (tmp_path / "out").mkdir()
    os.symlink(elsewhere, tmp_path / "out" / ".cache")
    assert open_cache(tmp_path / "out" / ".cache") is None
    (tmp_path / "out2" / ".cache").mkdir(parents=True)
    os.symlink(elsewhere, tmp_path / "out2" / ".cache" / FOLDER)
    assert open_cache(tmp_path / "out2" / ".cache") is None
    assert list(elsewhere.iterdir()) == []
