"""The search's configuration (``experiments/search.yaml``), its grid of readings and its
declared cost (:class:`~rwp.analyses.registry.Cost`, what the budgets check before a run):
what the search will do, apart from how it does it (:mod:`rwp.analyses.search`)."""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import BaseModel, ConfigDict, Field, model_validator

from rwp.analyses.identifiability import IdentifiabilityConfig
from rwp.analyses.registry import BYTES_PER_HELD_SAMPLE, BYTES_PER_RESULT_ROW, Cost
from rwp.metrics import Band
from rwp.spec.schema import BandSpec, PlantSpec, StepRange

Positive = Annotated[float, Field(gt=0, allow_inf_nan=False)]


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


class SearchConfig(_Strict):
    """The grid of readings (``experiments/search.yaml``)."""

    x1_0_deg: StepRange
    x1_0_rad_extra: list[Positive] = Field(default_factory=list)
    u_bound: StepRange
    include_unbounded: bool = True
    f_variant: list[Literal["paper", "appendix"]] = Field(min_length=1)
    scaling: list[Literal["printed", "ref8"]] = Field(min_length=1)
    q21: list[Positive] = Field(min_length=1)
    q22: Positive = 1.2e6
    lyapunov: dict[str, float] = Field(default_factory=lambda: {"k1": 3500.0, "k2": 135.0})
    idapbc: dict[str, float] = Field(
        default_factory=lambda: {"j1": -1.0, "alpha": 3500.0, "r2": 135.0}
    )
    bands: list[BandSpec] = Field(min_length=1)
    x2_band: BandSpec = Field(default_factory=BandSpec)
    n_samples: Annotated[int, Field(ge=2, le=100_000)] = 1000
    plant: PlantSpec = Field(default_factory=PlantSpec)
    claims: list[str] | None = None
    #: Groups of claims that measure one observable; each group counts once in the score
    #: (reproduced when all its claims are). See :mod:`rwp.analyses.search_region`.
    observables: list[list[str]] = Field(default_factory=list)
    top: Annotated[int, Field(ge=1)] = 200
    chunk_size: Annotated[int, Field(ge=1)] = 50_000
    #: Stages beyond the main grid (other b, other a, x1(0) up to 180 deg); None: none.
    identifiability: IdentifiabilityConfig | None = None
    #: The fall rule: a run has fallen once |x1| exceeds this (deg); the replication's
    #: choice (90: the bar passed horizontal), varied in identified_set.json.
    fall_limit_deg: Annotated[float, Field(gt=0, le=360)] = 90.0

    @model_validator(mode="after")
    def _positive_bounds(self) -> SearchConfig:
        if self.u_bound.start <= 0 or self.x1_0_deg.start <= 0:
            raise ValueError("u_bound and x1_0_deg must start above zero")
        return self


@dataclass(frozen=True)
class Grid:
    """The values of every axis (``u_bound`` may end with ``inf`` = none)."""

    x1_0_deg: np.ndarray
    u_bound: np.ndarray
    f_variant: tuple[str, ...]
    scaling: tuple[str, ...]
    q21: np.ndarray
    bands: tuple[Band, ...]
    #: Stacked stages (:mod:`rwp.analyses.identifiability`): per x1(0) index, the plant's
    #: a and b, and the U values (``u_table[ix, ib]``); None: the config's plant, ``u_bound``.
    a_of: np.ndarray | None = None
    b_of: np.ndarray | None = None
    u_table: np.ndarray | None = None

    def bound(self, ix: np.ndarray, ib: np.ndarray) -> np.ndarray:
        """The bound U of grid indices ``(ix, ib)``."""
        return self.u_bound[ib] if self.u_table is None else self.u_table[ix, ib]

    def plant(self, cfg_plant: dict[str, float], ix: np.ndarray) -> dict[str, Any]:
        """The plant constants of runs at x1(0) indices ``ix`` (per run where stacked)."""
        if self.a_of is None or self.b_of is None:
            return dict(cfg_plant)
        return {**cfg_plant, "a": self.a_of[ix], "b": self.b_of[ix]}

    @property
    def shape(self) -> tuple[int, ...]:
        return (len(self.x1_0_deg), len(self.u_bound), len(self.f_variant),
                len(self.scaling), len(self.q21), len(self.bands))  # fmt: skip


def build_grid(cfg: SearchConfig) -> Grid:
    """The axes of the search grid from its config (x1(0) sorted, extra angles included)."""
    angles = np.array(cfg.x1_0_deg.values() + [math.degrees(r) for r in cfg.x1_0_rad_extra])
    bounds = cfg.u_bound.values() + ([math.inf] if cfg.include_unbounded else [])
    return Grid(
        x1_0_deg=np.unique(angles),
        u_bound=np.array(bounds, dtype=float),
        f_variant=tuple(cfg.f_variant),
        scaling=tuple(cfg.scaling),
        q21=np.array(cfg.q21, dtype=float),
        bands=tuple(Band(b.kind, b.value) for b in cfg.bands),
    )


def cost(cfg: SearchConfig, spec_path: Path) -> Cost:
    """Per cell (x1(0), U) of the main grid: IOC for each f variant and q21, Lyapunov and
    IDA-PBC for each scaling (twice: metrics, then the x1 curves); the identifiability
    stages' cells likewise, their lists extended ``extend`` times at both ends and the fine
    stages counted as three coarse stages at four times the resolution. The comparators'
    x1 curves of a grid are held at once."""
    grid = build_grid(cfg)
    per_cell = len(grid.f_variant) * len(grid.q21) + 4 * len(grid.scaling)
    cells = len(grid.x1_0_deg) * len(grid.u_bound)
    held = cells
    idf = cfg.identifiability
    if idf is not None:
        stage = idf.x1_0_deg.size() * idf.b_times_u.size()
        coarse = len(idf.b) + 1 + len(idf.a) + 4 * idf.extend
        domain = idf.domain_x1_0_deg.size() * (idf.b_times_u.size() + 1)
        fine = 3 * 4 * stage if idf.refine else 0
        cells += coarse * stage + domain + fine
        held = max(held, stage, domain)
    runs = cells * per_cell
    return Cost(
        samples=runs * cfg.n_samples,
        bytes=2 * len(grid.scaling) * held * cfg.n_samples * BYTES_PER_HELD_SAMPLE
        + runs * len(grid.bands) * BYTES_PER_RESULT_ROW,
        what=f"{runs} runs x {cfg.n_samples} samples",
    )
