"""Mutation run of the judging code: each small slip a developer could make, one at a time,
and whether the module's own tests catch it.

Usage::

    python tools/mutate.py                       # every module of MODULES
    python tools/mutate.py rwp/claims/marks.py   # one module (its key in MODULES)
    python tools/mutate.py --list rwp/claims/marks.py   # the mutants, not run

Why a small driver of its own, not mutmut: mutmut's current releases rewrite the whole
package into a ``mutants/`` folder with trampolines and need their own pytest set-up, and
its dependencies are not in ``requirements.lock`` (installing it there would break the
locked, hashed install). This driver needs only the standard library and the project's
pytest. It

* parses the module (:mod:`ast`) and lists its mutation sites: a comparison turned
  (``<`` / ``<=``, ``==`` / ``!=``, ``in`` / ``not in``, ``is`` / ``is not``), an arithmetic
  operator swapped (``+`` / ``-``, ``*`` / ``/``), an operand of ``|`` dropped (a flag such
  as ``O_NOFOLLOW`` left out), ``and`` / ``or``, a ``not`` or a unary minus dropped, a number
  moved (``n`` -> ``n + 1``, ``0.0`` -> ``1.0``, ``x`` -> ``2x``), ``True`` / ``False``,
  ``min`` / ``max`` and ``any`` / ``all`` (names and methods), ``+=`` / ``-=``, the
  condition of an ``if`` (or ``x if c else y``) that never holds (a check left out). Docstrings,
  annotations, f-strings (message text) and ``__all__`` are left alone;
* copies the tree once to a scratch folder, writes one mutant at a time over the module's
  copy (``ast.unparse`` of the changed tree; its cached bytecode removed each time, so no
  stale ``.pyc`` can hide a mutant), and runs that module's tests (:data:`MODULES`) in a
  process forked from one that has already imported the heavy libraries (numpy, pandas, pydantic,
  hypothesis, pytest: about 2 s saved per mutant), stopping at the first failure, under a
  time limit (a mutant that hangs is killed: counted as caught);
* deselects the tests that already fail on the unmutated copy (e.g. the freshness check of
  the committed results after a code change) and says so;
* writes the record (:data:`RECORDS`, a file per module, with the SHA-256 of the module it
  was made on): mutants killed and survived, each survivor with its line, and the judgement
  of those judged equivalent in the module's ``.equivalent.json`` (a mutant that cannot
  change any result, with a one-line reason); the score is killed over non-equivalent
  mutants;
* records each mutant's outcome as it goes, so a stopped run resumes where it stopped.

Keep it modest on a shared machine: one module at a time, one mutant at a time.
"""

from __future__ import annotations

import argparse
import ast
import copy
import hashlib
import json
import os
import shutil
import signal
import sys
import time
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[1]
SCRATCH = Path(os.environ.get("RWP_MUTATE_SCRATCH", "/tmp/rwp-mutate"))
#: One record per module, ``<slug>.json``, and its judgements of equivalent mutants,
#: ``<slug>.equivalent.json`` (``{"<what> @ <source line>": "<reason>"}``: keyed by the
#: line's text, not its number, so a judgement survives an edit elsewhere in the module).
RECORDS = REPO / "tools" / "mutation"
#: The record for people (written from :data:`RECORDS` after each module).
REPORT = REPO / "tools" / "MUTATION.md"
#: Seconds a mutant's tests may take, over the unmutated run's time (then: killed, caught).
TIMEOUT_FACTOR, TIMEOUT_MIN = 3.0, 30.0

