"""The staged search of rwp.analyses.identifiability on made-up scores: which stages are
scored in which round, how far the b and a lists are extended, which stages are widened,
what each stage's record says, the fine stages, and the memo that scores each cell once.

Each stage's points come from :func:`points_of`: a score ``2 L(a, b)`` everywhere, plus 1
at the middle of the stage's x1(0) and U axes (so a stage's own best is inside its axes and
it is not widened), and a fit that is a stated function of the point.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import numpy as np
import pandas as pd
import pytest

from rwp.analyses import identifiability as ident

B_LIMIT = ident.B_LIMIT
A0, B0 = 8.0, 1.0


def config(**over: object) -> ident.IdentifiabilityConfig:
    data: dict[str, object] = {
        "b": [0.5, 2.0], "a": [4.0, 16.0], "extend": 1, "refine": False,
        "x1_0_deg": {"start": 30.0, "stop": 90.0, "step": 30.0},
        "b_times_u": {"start": 43.2, "stop": 86.4, "step": 21.6},
        "domain_x1_0_deg": {"start": 100.0, "stop": 180.0, "step": 40.0},
    }  # fmt: skip
    data.update(over)
    return ident.IdentifiabilityConfig.model_validate(data)


Level = Callable[[float, float], int]


def points_of(stage: ident.Stage, level: Level, fit: Callable[[float, float], float]):
    x1, U = stage.x1_0_deg, stage.u_bound
    fin = U[np.isfinite(U)]
    mid_x, mid_u = x1[x1.size // 2], (fin[fin.size // 2] if fin.size else math.nan)
    rows = [{"x1_0_deg": float(x), "b_times_U": stage.b * float(u), "U": float(u),
             "b": stage.b, "a": stage.a, "q21": 30e6, "f_variant": "paper",
             "scaling": "printed", "band": "relative 0.02",
             "score": 2 * level(stage.a, stage.b) + int(x == mid_x and u == mid_u),
             "fit": fit(stage.a, stage.b), "stage": stage.name}
            for x in x1 for u in U]  # fmt: skip
    return pd.DataFrame(rows)


class Recorder:
    """A :data:`ScoreStages` that keeps each batch it is given."""

    def __init__(self, level: Level, fit: Callable[[float, float], float]) -> None:
        self.level, self.fit = level, fit
        self.calls: list[list[ident.Stage]] = []

    def __call__(self, batch: list[ident.Stage]) -> list[pd.DataFrame]:
        self.calls.append(list(batch))
        return [points_of(st, self.level, self.fit) for st in batch]

    def names(self) -> list[list[str]]:
        return [[st.name for st in batch] for batch in self.calls]


def run(cfg: ident.IdentifiabilityConfig, level: Level,
        fit: Callable[[float, float], float] = lambda a, b: 0.0):  # fmt: skip
    scorer = Recorder(level, fit)
    cfg_axes = ident.ab_stage(cfg, A0, A0, B0)
    main = points_of(ident.Stage("main", A0, B0, cfg_axes.x1_0_deg, cfg_axes.u_bound),
                     level, fit)  # fmt: skip
    frames, records = ident.run_stages(cfg, A0, B0, main, scorer)
    return frames, records, scorer


def values(frames: list[pd.DataFrame], p: str) -> list[float]:
    return sorted({float(v) for f in frames for v in f[p]})


def names(pairs) -> list[str]:
    return [f"a={a:g} b={b:g}" for a, b in pairs]


# A path of (a, b) cells, each scored only in the round after the one before it is found:
# the best point moves along it one round at a time, away from the lists' ends.
PATH = [(8.0, 1.0), (8.0, 2.0), (16.0, 2.0), (16.0, 4.0), (32.0, 4.0), (32.0, 8.0),
        (4.0, 8.0), (4.0, 16.0)]  # fmt: skip


def staircase(a: float, b: float) -> int:
    return PATH.index((a, b)) + 1 if (a, b) in PATH else 0


STAIR = {"a": [2.0, 4.0, 16.0, 32.0, 64.0], "b": [0.25, 0.5, 2.0, 4.0, 8.0, 16.0]}
ROUNDS = [
    ["domain", *names((8.0, b) for b in (0.25, 0.5, 2, 4, 8, 16, B_LIMIT)),
     *names((a, 1.0) for a in (2, 4, 16, 32, 64))],
    names((a, 2.0) for a in (2, 4, 16, 32, 64)),
    names((16.0, b) for b in (0.25, 0.5, 4, 8, 16, B_LIMIT)),
    names((a, 4.0) for a in (2, 4, 32, 64)),
    names((32.0, b) for b in (0.25, 0.5, 8, 16, B_LIMIT)),
    names((a, 8.0) for a in (2, 4, 64)),
]  # fmt: skip


@pytest.mark.parametrize(("extend", "n_rounds"), [(0, 2), (1, 6)])
def test_the_rounds_follow_the_best_point_up_to_their_cap(extend, n_rounds):
    """At most 4 extend + 2 rounds; each scores, in one batch, the b list at the best
    point's a and the a list at its b (the stages not scored yet)."""
    cfg = config(extend=extend, **STAIR)
    frames, records, scorer = run(cfg, staircase)
    assert scorer.names() == ROUNDS[:n_rounds]
    assert [r["stage"] for r in records] == [n for batch in ROUNDS[:n_rounds] for n in batch]
    best = ident.tie_points(frames).iloc[0]
    assert (best["a"], best["b"]) == PATH[n_rounds]
    assert frames[0]["stage"].iloc[0] == "main" and len(frames) == 1 + len(records)


