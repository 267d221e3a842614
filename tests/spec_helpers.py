"""A small simulation spec (two IOC runs of 40 samples) for the runner's and the store's
tests, and the one way they write it into a folder."""

from __future__ import annotations

from pathlib import Path


def small_spec(title: str = "small test") -> str:
    """The text of the small spec, titled ``title``."""
    return f"""\
title: "{title}"
setup: as_printed
n_samples: 40
initial_state: {{x1: 0.12, unit: rad}}
controllers:
  - {{label: IOC, law: ioc}}
sweep:
  q21: [2.0e+7, 3.0e+7]
outputs: {{trajectories: false}}
"""


SPEC = small_spec()


def write_spec(folder: Path, name: str = "small", text: str = SPEC) -> Path:
    """Write ``text`` as ``folder/<name>.yaml`` (the folder made if needed)."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{name}.yaml"
    path.write_text(text, encoding="utf-8")
    return path