#: The modules mutated and the tests that judge each (pytest paths or node ids). One list:
#: edit it to point a module's mutants at other tests.
MODULES: dict[str, list[str]] = {
    "rwp/claims/gate.py": ["tests/test_judge_gate_units.py"],
    "rwp/claims/evaluate.py": ["tests/test_judge_evaluate.py"],
    "rwp/claims/robustness.py": ["tests/test_judge_robustness_units.py"],
    "rwp/claims/reduce.py": [
        "tests/test_judge_reduce.py", "tests/test_claims_reduce.py", "tests/test_claims_mutants.py",
        "tests/test_judge_rules.py",
    ],
    "rwp/claims/marks.py": [
        "tests/test_judge_marks.py", "tests/test_claims_robustness.py::test_robustness_columns",
    ],
    "rwp/claims/tolerances.py": [
        "tests/test_claims_mutants.py", "tests/test_golden_claims.py", "tests/test_judge_gate.py",
    ],
    "rwp/metrics.py": ["tests/test_metrics_rules.py", "tests/test_metrics.py"],
    "rwp/analyses/search.py": [
        "tests/test_search_stages.py", "tests/test_search_stages_extra.py",
        "tests/test_search_stages_identify.py", "tests/test_search_rules.py",
    ],
    "rwp/analyses/identifiability.py": [
        "tests/test_identifiability_rules.py", "tests/test_identifiability_stages.py",
        "tests/test_identifiability_figure.py",
    ],
    "rwp/folder.py": [
        "tests/test_folder_contract.py", "tests/test_folder_rules.py",
        "tests/test_folder_cache_limit.py",
    ],
}  # fmt: skip

#: What the scratch copy needs: the package, the tests, the specs and the committed results.
COPIED = ("rwp", "tests", "experiments", "results", "pyproject.toml", "matplotlibrc")
#: Imported once in the parent, so each forked mutant run starts with them loaded.
PRELOADED = (
    "numpy", "pandas", "scipy", "scipy.integrate", "scipy.optimize", "pydantic", "yaml",
    "hypothesis", "pytest", "matplotlib", "numba",
)  # fmt: skip

#: pytest plugins the judged tests do not use, kept out of each mutant's run: nbmake alone
#: imports jsonschema at start, about 2.7 s of CPU per mutant (a pytest start of 3.8 s
#: becomes 1.1 s).
PLUGINS_OFF = ("-p", "no:nbmake", "-p", "no:anyio", "-p", "no:benchmark")

COMPARE_SWAPS = {
    ast.Lt: ast.LtE, ast.LtE: ast.Lt, ast.Gt: ast.GtE, ast.GtE: ast.Gt,
    ast.Eq: ast.NotEq, ast.NotEq: ast.Eq, ast.In: ast.NotIn, ast.NotIn: ast.In,
    ast.Is: ast.IsNot, ast.IsNot: ast.Is,
}  # fmt: skip
BINOP_SWAPS = {ast.Add: ast.Sub, ast.Sub: ast.Add, ast.Mult: ast.Div, ast.Div: ast.Mult}
NAME_SWAPS = {"min": "max", "max": "min", "any": "all", "all": "any"}


def slug(module: str) -> str:
    """``rwp/claims/gate.py`` -> ``rwp_claims_gate``: the stem of the module's record files."""
    return module.removesuffix(".py").replace("/", "_")


def digest(paths: list[Path]) -> str:
    """SHA-256 over the files' names and bytes (a folder: every ``.py`` file under it)."""
    h = hashlib.sha256()
    for path in paths:
        files = sorted(path.rglob("*.py")) if path.is_dir() else [path]
        for f in files:
            h.update(str(f.relative_to(REPO)).encode() + b"\0" + f.read_bytes() + b"\0")
    return h.hexdigest()


def test_files(tests: list[str]) -> list[Path]:
    """The files a module's tests read code from: their modules, the helpers and conftest."""
    named = {REPO / t.split("::")[0] for t in tests}
    helpers = {p for p in (REPO / "tests").glob("*.py") if not p.name.startswith("test_")}
    return sorted(named | helpers)


def load_equivalent(module: str) -> dict[str, str]:
    path = RECORDS / f"{slug(module)}.equivalent.json"
    return json.loads(path.read_text(encoding="utf-8")) if path.is_file() else {}


def load_record() -> dict:
    """Every module's record, by module."""
    out = {}
    for path in sorted(RECORDS.glob("*.json")):
        if not path.name.endswith(".equivalent.json"):
            r = json.loads(path.read_text(encoding="utf-8"))
            out[r["module"]] = r
    return out