def everywhere(a: float, b: float) -> int:
    return 1


def test_the_lists_extend_while_their_ends_tie_and_b_not_beyond_its_limit():
    """Every point ties: b is halved extend times (never doubled past B_LIMIT), a halved and
    doubled extend times; no round is scored with nothing new, and a round's stages come
    in ascending a (at one b) and ascending b (at one a)."""
    frames, records, scorer = run(config(extend=2), everywhere, lambda a, b: b + a / 1000)
    assert values(frames, "b") == [0.125, 0.25, 0.5, 1.0, 2.0, B_LIMIT]
    assert values(frames, "a") == [1.0, 2.0, 4.0, 8.0, 16.0, 32.0, 64.0]
    assert all(scorer.calls)
    for batch in scorer.calls:
        stages = [st for st in batch if st.name != "domain"]
        for key, other in (("a", "b"), ("b", "a")):
            for v in {getattr(st, key) for st in stages}:
                seq = [getattr(st, other) for st in stages if getattr(st, key) == v]
                assert seq == sorted(seq), (key, v, seq)
    assert {r["stage"] for r in records} >= {"a=1 b=0.125", "a=64 b=0.125", "a=8 b=10000"}


def test_a_list_tied_only_at_its_top_is_doubled_once_per_extend():
    frames, _, _ = run(config(extend=1), lambda a, b: int(a >= 16.0))
    assert values(frames, "a") == [4.0, 8.0, 16.0, 32.0]


def test_a_list_tied_only_at_its_bottom_is_halved_once_per_extend():
    frames, _, _ = run(config(extend=1), lambda a, b: int(a <= 4.0))
    assert values(frames, "a") == [2.0, 4.0, 8.0, 16.0]
    frames, _, _ = run(config(extend=1), lambda a, b: int(b <= 0.5))
    assert values(frames, "b") == [0.25, 0.5, 1.0, 2.0, B_LIMIT]


def test_untied_ends_are_not_extended():
    frames, _, _ = run(config(extend=3), lambda a, b: int(a == 8.0 and b == 2.0))
    assert values(frames, "a") == [4.0, 8.0, 16.0]
    assert values(frames, "b") == [0.5, 1.0, 2.0, B_LIMIT]


def test_the_defaults_extend_three_times_and_refine_at_the_best_a_and_b():
    """Without extend and refine in the config: the a list tied at its bottom is halved 3
    times; then the fine stages at the best point's b and at 0.9, 1 and 1.1 times its a."""
    cfg = config()
    cfg = ident.IdentifiabilityConfig.model_validate(cfg.model_dump(exclude={"extend", "refine"}))
    frames, records, scorer = run(cfg, lambda a, b: int(a <= 4.0 and b == 1.0),
                                  lambda a, b: a / 100)  # fmt: skip
    assert values(frames[:-3], "a") == [0.5, 1.0, 2.0, 4.0, 8.0, 16.0]
    fine = [st for st in scorer.calls[-1]]
    assert [st.name for st in fine] == ["fine a=0.45 b=1", "fine a=0.5 b=1", "fine a=0.55 b=1"]
    assert [r["stage"] for r in records[-3:]] == [st.name for st in fine]
    assert fine[1].x1_0_deg.tolist() == [float(x) for x in range(30, 91)]


