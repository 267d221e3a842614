"""The register of deviations (``experiments/deviations.yaml``): load and validate.

Each entry records one place where the appendix, the equations, the text and the figures
of the paper disagree, or where two of its claims are inconsistent, and names the
experiment whose results show the effect. The report renders the register as a table.
"""

from __future__ import annotations

from pathlib import Path
from typing import Annotated

import yaml
from pydantic import BaseModel, ConfigDict, Field, ValidationError, model_validator

from rwp.claims.evaluate import NOT_SPECS, ClaimsError, one_line_validation
from rwp.spec.safe_yaml import load_yaml_file

DEVIATIONS_FILE = "deviations.yaml"
Text = Annotated[str, Field(min_length=1)]


class Deviation(BaseModel):
    """One disagreement: where, what each side says, its effect, the experiment showing it."""

    model_config = ConfigDict(extra="forbid", frozen=True)

    id: Annotated[str, Field(pattern=r"^[a-z][a-z0-9_]*$")]
    where: Text
    paper_says: Text
    other_says: Text
    effect: Text
    experiment: Annotated[str, Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")]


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
    """Load and validate the register; :class:`~rwp.claims.evaluate.ClaimsError` on failure.

    Parameters
    ----------
    path : path
        The YAML file (loaded with the specs' safe loader).
    experiments_dir : path, optional
        If given, every ``experiment`` must be the stem of a spec in this folder.
    """
    path = Path(path)
    try:
        data = load_yaml_file(path, ClaimsError)
    except OSError as exc:
        raise ClaimsError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ClaimsError(f"{path}:{where} invalid YAML") from None
    try:
        register = DeviationsFile.model_validate(data)
    except ValidationError as exc:
        raise ClaimsError(one_line_validation(path, exc)) from None
    if experiments_dir is not None:
        stems = {p.stem for p in Path(experiments_dir).glob("*.yaml") if p.name not in NOT_SPECS}
        for i, dev in enumerate(register.deviations):
            if dev.experiment not in stems:
                raise ClaimsError(
                    f"{path}: deviations.{i}.experiment: no spec {dev.experiment!r} "
                    f"in {experiments_dir}"
                )
    return register