def write_record(module: str, result: dict) -> None:
    RECORDS.mkdir(exist_ok=True)
    path = RECORDS / f"{slug(module)}.json"
    path.write_text(json.dumps(result, indent=1, sort_keys=True) + "\n", encoding="utf-8")


@dataclass(frozen=True)
class Mutant:
    """One change: the ``index``-th site of the module, at ``line``, described."""

    index: int
    line: int
    what: str
    #: The same mutation on the same line text a second time (``0 -> 1`` of two zeros
    #: on one line): 2, 3, ... in the order of the sites; 1 for the first.
    occurrence: int = 1

    def key(self, line_text: str) -> str:
        """The judgement key: the mutation, the stripped text of its line, its occurrence."""
        return equivalence_key(self.what, line_text, self.occurrence)


def equivalence_key(what: str, line_text: str, occurrence: int = 1) -> str:
    """``"<what> @ <line text>"``, with `` [n]`` for the n-th same mutation on that text."""
    key = f"{what} @ {line_text.strip()}"
    return key if occurrence == 1 else f"{key} [{occurrence}]"


def _skipped_nodes(tree: ast.AST) -> set[int]:
    """ids of the nodes not mutated: docstrings, annotations, f-strings, ``__all__``."""
    skip: set[int] = set()

    def mark(node: ast.AST | None) -> None:
        if node is not None:
            skip.update(id(n) for n in ast.walk(node))

    for node in ast.walk(tree):
        if isinstance(node, ast.Module | ast.FunctionDef | ast.AsyncFunctionDef | ast.ClassDef):
            body = node.body
            if body and isinstance(body[0], ast.Expr) and isinstance(body[0].value, ast.Constant):
                mark(body[0])
        if isinstance(node, ast.FunctionDef | ast.AsyncFunctionDef):
            mark(node.returns)
            for arg in [*node.args.args, *node.args.kwonlyargs, *node.args.posonlyargs]:
                mark(arg.annotation)
            for arg in (node.args.vararg, node.args.kwarg):
                if arg is not None:
                    mark(arg.annotation)
        if isinstance(node, ast.AnnAssign):
            mark(node.annotation)
        if isinstance(node, ast.JoinedStr):
            mark(node)
        if isinstance(node, ast.Assign) and any(
            isinstance(t, ast.Name) and t.id == "__all__" for t in node.targets
        ):
            mark(node)
    return skip


def _sites(tree: ast.AST) -> list[tuple[ast.AST, str, object]]:
    """Every mutation site: ``(node, description, how)`` in a stable order."""
    skip = _skipped_nodes(tree)
    out: list[tuple[ast.AST, str, object]] = []
    for node in ast.walk(tree):
        if id(node) in skip:
            continue
        if isinstance(node, ast.Compare):
            for i, op in enumerate(node.ops):
                new = COMPARE_SWAPS.get(type(op))
                if new is not None:
                    out.append((node, f"{type(op).__name__} -> {new.__name__}", ("cmp", i, new)))
        elif isinstance(node, ast.BinOp):
            new = BINOP_SWAPS.get(type(node.op))
            if new is not None:
                out.append((node, f"{type(node.op).__name__} -> {new.__name__}", ("bin", new)))
            elif isinstance(node.op, ast.BitOr) and not _is_type_union(node):
                out.append((node, f"drop | {ast.unparse(node.right)}", ("drop_right",)))
        elif isinstance(node, ast.BoolOp):
            new = ast.Or if isinstance(node.op, ast.And) else ast.And
            out.append((node, f"{type(node.op).__name__} -> {new.__name__}", ("bool", new)))
        elif isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.Not | ast.USub):
            out.append((node, f"drop {type(node.op).__name__}", ("unary",)))
        elif isinstance(node, ast.If | ast.IfExp):
            out.append((node, "condition never holds", ("never",)))
        elif isinstance(node, ast.AugAssign) and type(node.op) in (ast.Add, ast.Sub):
            new = BINOP_SWAPS[type(node.op)]
            out.append((node, f"{type(node.op).__name__}= -> {new.__name__}=", ("aug", new)))
        elif isinstance(node, ast.Constant):
            v = node.value
            if isinstance(v, bool):
                out.append((node, f"{v} -> {not v}", ("const", not v)))
            elif isinstance(v, int):
                out.append((node, f"{v} -> {v + 1}", ("const", v + 1)))
            elif isinstance(v, float):
                new_v = 1.0 if v == 0 else 2 * v
                out.append((node, f"{v!r} -> {new_v!r}", ("const", new_v)))
        elif isinstance(node, ast.Name) and node.id in NAME_SWAPS:
            out.append((node, f"{node.id} -> {NAME_SWAPS[node.id]}", ("name", NAME_SWAPS[node.id])))
        elif isinstance(node, ast.Attribute) and node.attr in NAME_SWAPS:
            new_a = NAME_SWAPS[node.attr]
            out.append((node, f".{node.attr} -> .{new_a}", ("attr", new_a)))
    return out


