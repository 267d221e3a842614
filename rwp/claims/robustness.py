"""Robustness of the verdicts: every claim x simulation experiment evaluated again with one
arbitrary choice changed at a time.

A verdict that flips when an arbitrary choice changes is not a finding. The perturbations
are declared in YAML (the ``verdict_robustness`` analysis spec, :class:`RobustnessConfig`),
each one of these kinds:

``reference``
    The continuous-time reference (``rwp.sim.reference``, zero-order hold on the nonlinear
    plant) instead of the Euler model eq. (4): the metrics of each run are computed from its
    reference trajectory (``x1_ref, x2_ref, u_ref, wheel_speed_ref`` of the trajectories file),
    with the experiment's bands. The reference has the run's N samples; where it does not
    decide within them, the decision-horizon columns keep the Euler run's (documented
    approximation: a 20 s reference would cost more than the whole reproduce).
``band_scale``
    The settling band's value times ``factor`` (halved: 0.5, doubled: 2).
``band_kind``
    The other band kind, with the value given for it in ``values`` (2 % of |x1(0)| <-> 0.01
    rad).
``ts_scale``
    The sampling time times ``factor``, plant and controller re-discretised (the laws read
    Ts from the plant: eq. (33) depends on it), and N divided by ``factor`` so that the
    horizon in seconds stays the same.
``n_scale``
    N times ``factor``, everything else as run.
``x1_0_shift``
    The initial angle plus ``shift_deg`` degrees (for a reconstructed setup, whose angle
    was picked on a grid of that step).
``scaling``
    The comparators' gain scaling (eqs. (34)-(35): the printed ``1/(Ts b)`` or ref. [8]'s
    ``1/b``) set to ``scaling`` in every run that has one (``other``: each run's other one).

A perturbation may be limited to some experiments (``experiments``: stem globs). Each
belongs to a ``family``: ``arbitrary`` (a choice of this replication: the ``robustness`` and
``flipped_by`` columns) or ``printed`` (one of the paper's printed parameters, Ts/2, Ts/10,
the printed gain scaling: the ``printed_ts_sensitive`` column), see :mod:`rwp.claims.marks`.

The runs are those of each experiment's ``metrics.csv`` (so a reconstructed setup keeps its
overrides); they are simulated again with the runner's own code (``rwp.runs.simulation``,
decision horizon included) and the claims are evaluated on them with ``rwp.claims.evaluate``,
as ``rwp check`` does. The table (:func:`perturbed_verdicts`) has one row per claim x
experiment x perturbation; ``rwp check`` turns it into the ``robustness`` and ``flipped_by``
columns of ``claims.csv`` (:func:`robustness_columns`).
"""

from __future__ import annotations

import fnmatch
import io
import tempfile
from pathlib import Path
from typing import Annotated, Literal

import numpy as np
import pandas as pd
from pydantic import BaseModel, ConfigDict, Field, PositiveFloat, model_validator

from rwp.claims.evaluate import (
    ResultFiles,
    discover_specs,
    evaluate,
    load_claims,
    matching_specs,
    trajectories_file,
)
from rwp.claims.marks import ANALYSIS, FAMILIES, TABLE, robustness_columns
from rwp.claims.schema import ClaimsFile
from rwp.claims.types import SpecInfo
from rwp.metrics import SUMMARY_COLUMNS, Band, summarise
from rwp.runs.horizon import HORIZON_COLUMNS
from rwp.runs.progress import BarFactory, no_progress
from rwp.runs.tables import csv_text

__all__ = [
    "ANALYSIS",
    "FAMILIES",
    "TABLE",
    "TABLE_COLUMNS",
    "Perturbation",
    "RobustnessConfig",
    "perturbed_verdicts",
    "robustness_columns",
]

