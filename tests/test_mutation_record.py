"""The mutation record of the judging code (``tools/mutate.py``, ``tools/mutation/``).

Two kinds of check. The driver's own rules, on small sources whose mutants are known: each
mutant changes one site, the judgement key survives an edit elsewhere, and the copy's
code digest is marked so that freshness tests are deselected instead of killing every
mutant. And the committed record itself: every module the driver names has a record made
on its present source (an edit of a judged module without a new run fails here, with the
command that renews it), the counts add up, every survivor counted equivalent has its
reason, and at least 90 % of the non-equivalent mutants are killed in each module.
"""

from __future__ import annotations

import ast
import importlib.util
import sys
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[1]
GOAL = 0.90


def _driver():
    spec = importlib.util.spec_from_file_location("rwp_mutate_driver", REPO / "tools" / "mutate.py")
    module = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = module
    spec.loader.exec_module(module)
    return module


mutate = _driver()

SOURCE = '''"""Doc."""
LIMIT = 3


def f(x: int, flags: int) -> int:
    """Doc."""
    if x < LIMIT and not flags:
        return max(x, 0) + 1
    return flags | 4
'''


def test_each_mutant_changes_exactly_one_site():
    found = mutate.mutants(SOURCE)
    described = [(m.line, m.what) for m in found]
    # the docstrings and annotations are left alone; every other site is listed once
    assert (2, "3 -> 4") in described
    assert (7, "Lt -> LtE") in described
    assert (7, "And -> Or") in described
    assert (7, "drop Not") in described
    assert (7, "condition never holds") in described
    assert (8, "max -> min") in described
    assert (8, "Add -> Sub") in described
    assert (9, "drop | 4") in described
    assert not any(line in (1, 6) for line, _ in described)
    original = ast.dump(ast.parse(SOURCE))
    for m in found:
        changed = mutate.mutated_source(SOURCE, m.index)
        assert ast.dump(ast.parse(changed)) != original, m
        # the unchanged lines stay as they were: one site, one change
        diff = [
            (a, b) for a, b in zip(ast.unparse(ast.parse(SOURCE)).splitlines(),
                                   changed.splitlines(), strict=True) if a != b
        ]
        assert len(diff) == 1, (m, diff)


def test_a_dropped_flag_and_a_never_condition_do_what_they_say():
    found = {m.what: m for m in mutate.mutants(SOURCE)}
    dropped = mutate.mutated_source(SOURCE, found["drop | 4"].index)
    assert "return flags\n" in dropped
    never = mutate.mutated_source(SOURCE, found["condition never holds"].index)
    namespace: dict = {}
    exec(compile(never, "<mutant>", "exec"), namespace)  # noqa: S102 - the test's own source
    assert namespace["f"](0, 0) == 4  # the branch is skipped


def test_a_judgement_key_survives_an_edit_above_its_line():
    line = "if exc.missing and missing_ok:"
    key = mutate.equivalence_key("And -> Or", "        " + line + "  ")
    assert key == "And -> Or @ " + line
    shifted = "\n\n" + SOURCE
    before = {(m.what, SOURCE.splitlines()[m.line - 1].strip()) for m in mutate.mutants(SOURCE)}
    after = {
        (m.what, shifted.splitlines()[m.line - 1].strip()) for m in mutate.mutants(shifted)
    }
    assert before == after


def test_two_same_mutations_on_one_line_are_judged_apart():
    source = "def g(a, b):\n    return a if b != 0 else (1 if b != 0 else 0)\n"
    zeros = [m for m in mutate.mutants(source) if m.what == "0 -> 1"]
    assert [m.occurrence for m in zeros] == [1, 2, 3]
    text = source.splitlines()[1]
    keys = {m.key(text) for m in zeros}
    assert len(keys) == 3 and mutate.equivalence_key("0 -> 1", text) in keys


def test_the_copy_under_mutation_has_its_own_code_digest(tmp_path, monkeypatch):
    from rwp.runs.provenance import code_hash

    monkeypatch.setattr(mutate, "COPIED", ("rwp",))
    mutate._prepare(tmp_path / "copy")
    assert code_hash(tmp_path / "copy" / "rwp") != code_hash(REPO / "rwp")


# ------------------------------------------------------------------- the committed record


RECORD = mutate.load_record()


def test_every_module_the_driver_names_has_a_record():
    missing = sorted(set(mutate.MODULES) - set(RECORD))
    assert not missing, f"no mutation record for {missing}: run make mutate"


@pytest.mark.parametrize("module", sorted(mutate.MODULES))
def test_the_record_is_current_consistent_and_meets_the_goal(module):
    r = RECORD.get(module)
    if r is None:
        pytest.fail(f"no mutation record for {module}")
    renew = f'make mutate MUTATE_ARGS="{module}"'
    assert mutate.is_current(module, r), f"{module} changed since its mutation run: {renew}"
    assert r["killed"] + r["survived"] == r["mutants"]
    assert r["mutants"] <= r["sites"]
    assert len(r["survivors"]) == r["survived"]
    judged = mutate.load_equivalent(module)
    for s in r["survivors"]:
        reason = judged.get(
            mutate.equivalence_key(s["what"], s["source"], s.get("occurrence", 1)), ""
        )
        assert s["equivalent"] == reason, (module, s)
    equivalent = sum(bool(s["equivalent"]) for s in r["survivors"])
    assert equivalent == r["equivalent"]
    score = r["killed"] / (r["mutants"] - equivalent)
    assert round(score, 4) == r["score_non_equivalent"]
    assert score >= GOAL, f"{module}: {score:.0%} of the non-equivalent mutants killed"


def test_the_markdown_record_is_written_from_the_records():
    text = (REPO / "tools" / "MUTATION.md").read_text(encoding="utf-8")
    assert text == mutate.report(RECORD)
