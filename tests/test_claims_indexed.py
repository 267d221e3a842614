"""rwp.claims.indexed: a result table indexed once gives what the frame gives.

The fast reduction of an ungrouped measure is checked against ``reduce_measure`` itself on
random tables (values, their types, the sign of a zero and the errors); the memo of masks
against ``condition_mask`` for conditions that differ only in the type of their value; the
claims table of the indexed path against a straightforward evaluation (no memo, every
measure by ``reduce_measure``) on the committed results changed; and the verdict-robustness
bar against the order in which the perturbations are done.
"""

from __future__ import annotations

import math
import shutil
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from pydantic import ValidationError

from rwp.claims import evaluate as evaluate_module
from rwp.claims.evaluate import ResultFiles, discover_specs, evaluate, load_claims, to_csv_text
from rwp.claims.indexed import IndexedRows, indexed, measure_one
from rwp.claims.reduce import SelectionError, condition_mask, reduce_measure
from rwp.claims.schema import Measure

REPO = Path(__file__).resolve().parents[1]
VALUES = [0.0, -0.0, 1.5, -2.0, math.nan, math.inf, 3.0]


def _outcome(call: Any) -> tuple:
    """What a reduction gives: the value's type and exact text (``-0.0``, ``nan``) with n
    and n_fell, or the error's type and message."""
    try:
        value, n, n_fell = call()
    except SelectionError as exc:
        return ("error", type(exc).__name__, str(exc))
    return ("ok", type(value).__name__, repr(value), int(n), int(n_fell))


def _pandas(frame: pd.DataFrame, measure: Measure) -> tuple[Any, int, int]:
    out = reduce_measure(frame, measure)
    return out["value"].iloc[0], int(out["n"].iloc[0]), int(out["n_fell"].iloc[0])


def _both(frame: pd.DataFrame, measure: Measure) -> tuple[tuple, tuple]:
    """The outcomes of :func:`measure_one` and of the pandas reduction."""
    return _outcome(lambda: measure_one(frame, measure)), _outcome(lambda: _pandas(frame, measure))


@st.composite
def tables(draw) -> pd.DataFrame:
    n = draw(st.integers(1, 6))
    col = lambda elements: draw(st.lists(elements, min_size=n, max_size=n))  # noqa: E731
    frame = pd.DataFrame(
        {
            "law": col(st.sampled_from(["ioc", "lqr"])),
            "g": col(st.integers(-1, 2)),
            "x": col(st.sampled_from(VALUES)),
            "y": col(st.sampled_from(VALUES)),
            "b": col(st.booleans()),
            "t": pd.Series(col(st.sampled_from(["True", "True", "False", math.nan, True, "2"])),
                           dtype=object),
        }
    )  # fmt: skip
    fell = draw(st.sampled_from(["bool", "text", "none"]))
    if fell == "bool":
        frame["fell"] = col(st.booleans())
    elif fell == "text":
        frame["fell"] = pd.Series(col(st.sampled_from(["True", "False", math.nan])), dtype=object)
    return frame


WHERE = [
    {}, {"law": "ioc"}, {"x": {"lt": 1.0}}, {"g": {"in": [0, 1]}}, {"b": True}, {"t": True},
    {"x": {"finite": True}}, {"law": "lqr", "y": {"ge": 0.0}}, {"missing": 1}, {}, {},
]  # fmt: skip
PICKS = [{"column": c} for c in ("x", "y", "g", "b", "t", "t", "fell", "law", "missing")] + [
    {"expr": e} for e in ("x - y", "2 * x", "abs(x) + g", "x > y", "missing + 1")
]


@st.composite
def selections(draw) -> dict:
    return {
        **draw(st.sampled_from(PICKS)),
        "where": draw(st.sampled_from(WHERE)),
        "aggregate": draw(st.sampled_from(["min", "max", "mean", "all", "any", "only", "count"])),
    }


@st.composite
def measures(draw) -> Measure:
    data: dict[str, Any] = {"select": draw(selections())}
    other = draw(st.sampled_from([None, "minus", "divide_by"]))
    if other is not None:
        data[other] = draw(selections())
    try:
        return Measure.model_validate(data)
    except ValidationError:
        assume(False)
        raise


