"""The CI workflow runs the README's commands (``make test``, ``make check``) on Python 3.11
and 3.12, on push and pull request, keeps the report and the claims gate's JUnit file,
caches pip's downloads by the lock, has a time limit and cancels superseded runs; the
Makefile's install says what it does before each step and lets pip show its progress."""

from __future__ import annotations

import re
from pathlib import Path

import yaml

REPO = Path(__file__).resolve().parents[1]
WORKFLOW = REPO / ".github" / "workflows" / "ci.yml"


def load() -> dict:
    return yaml.safe_load(WORKFLOW.read_text(encoding="utf-8"))


def test_triggers_and_matrix():
    data = load()
    triggers = data.get("on", data.get(True))  # YAML 1.1 reads the key `on` as true
    assert set(triggers) >= {"push", "pull_request"}
    (job,) = data["jobs"].values()
    assert job["strategy"]["matrix"]["python-version"] == ["3.11", "3.12"]


def test_steps_are_the_readme_commands():
    readme = (REPO / "README.md").read_text(encoding="utf-8")
    documented = set(re.findall(r"^(make \w+)\s", readme, flags=re.MULTILINE))
    (job,) = load()["jobs"].values()
    commands = [s["run"] for s in job["steps"] if "run" in s]
    stripped = [c.strip() for c in commands]
    assert stripped == ["make test", "make check"]
    assert set(stripped) <= documented


def test_artifacts_are_the_report_and_the_junit_file():
    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    junit = re.search(r"^CHECK_JUNIT \?= (\S+)$", makefile, flags=re.MULTILINE).group(1)
    assert re.search(r"^check: .*\n(?:\t.*\n)*\t.*rwp check .*--junit-xml \$\(CHECK_JUNIT\)",
                     makefile, flags=re.MULTILINE)  # fmt: skip
    (job,) = load()["jobs"].values()
    uploads = [s for s in job["steps"] if str(s.get("uses", "")).startswith("actions/upload")]
    assert uploads, "no artifact upload step"
    paths = uploads[0]["with"]["path"].split()
    assert "results/report.html" in paths and junit in paths
    assert uploads[0].get("if") == "always()"


def test_make_lab_opens_jupyterlab_on_the_built_notebooks():
    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    rule = re.search(r"^lab: (.*)\n((?:\t.*\n)+)", makefile, flags=re.MULTILINE)
    assert rule and "notebooks" in rule.group(1).split()
    assert "jupyter lab notebooks/" in rule.group(2)
    pyproject = (REPO / "pyproject.toml").read_text(encoding="utf-8")
    for package in ("jupyterlab", "ipywidgets", "nbconvert"):
        assert f'"{package}' in pyproject


def test_gitignore_keeps_the_scratch_folder_out_and_the_package_in(tmp_path):
    import subprocess

    def ignored(path: str) -> bool:
        done = subprocess.run(["git", "check-ignore", "-q", path], cwd=REPO, check=False)
        return done.returncode == 0

    if subprocess.run(["git", "rev-parse"], cwd=REPO, capture_output=True).returncode != 0:
        import pytest

        pytest.skip("not a git checkout")
    assert ignored("runs/mine/metrics.csv") and ignored("build/claims-junit.xml")
    assert not ignored("rwp/runs/new_module.py") and not ignored("rwp/build.py")


def test_make_golden_rewrites_the_expected_file_through_the_gate():
    makefile = (REPO / "Makefile").read_text(encoding="utf-8")
    rule = re.search(r"^golden: .*\n((?:\t.*\n)+)", makefile, flags=re.MULTILINE)
    assert rule and "rwp check --out results --update-expected" in rule.group(1)


def test_pip_downloads_are_cached_by_the_lock():
    (job,) = load()["jobs"].values()
    uses = [s for s in job["steps"] if str(s.get("uses", "")).startswith("actions/setup-python")]
    (setup,) = uses
    assert setup["with"]["cache"] == "pip"
    assert setup["with"]["cache-dependency-path"] == "requirements.lock"
    assert (REPO / setup["with"]["cache-dependency-path"]).is_file()


def test_a_run_has_a_time_limit_and_a_newer_push_cancels_it():
    data = load()
    (job,) = data["jobs"].values()
    assert 0 < job["timeout-minutes"] <= 90
    concurrency = data["concurrency"]
    assert concurrency["cancel-in-progress"] is True
    assert "github.ref" in concurrency["group"] and "github.workflow" in concurrency["group"]


def _install_lines() -> list[str]:
    """The command lines of the Makefile's install (``make -n``, the stamp taken as stale)."""
    import shutil
    import subprocess

    import pytest

    make = shutil.which("make")
    if make is None:
        pytest.skip("make not installed")
    # --no-print-directory: under a parent make (make test) the nested make would add its
    # "Entering/Leaving directory" lines
    done = subprocess.run([make, "-n", "-B", "--no-print-directory", ".venv/.installed-stamp"],
                          cwd=REPO, capture_output=True, text=True, timeout=60,
                          check=True)  # fmt: skip
    return done.stdout.splitlines()


def test_the_install_says_what_it_does_before_each_step_and_shows_pips_progress():
    lines = _install_lines()
    steps = [i for i, line in enumerate(lines) if " -m venv " in line or " -m pip install" in line]
    assert len(steps) == 3, lines
    for i in steps:
        assert lines[i - 1].startswith("echo "), f"no line before: {lines[i]}"
    (lock,) = [line for line in lines if "-r requirements.lock" in line]
    assert "--quiet" not in lock.split() and "-q" not in lock.split()
    (announce,) = [line for line in lines if "requirements.lock (" in line and "echo" in line]
    pinned = sum(1 for line in (REPO / "requirements.lock").read_text().splitlines()
                 if re.match(r"^[A-Za-z0-9_.-]+==", line))  # fmt: skip
    assert f" {pinned} pinned packages" in announce and "minutes" in announce
    assert lines[-1].startswith("echo ") and "ready" in lines[-1]
