"""The register of deviations (``experiments/deviations.yaml``): load and validate.

Each entry records one place where the appendix, the equations, the text and the figures
of the paper disagree, or where two of its claims are inconsistent, and names the
experiment whose results show the effect. The report renders the register as a table.

An entry may list ``measured`` values: each names an experiment, a ``metrics.csv`` column
and the rows (``where``, as in a claim's selection), never a number. ``rwp check`` reads
them from the results into ``<results>/deviations_measured.csv``
(:func:`measured_table`: ``deviation_id, label, experiment, column, where, value``), so a
number the register shows is measured, not typed.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated, Any, Literal

import pandas as pd
from pydantic import BaseModel, ConfigDict, Field, model_validator

from rwp import folder as door
from rwp.claims.reduce import SelectionError, describe_where, reduce_selection
from rwp.claims.schema import Selection, known_columns, unknown_column
from rwp.claims.types import ClaimsError, load_model
from rwp.replication import NOT_SPECS
from rwp.runs import tables
from rwp.runs.store import experiment_digests, result_exists

DEVIATIONS_FILE = "deviations.yaml"
Text = Annotated[str, Field(min_length=1)]


Stem = Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")]
#: The file ``rwp check`` writes next to ``claims.csv``.
MEASURED_FILE = "deviations_measured.csv"
MEASURED_COLUMNS = ["deviation_id", "label", "experiment", "column", "where", "value"]


class MeasuredRef(BaseModel):
    """A measured value an entry refers to: one column of an experiment's ``metrics.csv``
    on the rows ``where`` selects, reduced by ``aggregate`` (``only``: exactly one row)."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    label: Text
    experiment: Stem
    column: str
    where: dict[str, Any] = Field(default_factory=dict)
    aggregate: Literal["only", "min", "max"] = "only"

    @model_validator(mode="after")
    def _known(self) -> MeasuredRef:
        Selection(column=self.column, where=self.where)  # the where format of the claims
        known = known_columns("metrics") or frozenset()
        for name in [self.column, *self.where]:
            if name not in known:
                raise ValueError(unknown_column(name, known))
        return self


#: What a deviation changes, most consequential first: a verdict, how a claim is read, a
#: measured number, or the wording only (``unstated`` where the entry does not say).
CONSEQUENCES = ("verdict", "reading", "number", "wording", "unstated")
Consequence = Literal["verdict", "reading", "number", "wording", "unstated"]


class Deviation(BaseModel):
    """One disagreement: where, what each side says, its effect, the experiment showing it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
    where: Text
    paper_says: Text
    other_says: Text
    effect: Text
    experiment: Stem
    consequence: Consequence = "unstated"
    measured: list[MeasuredRef] = Field(default_factory=list)


class DeviationsFile(BaseModel):
    """``experiments/deviations.yaml``: a list of deviations with unique ids."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    deviations: list[Deviation] = Field(min_length=1)

    @model_validator(mode="after")
    def _unique(self) -> DeviationsFile:
        ids = [d.id for d in self.deviations]
        dup = sorted({i for i in ids if ids.count(i) > 1})
        if dup:
            raise ValueError(f"duplicate deviation id(s) {dup}")
        return self


def load_deviations(path: Path | str, experiments_dir: Path | str | None = None) -> DeviationsFile:
    """Load and validate the register; :class:`~rwp.claims.types.ClaimsError` on failure.

    Parameters
    ----------
    path : path
        The YAML file (loaded with the specs' safe loader).
    experiments_dir : path, optional
        If given, every ``experiment`` must be the stem of a spec in this folder.
    """
    path = Path(path)
    register = load_model(path, DeviationsFile)
    if experiments_dir is not None:
        stems = {p.stem for p in Path(experiments_dir).glob("*.yaml") if p.name not in NOT_SPECS}
        for i, dev in enumerate(register.deviations):
            named = [("experiment", dev.experiment)] + [
                (f"measured.{j}.experiment", m.experiment) for j, m in enumerate(dev.measured)
            ]
            for field, stem in named:
                if stem not in stems:
                    raise ClaimsError(
                        f"{path}: deviations.{i}.{field}: no spec {stem!r} in {experiments_dir}"
                    )
    return register


def measured_table(register: DeviationsFile, results_root: Path | str) -> pd.DataFrame:
    """Every ``measured`` value of the register, read from ``results_root`` (columns
    :data:`MEASURED_COLUMNS`; ``value`` empty, NaN, where the result is missing)."""
    rows = []
    for dev in register.deviations:
        for ref in dev.measured:
            path = Path(results_root) / ref.experiment / "metrics.csv"
            value: Any = float("nan")
            if result_exists(path):  # through the door, verified where digested
                frame = tables.read_metrics(path.parent, experiment_digests(door.at(path.parent)))
                sel = Selection(column=ref.column, where=ref.where, aggregate=ref.aggregate)
                try:
                    value = reduce_selection(frame, sel)["value"].iloc[0]
                except SelectionError:
                    pass
            rows.append({
                "deviation_id": dev.id, "label": ref.label, "experiment": ref.experiment,
                "column": ref.column, "where": describe_where(ref.where), "value": value,
            })  # fmt: skip
    return pd.DataFrame(rows, columns=MEASURED_COLUMNS)
