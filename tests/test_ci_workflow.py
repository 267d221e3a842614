"""The CI workflow runs the README's commands (``make test``, ``make check``) on Python 3.11
and 3.12, on push and pull request, and keeps the report and the claims gate's JUnit file."""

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
