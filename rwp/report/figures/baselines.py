"""What the limits analysis measured beside the paper's laws, per setup: the nonlinear MPC
baseline (``results/limits/mpc.csv``) and the time-optimal entry into the settling band
(``results/limits/limits.csv``), for the figures that put them beside the laws.

Only the MPC's measured settling (not its trajectory) is in the result files, so figures
mark its settling time; an absent file or setup means "not computed" and nothing is drawn.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

#: Folder of the limits analysis under the results root, and its tables read here.
LIMITS_DIR = "limits"
MPC_FILE = "mpc.csv"
LIMITS_FILE = "limits.csv"
#: The baseline's name in the figures (as in ``ratios.csv``).
MPC_NAME = "NMPC"


@dataclass(frozen=True)
class Baseline:
    """One setup's MPC settling time and time-optimal band limit, in seconds (None: the
    MPC did not settle, or was not run; ``limit_s`` None: not computed)."""

    experiment: str
    mpc_settled: bool | None
    mpc_settling_s: float | None
    limit_s: float | None


def _read(results_root: Path, relative: str) -> pd.DataFrame | None:
    from rwp.report.results import result_csv  # verified through the door

    frame = result_csv(results_root, relative)
    return frame if frame is not None and "experiment" in frame.columns else None


def _number(value: object) -> float | None:
    number = pd.to_numeric(pd.Series([value]), errors="coerce").iloc[0]
    return float(number) if np.isfinite(number) else None


def baselines(results_root: Path) -> dict[str, Baseline]:
    """Per experiment named in ``mpc.csv`` or ``limits.csv``: its :class:`Baseline`."""
    mpc = _read(results_root, f"{LIMITS_DIR}/{MPC_FILE}")
    limits = _read(results_root, f"{LIMITS_DIR}/{LIMITS_FILE}")
    names: dict[str, None] = {}
    for frame in (mpc, limits):
        if frame is not None:
            names.update(dict.fromkeys(frame["experiment"].astype(str)))
    out = {}
    for name in names:
        settled, settling, limit = None, None, None
        if mpc is not None and {"settled", "settling_s"} <= set(mpc.columns):
            rows = mpc[mpc["experiment"].astype(str) == name]
            if len(rows):
                settled = str(rows["settled"].iloc[0]).strip().lower() == "true"
                settling = _number(rows["settling_s"].iloc[0]) if settled else None
        if limits is not None and "band_limit_s" in limits.columns:
            rows = limits[limits["experiment"].astype(str) == name]
            if len(rows):
                limit = _number(rows["band_limit_s"].iloc[0])
        out[name] = Baseline(name, settled, settling, limit)
    return out


def inputs(results_root: Path) -> list[Path]:
    """The files :func:`baselines` reads (for a figure's cache digest)."""
    folder = Path(results_root) / LIMITS_DIR
    return [folder / MPC_FILE, folder / LIMITS_FILE]