def test_a_stage_touching_its_axes_is_widened_once_and_the_domain_stage_never():
    """The stage at b = B_LIMIT has its best at its largest x1(0): scored again with the
    axis a quarter longer, and still touching it, recorded as open there. The domain stage
    has its best at its smallest x1(0) and U: not widened (it is the domain)."""
    cfg = config(a=[A0], b=[B0], extend=0)

    class Touching(Recorder):
        def __call__(self, batch):
            self.calls.append(list(batch))
            out = []
            for st in batch:
                f = points_of(st, lambda a, b: 0, lambda a, b: 0.0)
                if st.name == "domain":
                    f["score"] = np.where((f["x1_0_deg"] == 100.0) & (f["U"] == 43.2), 5, 2)
                elif st.b == B_LIMIT:
                    top = (f["x1_0_deg"] == st.x1_0_deg.max()) & (f["U"] == st.u_bound[1])
                    f["score"] = np.where(top, 5, 2)
                out.append(f)
            return out

    scorer = Touching(lambda a, b: 0, lambda a, b: 0.0)
    cfg_axes = ident.ab_stage(cfg, A0, A0, B0)
    main = points_of(ident.Stage("main", A0, B0, cfg_axes.x1_0_deg, cfg_axes.u_bound),
                     lambda a, b: 0, lambda a, b: 0.0)  # fmt: skip
    frames, records = ident.run_stages(cfg, A0, B0, main, scorer)
    assert scorer.names() == [["domain", "a=8 b=10000"], ["a=8 b=10000"]]
    assert scorer.calls[1][0].x1_0_deg.tolist() == [30.0, 60.0, 90.0, 120.0]
    assert records == [
        {"stage": "domain", "a": 8.0, "b": 1.0, "x1_0_deg": [100.0, 140.0],
         "u_bound": [43.2, 86.4], "n_x1_0": 2, "n_u_bound": 4, "best_score": 5,
         "open_edges": []},
        {"stage": "a=8 b=10000", "a": 8.0, "b": B_LIMIT, "x1_0_deg": [30.0, 120.0],
         "u_bound": [pytest.approx(43.2 / B_LIMIT), pytest.approx(86.4 / B_LIMIT)],
         "n_x1_0": 4, "n_u_bound": 3, "best_score": 5, "open_edges": ["x1_hi"]},
    ]  # fmt: skip
    assert len(frames) == 4  # main, domain, the stage and its widened copy


def test_a_scorer_that_loses_a_stage_is_refused():
    def short(batch):
        return [points_of(st, everywhere, lambda a, b: 0.0) for st in batch][:-1]

    cfg = config()
    axes = ident.ab_stage(cfg, A0, A0, B0)
    main = points_of(ident.Stage("main", A0, B0, axes.x1_0_deg, axes.u_bound), everywhere,
                     lambda a, b: 0.0)  # fmt: skip
    with pytest.raises(ValueError):
        ident.run_stages(cfg, A0, B0, main, short)


# ----------------------------------------------------------------------------- the memo


def cell_points(cells: list[ident.Cell], block: int) -> pd.DataFrame:
    """Points of cells as an independent scorer gives them: ``block`` rows per cell."""
    rows = [{"x1_0_deg": x, "a": a, "b": b, "U": u, "k": k,
             "score": int(x + min(u, 99.0) + k) % 5, "fit": x * min(u, 9.0) / 100 + k}
            for x, a, b, u in cells for k in range(block)]  # fmt: skip
    return pd.DataFrame(rows)


def stage(name: str, x1: list[float], u: list[float], a: float = 78.4) -> ident.Stage:
    return ident.Stage(name, a, 1.08, np.array(x1), np.array(u))


def test_the_memo_scores_each_cell_once_and_gives_each_stage_its_own_points():
    calls: list[list[ident.Cell]] = []

    def score_cells(cells):
        calls.append(list(cells))
        return cell_points(cells, 2)

    memo = ident.CellMemo(score_cells, 2)
    s1 = stage("s1", [10.0, 20.0], [5.0, math.inf])
    s2 = stage("s2", [20.0], [math.inf, 7.0])
    s3 = stage("s3", [20.0, 30.0], [7.0, 5.0])
    s4 = stage("s4", [10.0], [5.0], a=39.2)
    first = memo([s1, s2, s1])
    second = memo([s3, s4, s2])
    third = memo([s1])
    assert calls == [
        ident.stage_cells(s1) + [(20.0, 78.4, 1.08, 7.0)],
        [(30.0, 78.4, 1.08, 7.0), (30.0, 78.4, 1.08, 5.0), (10.0, 39.2, 1.08, 5.0)],
    ]  # fmt: skip
    for st, frame in [(s1, first[0]), (s2, first[1]), (s1, first[2]), (s3, second[0]),
                      (s4, second[1]), (s2, second[2]), (s1, third[0])]:  # fmt: skip
        expected = cell_points(ident.stage_cells(st), 2).assign(stage=st.name)
        pd.testing.assert_frame_equal(frame, expected)


def test_the_memo_refuses_a_scorer_that_returns_the_wrong_number_of_points():
    memo = ident.CellMemo(lambda cells: cell_points(cells, 2).iloc[:-1], 2)
    with pytest.raises(ValueError, match="^3 points scored for 2 cells$"):
        memo([stage("s", [10.0, 20.0], [5.0])])


def test_the_memo_refuses_a_first_batch_with_nothing_to_score():
    memo = ident.CellMemo(lambda cells: cell_points(cells, 2), 2)
    with pytest.raises(ValueError, match="^no stage of the batch has a point to score$"):
        memo([])
    with pytest.raises(ValueError, match="^no stage of the batch has a point to score$"):
        memo([stage("empty", [], [5.0])])