def _is_type_union(node: ast.BinOp) -> bool:
    """``int | None``, ``bool | np.bool_``: a type union (in isinstance), not flags."""
    names = {"None", "bool", "int", "float", "str", "Path", "np", "dict", "list", "tuple"}
    for side in (node.left, node.right):
        text = ast.unparse(side)
        if text.split(".")[0].split("[")[0] in names or text.startswith("np.bool"):
            return True
    return False


def mutants(source: str) -> list[Mutant]:
    tree = ast.parse(source)
    lines = source.splitlines()
    seen: dict[tuple[str, str], int] = {}
    out = []
    for i, (node, what, _) in enumerate(_sites(tree)):
        line = getattr(node, "lineno", 0)
        text = lines[line - 1].strip() if 0 < line <= len(lines) else ""
        seen[(what, text)] = seen.get((what, text), 0) + 1
        out.append(Mutant(i, line, what, seen[(what, text)]))
    return out


def mutated_source(source: str, index: int) -> str:
    """The module's source with its ``index``-th site changed (``ast.unparse``)."""
    tree = ast.parse(source)
    node, _, how = _sites(tree)[index]
    kind = how[0]  # type: ignore[index]
    if kind == "cmp":
        _, i, new = how  # type: ignore[misc]
        node.ops[i] = new()  # type: ignore[attr-defined]
    elif kind in ("bin", "bool", "aug"):
        node.op = how[1]()  # type: ignore[attr-defined,index]
    elif kind == "drop_right":
        _replace(tree, node, copy.deepcopy(node.left))  # type: ignore[attr-defined]
    elif kind == "unary":
        _replace(tree, node, copy.deepcopy(node.operand))  # type: ignore[attr-defined]
    elif kind == "never":
        node.test = ast.Constant(False)  # type: ignore[attr-defined]
    elif kind == "const":
        node.value = how[1]  # type: ignore[attr-defined,index]
    elif kind == "name":
        node.id = how[1]  # type: ignore[attr-defined,index]
    elif kind == "attr":
        node.attr = how[1]  # type: ignore[attr-defined,index]
    return ast.unparse(ast.fix_missing_locations(tree)) + "\n"


def _replace(tree: ast.AST, old: ast.AST, new: ast.AST) -> None:
    for parent in ast.walk(tree):
        for field, value in ast.iter_fields(parent):
            if value is old:
                setattr(parent, field, new)
                return
            if isinstance(value, list):
                for i, item in enumerate(value):
                    if item is old:
                        value[i] = new
                        return
    raise ValueError("node not found")


# ----------------------------------------------------------------------------- running


#: Written into the copy's package so that its code digest differs from the committed
#: results' before any mutant: the tests that judge freshness (the results were made by this
#: code) then fail on the unmutated copy and are deselected. Without it they pass unmutated
#: and fail for every mutant, whatever it changes: a kill that tells nothing.
DIGEST_MARK = ("rwp/_mutation_copy.py", '"""A copy of the package under mutation."""\n')


