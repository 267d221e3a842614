"""What the claims modules share: the errors, the table's columns, the spec summary they
evaluate on, and the one reading of a claims-package YAML file.

Every other module of :mod:`rwp.claims` imports from here and this module imports none of
them, so the package has no import circle (``types`` <- ``schema`` <- ``reduce`` <-
``indexed``, ``marks`` <- ``evaluate`` <- ``deviations``, ``robustness``, ``tolerances`` <-
``gate``).
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, TypeVar

import yaml
from pydantic import BaseModel, ValidationError

from rwp.spec.safe_yaml import load_yaml_file

#: The columns every claims table has had (the expected file compares these exactly).
BASE_COLUMNS = ["claim_id", "setup", "experiment", "published", "measured", "verdict", "reason"]
#: The columns of ``claims.csv`` (see :mod:`rwp.claims.evaluate`).
COLUMNS = [
    *BASE_COLUMNS,
    "margin",
    "robustness",
    "flipped_by",
    "printed_ts_sensitive",
    "beyond_paper",
    "discriminating",
]
VERDICTS = ("reproduced", "not reproduced", "not applicable")
CLAIMS_FILE = "claims.yaml"

Model = TypeVar("Model", bound=BaseModel)


class ClaimsError(Exception):
    """A claims file or spec file that cannot be read; the message is one line."""


@dataclass(frozen=True)
class SpecInfo:
    """What the claims check needs to know of one experiment spec."""

    stem: str
    kind: str
    setup: str | None
    figure: str
    analysis: str | None


def one_line_validation(path: Path, exc: ValidationError) -> str:
    """The first validation error of ``exc`` as ``<file>: <field>: <message>``."""
    first = exc.errors()[0]
    loc = ".".join(str(p) for p in first["loc"]) or "(top level)"
    return f"{path}: {loc}: {first['msg']}"


def load_model(path: Path | str, model: type[Model]) -> Model:
    """Read a YAML file with the specs' safe loader and validate it as ``model``.

    Raises
    ------
    ClaimsError
        One line naming the file (and the field, for a value the model refuses).
    """
    path = Path(path)
    try:
        data: Any = load_yaml_file(path, ClaimsError)
    except OSError as exc:
        raise ClaimsError(f"{path}: cannot read: {exc.strerror}") from None
    except yaml.YAMLError as exc:
        mark = getattr(exc, "problem_mark", None)
        where = f" line {mark.line + 1}" if mark is not None else ""
        raise ClaimsError(f"{path}:{where} invalid YAML") from None
    try:
        return model.model_validate(data)
    except ValidationError as exc:
        raise ClaimsError(one_line_validation(path, exc)) from None