@settings(max_examples=600, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(frame=tables(), measure=measures())
def test_measure_one_is_reduce_measure(frame, measure):
    """Same value (type, text, sign of a zero), n and n_fell, or the same error, as the
    pandas reduction: on a fresh table, and again on one whose memo is warm."""
    expected = _outcome(lambda: _pandas(frame, measure))
    table = IndexedRows(frame)
    assert _outcome(lambda: measure_one(table, measure)) == expected
    assert _outcome(lambda: measure_one(table, measure)) == expected  # from the memo


def test_both_zeros_give_the_pandas_zero():
    """min and max over 0.0 and -0.0 keep the zero pandas keeps (its sign is printed)."""
    for values in ([0.0, -0.0], [-0.0, 0.0], [1.0, -0.0, 0.0]):
        frame = pd.DataFrame({"x": values})
        for how in ("min", "max"):
            measure = Measure.model_validate({"select": {"column": "x", "aggregate": how}})
            fast, plain = _both(frame, measure)
            assert fast == plain


@pytest.mark.parametrize("zero", [0.0, -0.0])
def test_a_ratio_over_zero_is_no_value(zero):
    frame = pd.DataFrame({"law": ["ioc", "lqr"], "x": [0.5, zero]})
    measure = Measure.model_validate({
        "select": {"column": "x", "where": {"law": "ioc"}},
        "divide_by": {"column": "x", "where": {"law": "lqr"}},
    })  # fmt: skip
    value, n, _ = measure_one(frame, measure)
    assert math.isnan(value) and n == 2
    fast, plain = _both(frame, measure)
    assert fast == plain


def test_masks_are_kept_apart_by_the_type_of_their_value():
    """``1``, ``1.0``, ``True`` and ``"1"`` select different rows of a text column: the memo
    must not hand one's mask out for another, whatever the order they are asked in."""
    frame = pd.DataFrame({"s": pd.Series(["True", "1", 1, 1.0, True], dtype=object)})
    conds = [True, "True", 1, "1", 1.0, {"ne": 1}, {"in": ["1"]}, {"lt": 1}, {"le": 1}]
    wanted = {repr(c): condition_mask(frame, "s", c) for c in conds}
    assert len({tuple(m) for m in wanted.values()}) >= 5  # they do select differently
    for order in (conds, conds[::-1]):
        table = IndexedRows(frame)
        for cond in order:
            assert (table.mask("s", cond) == wanted[repr(cond)]).all(), cond
    with pytest.raises(ValueError):
        table.mask("s", True)[0] = False  # handed out read-only


def _straightforward(monkeypatch: pytest.MonkeyPatch) -> None:
    """Evaluate without the memo and every measure by ``reduce_measure``."""

    def recompute(self: IndexedRows, key: Any, make: Any) -> Any:
        return make()

    monkeypatch.setattr(IndexedRows, "cached", recompute)
    monkeypatch.setattr(
        evaluate_module, "measure_one", lambda rows, m: _pandas(indexed(rows).frame, m)
    )


def _changed(metrics: pd.DataFrame, rng: np.random.Generator) -> pd.DataFrame:
    """The committed metrics with times, overshoots and switching rates changed and one
    run fallen: verdicts, margins and the chattering notes move."""
    out = metrics.copy()
    for column in ("settling_time_s", "overshoot_pct", "u_sign_changes_per_s"):
        if column in out:
            out[column] = out[column].astype(float) * rng.uniform(0.5, 2.0, len(out))
    if "fell" in out and len(out) > 1:
        out["fell"] = out["fell"].astype(bool)
        out.loc[out.index[-1], "fell"] = True
    return out


def test_claims_table_on_changed_results_is_the_straightforward_one(monkeypatch):
    """On the committed Fig. 2/Fig. 3 results, then on those results changed (in the same
    folders), the claims table is the one of a straightforward evaluation of each: a
    memo that served the earlier tables' masks or values would fail here."""
    results = REPO / "results"
    claims = load_claims(REPO / "experiments" / "claims.yaml")
    claims = claims.model_copy(
        update={"claims": [c for c in claims.claims if c.source.kind == "metrics"]}
    )
    specs = [
        s for s in discover_specs(REPO / "experiments")
        if s.kind == "simulation" and (results / s.stem / "metrics.csv").is_file()
    ]  # fmt: skip
    if not specs:
        pytest.skip("no committed results")
    base = {
        results / s.stem / "metrics.csv": ResultFiles().read(results / s.stem / "metrics.csv")
        for s in specs
    }
    rng = np.random.default_rng(7)
    changed = {path: _changed(frame, rng) for path, frame in base.items()}
    root = Path("/nonexistent/results")  # the frames are held in memory
    held = {
        name: {root / p.parent.name / "metrics.csv": f for p, f in frames.items()}
        for name, frames in (("base", base), ("changed", changed))
    }
    fast = {name: to_csv_text(evaluate(claims, specs, root, ResultFiles(h)))
            for name, h in held.items()}  # fmt: skip
    assert fast["base"] != fast["changed"]  # the change moves the table
    with monkeypatch.context() as m:
        _straightforward(m)
        plain = {name: to_csv_text(evaluate(claims, specs, root, ResultFiles(h)))
                 for name, h in held.items()}  # fmt: skip
    assert fast == plain


def test_the_bar_advances_when_each_perturbation_is_done(tmp_path, monkeypatch):
    """advance(1) follows each perturbation's table, not precedes it."""
    from rwp.claims import robustness
    from rwp.claims.robustness import RobustnessConfig, perturbed_verdicts

    exp = tmp_path / "experiments"
    exp.mkdir()
    shutil.copy(REPO / "experiments" / "claims.yaml", exp / "claims.yaml")
    events: list[str] = []
    monkeypatch.setattr(
        robustness, "_perturbed_table", lambda p, *a: events.append(f"done {p.name}")
    )

    class Bar:
        def __init__(self, total: int, label: str) -> None:
            events.append(f"bar {total}")

        def __enter__(self):
            return lambda n=1: events.append(f"advance {n}")

        def __exit__(self, *exc: object) -> None:
            events.append("closed")

    cfg = RobustnessConfig.model_validate(
        {"perturbations": [
            {"name": "a", "kind": "n_scale", "factor": 2.0, "description": "N doubled"},
            {"name": "b", "kind": "band_scale", "factor": 0.5, "description": "band halved"},
        ]}
    )  # fmt: skip
    out = perturbed_verdicts(cfg, exp, tmp_path / "results", Bar)
    assert out.empty
    assert events == ["bar 2", "done a", "advance 1", "done b", "advance 1", "closed"]