def _prepare(scratch: Path) -> None:
    if scratch.exists():
        shutil.rmtree(scratch)
    scratch.mkdir(parents=True)
    for name in COPIED:
        src = REPO / name
        if src.is_dir():
            ignore = shutil.ignore_patterns("__pycache__", ".cache", "*.pyc")
            shutil.copytree(src, scratch / name, symlinks=True, ignore=ignore)
        elif src.exists():
            shutil.copy2(src, scratch / name)
    mark, text = DIGEST_MARK
    (scratch / mark).write_text(text, encoding="utf-8")


def _enter_copy(scratch: Path) -> None:
    """In a forked child: the copy as the working folder and first on the path, output
    silenced."""
    os.chdir(scratch)
    sys.path.insert(0, str(scratch))
    os.environ["PYTHONPATH"] = str(scratch)
    devnull = os.open(os.devnull, os.O_WRONLY)
    os.dup2(devnull, 1)
    os.dup2(devnull, 2)


def _run_tests(
    scratch: Path, tests: list[str], extra: list[str], limit: float
) -> tuple[int, float]:
    """Exit status of pytest on ``tests`` in a forked child (-1: killed at ``limit`` s)."""
    start = time.monotonic()
    pid = os.fork()
    if pid == 0:  # the child: the copy first on the path, then pytest, then out
        try:
            _enter_copy(scratch)
            import pytest

            code = pytest.main([
                "-x", "-q", "-p", "no:cacheprovider", *PLUGINS_OFF, "-m", "not slow",
                *extra, *tests,
            ])  # fmt: skip
            os._exit(int(code))
        except BaseException:
            os._exit(99)
    while True:
        done, status = os.waitpid(pid, os.WNOHANG)
        if done:
            return os.waitstatus_to_exitcode(status), time.monotonic() - start
        if time.monotonic() - start > limit:
            os.kill(pid, signal.SIGKILL)
            os.waitpid(pid, 0)
            return -1, time.monotonic() - start
        time.sleep(0.05)


def _forget_bytecode(module: Path) -> None:
    """Remove the module's cached bytecode: a mutant of the same size written in the same
    second as the one before would otherwise be served from a stale ``.pyc``."""
    for pyc in (module.parent / "__pycache__").glob(f"{module.stem}.*.pyc"):
        pyc.unlink()


def _baseline_failures(scratch: Path, tests: list[str]) -> list[str]:
    """Node ids of the tests that fail on the unmutated copy (deselected for the mutants)."""
    report = scratch / "baseline.txt"
    pid = os.fork()
    if pid == 0:
        try:
            _enter_copy(scratch)
            import pytest

            class Failed:
                def __init__(self) -> None:
                    self.ids: list[str] = []

                def pytest_runtest_logreport(self, report):  # noqa: ANN001
                    if report.failed:
                        self.ids.append(report.nodeid)

            plugin = Failed()
            pytest.main(["-q", "-p", "no:cacheprovider", *PLUGINS_OFF, "-m", "not slow",
                         *tests], plugins=[plugin])
            report.write_text("\n".join(dict.fromkeys(plugin.ids)))
            os._exit(0)
        except BaseException:
            os._exit(99)
    os.waitpid(pid, 0)
    return [line for line in report.read_text().splitlines() if line] if report.exists() else []