TABLE_COLUMNS = (
    "claim_id", "setup", "experiment", "perturbation", "family", "measured", "verdict",
    "margin", "reason",
)  # fmt: skip


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class Perturbation(_Strict):
    """One declared change of an arbitrary choice (see the module docs)."""

    name: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
    kind: Literal[
        "reference", "band_scale", "band_kind", "ts_scale", "n_scale", "x1_0_shift", "scaling"
    ]
    description: Annotated[str, Field(min_length=1, max_length=300)]
    #: ``arbitrary`` (a choice of this replication), ``printed`` (a parameter the paper
    #: prints: Ts) or ``reading`` (another reading of the paper, e.g. the gain scaling),
    #: reported apart (:mod:`rwp.claims.marks`).
    family: Literal["arbitrary", "printed", "reading"] = "arbitrary"
    factor: PositiveFloat | None = None
    values: dict[Literal["relative", "absolute"], PositiveFloat] | None = None
    shift_deg: Annotated[float, Field(ge=-10.0, le=10.0)] | None = None
    scaling: Literal["printed", "ref8", "other"] | None = None
    experiments: list[str] | None = None

    @model_validator(mode="after")
    def _arguments(self) -> Perturbation:
        scaled = self.kind in ("band_scale", "ts_scale", "n_scale")  # factor-driven
        if scaled != (self.factor is not None):
            raise ValueError(f"{self.kind}: factor is {'needed' if scaled else 'not used'}")
        if (self.kind == "band_kind") != (self.values is not None):
            raise ValueError(f"{self.kind}: values (relative, absolute) only for band_kind")
        if (self.kind == "x1_0_shift") != (self.shift_deg is not None):
            raise ValueError(f"{self.kind}: shift_deg only (and always) for x1_0_shift")
        if (self.kind == "scaling") != (self.scaling is not None):
            raise ValueError(f"{self.kind}: scaling only (and always) for kind scaling")
        if self.kind == "band_kind" and set(self.values or {}) != {"relative", "absolute"}:
            raise ValueError("band_kind: values needs both relative and absolute")
        if self.kind == "n_scale" and self.factor is not None and self.factor < 1:
            raise ValueError("n_scale: factor must be at least 1")
        return self


class RobustnessConfig(_Strict):
    """Config of the ``verdict_robustness`` analysis."""

    experiments: list[str] = Field(default_factory=lambda: ["fig2_*", "fig3_*", "appendix"])
    perturbations: list[Perturbation] = Field(min_length=1, max_length=20)

    @model_validator(mode="after")
    def _unique(self) -> RobustnessConfig:
        names = [p.name for p in self.perturbations]
        if len(set(names)) != len(names):
            raise ValueError("perturbations: names must be unique")
        return self


# ----------------------------------------------------------------------------- perturbed runs

_MEASURED = set(SUMMARY_COLUMNS) | set(HORIZON_COLUMNS)


def _runs_table(metrics: pd.DataFrame) -> pd.DataFrame:
    """The run description columns of a ``metrics.csv`` (what ``expand`` produced)."""
    keep = [c for c in metrics.columns if c not in _MEASURED and not c.startswith("ref_")]
    return metrics[keep].copy()


def _as_read(metrics: pd.DataFrame) -> pd.DataFrame:
    """A metrics frame as ``rwp check`` sees it read back from CSV (object columns of
    booleans and outcomes as their text, NaN for empty fields)."""
    return pd.read_csv(io.StringIO(csv_text(metrics)), keep_default_na=True, na_values=[""])


