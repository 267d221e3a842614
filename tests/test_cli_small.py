"""Small things a user meets first: ``rwp --version``, ``rwp laws``, the example spec of
``experiments/README.md`` as pasted, progress lines numbered the same at start and finish."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

from rwp import __version__, cli, controllers

REPO = Path(__file__).resolve().parents[1]


def test_version_flag():
    done = subprocess.run(
        [sys.executable, "-m", "rwp", "--version"], capture_output=True, text=True, timeout=60
    )
    assert done.returncode == 0 and done.stdout.strip() == f"rwp {__version__}"


def test_laws_lists_every_law_with_parameters_units_and_equation(capsys):
    assert cli.main(["laws"]) == 0
    out = capsys.readouterr().out
    blocks = re.split(r"\n(?=\S)", out.strip())
    assert [b.split(":", 1)[0] for b in blocks] == controllers.names()
    for block in blocks:
        law = controllers.get(block.split(":", 1)[0])
        head = block.splitlines()[0]
        if law.equation:
            assert law.equation in head
        units = getattr(law, "units", {}) or {}
        for param, default in law.defaults.items():
            line = next(x for x in block.splitlines() if x.strip().startswith(f"{param} = "))
            assert f"{default:g}" in line
            if units.get(param):
                assert f"[{units[param]}]" in line
        for option, allowed in law.options.items():
            shown = f"{option}: {' | '.join(allowed)}"
            assert any(x.strip().startswith(shown) for x in block.splitlines())
    assert "Eq. (33)" in out  # eq. (33), the IOC closed form, is registered


def test_readme_example_spec_runs_as_pasted(tmp_path, capsys):
    text = (REPO / "experiments" / "README.md").read_text(encoding="utf-8")
    section = text.split("## Simulation specs", 1)[1]
    example = re.search(r"```yaml\n(.*?)```", section, flags=re.S).group(1)
    assert "controllers:" in example and "sweep:" in example  # the full example
    path = tmp_path / "example.yaml"
    path.write_text(example, encoding="utf-8")
    out = tmp_path / "out"
    assert cli.main(["run", str(path), "--out", str(out), "--jobs", "1"]) == 0
    metrics = pd.read_csv(out / "example" / "metrics.csv")
    assert len(metrics) == 2 * 10 * 9  # q21 x x1_0 x u_bound, as the example sweeps
    capsys.readouterr()


@pytest.mark.parametrize("jobs", [1, 2])
def test_progress_lines_numbered_the_same_at_start_and_finish(tmp_path, capsys, jobs):
    specs = []
    for i, n in enumerate((400, 30, 200)):
        path = tmp_path / f"e{i}.yaml"
        path.write_text(
            f'title: "e{i}"\nsetup: as_printed\nn_samples: {n}\n'
            "initial_state: {x1: 0.12, unit: rad}\ncontrollers:\n  - {label: IOC, law: ioc}\n"
        )
        specs.append(str(path))
    assert cli.main(["run", *specs, "--out", str(tmp_path / "out"), "--jobs", str(jobs)]) == 0
    err = capsys.readouterr().err
    finished = re.findall(r"\[(\d+)/3\] (\w+): ran", err)
    # completion lines are numbered as experiments finish: 1, 2, 3 in the order shown
    assert [int(k) for k, _ in finished] == [1, 2, 3]
    assert sorted(name for _, name in finished) == ["e0", "e1", "e2"]
    if jobs == 1:  # one at a time: each start line carries the number its end line has
        started = {name: int(k) for k, name in re.findall(r"\[(\d+)/3\] (\w+) \.\.\.", err)}
        assert started == {name: int(k) for k, name in finished}
    else:  # in parallel: each start says how many run, and each experiment starts once
        started = re.findall(r"started (\w+) \((\d+) running\)", err)
        assert sorted(name for name, _ in started) == ["e0", "e1", "e2"]
        assert all(1 <= int(n) <= jobs for _, n in started)