def run_module(
    module: str, record: dict, every: int = 1, verbose: bool = True, survivors: bool = False
) -> dict:
    """Run the mutants of one module (``every``: only each ``every``-th site, a sample;
    ``survivors``: only the survivors of the record's last run, after new tests).

    Each mutant's outcome is appended to a progress file in the scratch folder, keyed by the
    digest of the module and of its tests: a run stopped half-way resumes where it stopped,
    and an edit of the module or its tests starts it afresh.
    """
    tests = MODULES[module]
    scratch = SCRATCH / slug(module)
    source = (REPO / module).read_text(encoding="utf-8")
    source_digest = digest([REPO / module])
    tests_digest = digest(test_files(tests))
    progress_path = SCRATCH / f"{slug(module)}.{source_digest[:12]}.{tests_digest[:12]}.jsonl"
    done: dict[str, dict] = {}
    if progress_path.is_file():
        for line in progress_path.read_text(encoding="utf-8").splitlines():
            entry = json.loads(line)
            done[f"{entry['index']}"] = entry
    _prepare(scratch)
    os.environ.setdefault("NUMBA_CACHE_DIR", str(SCRATCH / "numba-cache"))
    target = scratch / module
    failing = _baseline_failures(scratch, tests)
    extra = [f"--deselect={node}" for node in failing]
    code, base_time = _run_tests(scratch, tests, extra, limit=3600)
    if code != 0:
        raise SystemExit(f"{module}: its tests fail unmutated (exit {code}); fix them first")
    limit = max(TIMEOUT_MIN, TIMEOUT_FACTOR * base_time)
    equivalent = load_equivalent(module)
    killed, survived = [], []
    previous = record.get(module) if survivors else None
    lines = source.splitlines()
    sites = mutants(source)
    if previous is not None:
        wanted = {(s["what"], s["source"], s.get("occurrence", 1)) for s in previous["survivors"]}
        found = [
            m for m in sites if (m.what, lines[m.line - 1].strip()[:120], m.occurrence) in wanted
        ]
    else:
        found = [m for m in sites if m.index % every == 0]
    with progress_path.open("a", encoding="utf-8") as progress:
        for m in found:
            cached = done.get(f"{m.index}")
            if cached is not None and cached["what"] == m.what:
                code = cached["code"]
            else:
                target.write_text(mutated_source(source, m.index), encoding="utf-8")
                _forget_bytecode(target)
                code, _ = _run_tests(scratch, tests, extra, limit)
                progress.write(json.dumps({"index": m.index, "what": m.what, "code": code}) + "\n")
                progress.flush()
            text = lines[m.line - 1].strip()
            entry = {"line": m.line, "what": m.what, "source": text[:120]}
            if m.occurrence > 1:
                entry["occurrence"] = m.occurrence
            if code == 0:
                entry["equivalent"] = equivalent.get(m.key(text), "")
                survived.append(entry)
            else:
                entry["caught_by"] = "timeout" if code == -1 else f"exit {code}"
                killed.append(entry)
            if verbose:
                state = "survived" if code == 0 else "killed"
                print(f"{module}:{m.line}: {m.what}: {state}", flush=True)
    target.write_text(source, encoding="utf-8")
    _forget_bytecode(target)
    if previous is not None:  # the mutants killed before stay killed
        total = previous["mutants"]
        n_killed = previous["killed"] + len(killed)
        every_text = previous.get("sample", "every mutant")
    else:
        total, n_killed = len(found), len(killed)
        every_text = "every mutant" if every == 1 else f"one mutant in {every} (a sample)"
    n_equiv = sum(bool(s["equivalent"]) for s in survived)
    meaningful = total - n_equiv
    result = {
        "module": module,
        "source_sha256": source_digest,
        "tests_sha256": tests_digest,
        "tests": tests,
        "deselected_failing_unmutated": failing,
        "mutants": total,
        "sites": len(sites),
        "killed": n_killed,
        "survived": len(survived),
        "equivalent": n_equiv,
        "score_non_equivalent": round(n_killed / meaningful, 4) if meaningful else 1.0,
        "survivors": survived,
        "seconds_unmutated": round(base_time, 1),
        "sample": every_text,
    }
    record[module] = result
    return result


def is_current(module: str, r: dict) -> bool:
    """The record was made on the module's present source."""
    return r.get("source_sha256") == digest([REPO / module])