def _resimulate(spec, runs: pd.DataFrame, p: Perturbation, keep_trajectories: bool):
    """Simulate the perturbed runs with the runner's code; ``(metrics, trajectories)``."""
    from rwp.runs.executors import SerialExecutor
    from rwp.runs.simulation import simulate_runs

    runs = runs.copy()
    n = spec.n_samples
    band = spec.metrics.band
    if p.kind == "band_scale":
        runs["band_value"] = runs["band_value"].astype(float) * p.factor
    elif p.kind == "band_kind":
        values: dict[str, float] = {str(k): v for k, v in (p.values or {}).items()}
        other = "absolute" if band.kind == "relative" else "relative"
        band = band.model_copy(update={"kind": other, "value": values[other]})
        runs["band_kind"] = other
        runs["band_value"] = values[other]
    elif p.kind == "ts_scale":
        runs["Ts"] = runs["Ts"].astype(float) * p.factor
        n = max(2, round(n / p.factor))
    elif p.kind == "n_scale":
        n = max(2, round(n * p.factor))
    elif p.kind == "scaling" and "scaling" in runs.columns:
        scaled = runs["scaling"].notna() & (runs["scaling"].astype(str) != "")
        runs["scaling"] = runs["scaling"].astype(object)
        if p.scaling == "other":
            swap = {"printed": "ref8", "ref8": "printed"}
            runs.loc[scaled, "scaling"] = runs.loc[scaled, "scaling"].map(swap)
        else:
            runs.loc[scaled, "scaling"] = p.scaling
    elif p.kind == "x1_0_shift":
        runs["x1_0_deg"] = runs["x1_0_deg"].astype(float) + float(p.shift_deg or 0.0)
        runs["x1_0_rad"] = np.radians(runs["x1_0_deg"].to_numpy(float))
    runs["n_samples"] = n
    metrics_spec = spec.metrics.model_copy(update={"band": band})
    outputs = spec.outputs.model_copy(update={"trajectories": keep_trajectories})
    changed = spec.model_copy(update={"n_samples": n, "metrics": metrics_spec, "outputs": outputs})
    out = simulate_runs(changed, runs, SerialExecutor(), with_reference=False)
    return out.metrics, out.trajectories


def _on_reference(spec, metrics: pd.DataFrame, traj: pd.DataFrame):
    """Metrics and trajectories of each run's continuous-time reference (None if absent)."""
    from rwp.sim.batch import Trajectories

    signals = ("x1", "x2", "u", "wheel_speed")
    if any(f"{s}_ref" not in traj.columns for s in signals):
        return None
    traj = traj.sort_values(["run_id", "k"])
    ids = metrics["run_id"].to_numpy()
    arrays = {}
    for s in signals:
        wide = traj.pivot(index="run_id", columns="k", values=f"{s}_ref").loc[ids]
        arrays[s] = wide.to_numpy(float)
    x1 = arrays["x1"]
    n = x1.shape[1]  # the samples of each run
    ref = Trajectories(
        x1=x1, x2=arrays["x2"], u=arrays["u"], wheel_speed=arrays["wheel_speed"],
        Ts=metrics["Ts"].to_numpy(float), u_bound=metrics["u_bound"].to_numpy(float),
        diverged=~np.isfinite(x1).all(axis=1),
        diverged_at=np.where(np.isfinite(x1).all(axis=1), -1, np.argmin(np.isfinite(x1), axis=1)),
    )  # fmt: skip
    x2_band = Band(spec.metrics.x2_band.kind, spec.metrics.x2_band.value)
    out = metrics.copy()
    kind = spec.metrics.band.kind
    values = metrics["band_value"].to_numpy(float)
    for value in np.unique(values):
        idx = np.flatnonzero(values == value)
        part = Trajectories(**{f: getattr(ref, f)[idx] for f in ref.__dataclass_fields__})
        cols = summarise(part, Band(kind, float(value)), x2_band)
        for key, column in cols.items():
            out.loc[out.index[idx], key] = column
    decided = out["outcome"] != "not settled within N"
    for key, src in (("decided_outcome", "outcome"), ("decided_settled", "settled"),
                     ("decided_settling_time_s", "settling_time_s")):  # fmt: skip
        out.loc[decided, key] = out.loc[decided, src]
    out.loc[decided, "horizon_extended"] = False
    out.loc[decided, "decided_horizon_s"] = n * out.loc[decided, "Ts"].astype(float)
    new_traj = traj[["run_id", "k", "t"]].copy()
    for s in signals:
        new_traj[s] = traj[f"{s}_ref"].to_numpy()
    return out, new_traj


def perturbed_verdicts(
    cfg: RobustnessConfig,
    experiments_dir: Path,
    results_root: Path,
    progress: BarFactory = no_progress,
    *,
    claims: ClaimsFile | None = None,
    specs: list[SpecInfo] | None = None,
    files: ResultFiles | None = None,
) -> pd.DataFrame:
    """The claims table of every simulation experiment under every perturbation
    (``progress``: a bar over the perturbations, advanced as each is done,
    :mod:`rwp.runs.progress`).

    ``claims`` and ``specs`` (:func:`load_claims`, :func:`discover_specs` of
    ``experiments_dir``) and ``files`` (the base results' reader) where the caller has them
    already; read here otherwise. Each experiment's spec is loaded once, not once per
    perturbation.

    Returns
    -------
    DataFrame
        Columns :data:`TABLE_COLUMNS`; experiments whose results are missing, and the
        reference perturbation where trajectories carry no reference, give no rows.
    """
    from rwp.spec.load import load_spec
    from rwp.spec.schema import SimulationSpec

    experiments_dir, results_root = Path(experiments_dir), Path(results_root)
    claims = claims if claims is not None else load_claims(experiments_dir / "claims.yaml")
    simulated = [c for c in claims.claims if c.source.kind in ("metrics", "trajectories")]
    claims = claims.model_copy(update={"claims": simulated})
    specs = specs if specs is not None else discover_specs(experiments_dir)
    infos = [
        s for s in specs
        if s.kind == "simulation" and any(fnmatch.fnmatchcase(s.stem, g) for g in cfg.experiments)
        and (results_root / s.stem / "metrics.csv").is_file()
    ]  # fmt: skip
    reader = files if files is not None else ResultFiles()  # the base results, read once
    bases = {}
    for info in infos:
        spec = load_spec(experiments_dir / f"{info.stem}.yaml")
        if isinstance(spec, SimulationSpec):  # the kind was checked: always
            bases[info.stem] = _Base(info, spec, reader, results_root, claims)
    frames = []
    with (
        tempfile.TemporaryDirectory(prefix="rwp-perturbed-") as tmp,
        progress(len(cfg.perturbations), "verdict robustness (perturbations)") as advance,
    ):
        for p in cfg.perturbations:
            table = _perturbed_table(p, list(bases.values()), claims, Path(tmp) / p.name)
            if table is not None:
                frames.append(table)
            advance(1)
    if not frames:
        return pd.DataFrame(columns=list(TABLE_COLUMNS))
    return pd.concat(frames, ignore_index=True)[list(TABLE_COLUMNS)]


class _Base:
    """One experiment's spec and base results, read once for every perturbation."""

    def __init__(
        self, info: SpecInfo, spec, reader: ResultFiles, results_root: Path, claims: ClaimsFile
    ) -> None:
        self.info, self.spec, self.reader = info, spec, reader
        self.metrics = reader.read(results_root / info.stem / "metrics.csv")
        self.runs = _runs_table(self.metrics)  # not modified: _resimulate copies it
        self.traj_path = trajectories_file(results_root / info.stem)
        self.keep_trajectories = spec.outputs.trajectories and any(
            matching_specs(c, [info]) for c in claims.claims if c.source.kind == "trajectories"
        )


def _perturbed_table(
    p: Perturbation, bases: list[_Base], claims: ClaimsFile, root: Path
) -> pd.DataFrame | None:
    """The claims table of the experiments ``p`` applies to, under ``p`` (None if none).
    ``root``: a name only, the frames stay in memory."""
    held: dict[Path, pd.DataFrame] = {}
    done = []
    for base in bases:
        info = base.info
        if p.experiments is not None and not any(
            fnmatch.fnmatchcase(info.stem, g) for g in p.experiments
        ):
            continue
        if p.kind == "reference":
            if not base.reader.has(base.traj_path):
                continue
            made = _on_reference(base.spec, base.metrics, base.reader.read(base.traj_path))
            if made is None:
                continue
            metrics, traj = made
        else:
            metrics, traj = _resimulate(base.spec, base.runs, p, base.keep_trajectories)
        folder = root / info.stem
        held[folder / "metrics.csv"] = _as_read(metrics)
        if traj is not None:
            held[trajectories_file(folder)] = traj
        done.append(info)
    if not done:
        return None
    table = evaluate(claims, done, root, ResultFiles(held))
    table = table[table["experiment"].isin([i.stem for i in done])].copy()
    table["perturbation"] = p.name
    table["family"] = p.family
    return table