def report(record: dict) -> str:
    """The record as Markdown: a table per module, then each survivor and its judgement."""
    out = [
        "# Mutation record of the judging code",
        "",
        "Written by `make mutate` (`tools/mutate.py`) from `tools/mutation/*.json`; the",
        "judgements of equivalent mutants are in `tools/mutation/*.equivalent.json`. Score:",
        "killed over the mutants not judged equivalent. *Current*: the record was made on the",
        "module's present source (its SHA-256 matches).",
        "",
        "| module | mutants run | of sites | killed | survived | judged equivalent | score "
        "| sample | current |",
        "|---|---|---|---|---|---|---|---|---|",
    ]
    for module, r in sorted(record.items()):
        out.append(
            f"| `{module}` | {r['mutants']} | {r.get('sites', '')} | {r['killed']} | "
            f"{r['survived']} | {r['equivalent']} | {100 * r['score_non_equivalent']:.0f} % | "
            f"{r.get('sample', 'every mutant')} | {'yes' if is_current(module, r) else 'no'} |"
        )
    for module, r in sorted(record.items()):
        out += ["", f"## `{module}`", "", f"Tests: {', '.join(r['tests'])}."]
        if r["deselected_failing_unmutated"]:
            out.append(
                "Deselected (failing before any mutation): "
                + ", ".join(f"`{n}`" for n in r["deselected_failing_unmutated"]) + "."
            )
        if not r["survivors"]:
            out += ["", "No survivor."]
            continue
        out += ["", "| line | mutant | source | judgement |", "|---|---|---|---|"]
        for s in r["survivors"]:
            judged = s["equivalent"] or "**not equivalent: not caught**"
            source = s["source"].replace("|", "\\|")
            out.append(f"| {s['line']} | {s['what']} | `{source}` | {judged} |")
    return "\n".join(out) + "\n"


def rejudge(record: dict) -> None:
    """Apply the equivalence judgements to the survivors of the record again."""
    for module, r in record.items():
        equivalent = load_equivalent(module)
        for s in r["survivors"]:
            key = equivalence_key(s["what"], s["source"], s.get("occurrence", 1))
            s["equivalent"] = equivalent.get(key, "")
        r["equivalent"] = sum(bool(s["equivalent"]) for s in r["survivors"])
        meaningful = r["mutants"] - r["equivalent"]
        r["score_non_equivalent"] = round(r["killed"] / meaningful, 4) if meaningful else 1.0


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("modules", nargs="*", help="keys of MODULES (default: all)")
    parser.add_argument("--list", action="store_true", help="list the mutants, run nothing")
    parser.add_argument(
        "--survivors", action="store_true",
        help="run again only the survivors recorded for each module (after adding tests)",
    )
    parser.add_argument(
        "--rejudge", action="store_true",
        help="apply the equivalence judgements to the record again and rewrite it, run nothing",
    )
    parser.add_argument(
        "--every", type=int, default=1, metavar="K", help="run only each K-th mutant (a sample)"
    )
    args = parser.parse_args(argv)
    chosen = args.modules or list(MODULES)
    unknown = [m for m in chosen if m not in MODULES]
    if unknown:
        print(f"mutate: not in MODULES: {', '.join(unknown)}", file=sys.stderr)
        return 2
    if args.rejudge:
        record = load_record()
        rejudge(record)
        for module, r in record.items():
            write_record(module, r)
        REPORT.write_text(report(record))
        return 0
    if args.list:
        for module in chosen:
            for m in mutants((REPO / module).read_text(encoding="utf-8")):
                print(f"{module}:{m.line}: {m.what}")
        return 0
    for name in PRELOADED:
        try:
            __import__(name)
        except ImportError:
            pass
    SCRATCH.mkdir(parents=True, exist_ok=True)
    record = load_record()
    for module in chosen:
        result = run_module(module, record, every=args.every, survivors=args.survivors)
        write_record(module, result)
        REPORT.write_text(report(load_record()))
        print(
            f"{module}: {result['killed']} of {result['mutants']} killed, "
            f"{result['equivalent']} judged equivalent, score "
            f"{100 * result['score_non_equivalent']:.0f} % of the non-equivalent",
            flush=True,
        )
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
