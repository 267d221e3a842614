"""Spec models: defaults, cross-field rules, sweep expansion, grid limit, JSON Schema."""

from __future__ import annotations

import itertools

import numpy as np
import pytest
from pydantic import BaseModel, ConfigDict, ValidationError

from rwp import analyses
from rwp.analyses import AnalysisDef, AnalysisOutput
from rwp.analyses.registry import Cost
from rwp.model import PAPER_A, PAPER_B, PAPER_C, PAPER_TS
from rwp.spec.json_schema import spec_json_schema as json_schema
from rwp.spec.schema import (
    MAX_RUNS,
    SPEC_ADAPTER,
    AnalysisSpec,
    SimulationSpec,
    SpecFieldError,
    vocabulary,
)


class _EchoConfig(BaseModel):
    model_config = ConfigDict(extra="forbid")
    n: int = 1


if "spec_schema_echo" not in analyses.names():
    analyses.register(
        AnalysisDef(
            "spec_schema_echo",
            _EchoConfig,
            lambda cfg, ctx: AnalysisOutput(),
            cost=lambda cfg, path: Cost(),
        )
    )


def base(**changes):
    data = {
        "title": "t",
        "setup": "as_printed",
        "initial_state": {"x1": 76.0, "unit": "deg"},
        "controllers": [{"label": "IOC", "law": "ioc"}],
    }
    data.update(changes)
    return data


def validate(data):
    return SPEC_ADAPTER.validate_python(data)


def field_error(data) -> tuple[tuple, str]:
    """The location and message of the first failure (either kind)."""
    try:
        validate(data)
    except ValidationError as exc:
        first = exc.errors()[0]
        return tuple(first["loc"]), first["msg"]
    except SpecFieldError as exc:
        return exc.loc, exc.message
    raise AssertionError("the spec was accepted")


def test_defaults_are_the_papers():
    spec = validate(base())
    assert isinstance(spec, SimulationSpec)
    assert (spec.plant.a, spec.plant.b, spec.plant.c, spec.plant.Ts) == (
        PAPER_A,
        PAPER_B,
        PAPER_C,
        PAPER_TS,
    )
    assert spec.n_samples == 1000 and spec.u_bound == 10.0
    assert spec.metrics.band.kind == "relative" and spec.metrics.band.value == 0.02
    assert spec.reference.enabled is False and spec.figure.kind == "none"
    assert spec.kind == "simulation"


def test_degrees_convert_as_appendix_line_6():
    spec = validate(base())
    assert spec.initial_state.to_rad(76.0) == 76 * np.pi / 180
    rad = validate(base(initial_state={"x1": 0.12, "unit": "rad"}))
    assert rad.initial_state.to_rad(0.12) == 0.12


def test_analysis_kind_validates_config_with_the_analysis_model():
    spec = validate({"kind": "analysis", "analysis": "spec_schema_echo", "title": "x"})
    assert isinstance(spec, AnalysisSpec)
    assert spec.parsed_config() == _EchoConfig()
    loc, _ = field_error(
        {"kind": "analysis", "analysis": "spec_schema_echo", "title": "x", "config": {"m": 1}}
    )
    assert loc == ("config", "m")
    loc, message = field_error({"kind": "analysis", "analysis": "nope", "title": "x"})
    assert loc == ("analysis",) and "spec_schema_echo" in message


@pytest.mark.parametrize(
    ("changes", "loc"),
    [
        ({"plant": {"Ts": 0.0}}, ("simulation", "plant", "Ts")),
        ({"plant": {"Ts": -1e-3}}, ("simulation", "plant", "Ts")),
        ({"plant": {"a": float("nan")}}, ("simulation", "plant", "a")),
        ({"plant": {"b": float("inf")}}, ("simulation", "plant", "b")),
        ({"plant": {"c": True}}, ("simulation", "plant", "c")),
        ({"plant": {"Ts": "1e-3"}}, ("simulation", "plant", "Ts")),
        ({"plant": {"d": 1.0}}, ("simulation", "plant", "d")),
        ({"n_samples": 1}, ("simulation", "n_samples")),
        ({"n_samples": 1_000_001}, ("simulation", "n_samples")),
        ({"n_samples": 10.0}, ("simulation", "n_samples")),
        ({"u_bound": 0.0}, ("simulation", "u_bound")),
        ({"u_bound": -10.0}, ("simulation", "u_bound")),
        ({"initial_state": {"x1": 1.0}}, ("simulation", "initial_state", "unit")),
        ({"initial_state": {"x1": 1.0, "unit": "grad"}}, ("simulation", "initial_state", "unit")),
        ({"controllers": []}, ("simulation", "controllers")),
        ({"setup": "guess"}, ("simulation", "setup")),
        ({"setup": "reading"}, ("reading",)),
        ({"reading": "two\nlines"}, ("simulation", "reading")),
        (
            {"metrics": {"band": {"kind": "relative", "value": 0.0}}},
            ("simulation", "metrics", "band", "value"),
        ),
        ({"reference": {"enabled": "yes"}}, ("simulation", "reference", "enabled")),
        ({"figure": {"kind": "fig4"}}, ("simulation", "figure", "kind")),
        ({"kind": "other"}, ()),
        ({"surprise": 1}, ("simulation", "surprise")),
    ],
)
def test_bad_fields_are_refused_with_their_path(changes, loc):
    got, _ = field_error(base(**changes))
    assert got == loc


def test_required_fields():
    for key in ("title", "setup", "initial_state", "controllers"):
        data = base()
        del data[key]
        assert field_error(data)[0] == ("simulation", key)


@pytest.mark.parametrize(
    ("controllers", "loc", "needle"),
    [
        (
            [{"label": "A", "law": "ioc"}, {"label": "A", "law": "lqr"}],
            ("controllers", 1, "label"),
            "duplicate",
        ),
        ([{"label": "A", "law": "pid"}], ("controllers", 0, "law"), "ioc"),
        (
            [{"label": "A", "law": "ioc", "params": {"k1": 1.0}}],
            ("controllers", 0, "params", "k1"),
            "q21",
        ),
        (
            [{"label": "A", "law": "ioc", "options": {"scaling": "ref8"}}],
            ("controllers", 0, "options", "scaling"),
            "f_variant",
        ),
        (
            [{"label": "A", "law": "lyapunov", "options": {"scaling": "half"}}],
            ("controllers", 0, "options", "scaling"),
            "printed",
        ),
    ],
)
def test_controllers_are_checked_against_the_registry(controllers, loc, needle):
    got, message = field_error(base(controllers=controllers))
    assert got == loc and needle in message


def test_sweep_forms_expand_to_their_values():
    spec = validate(
        base(
            sweep={
                "q21": [5e6, 10e6],
                "x1_0": {"start": 0.0, "stop": 1.0, "num": 5},
                "u_bound": {"start": 1.0, "stop": 2.0, "step": 0.25},
            }
        )
    )
    points = list(spec.grid(spec.controllers[0]))
    q21 = [5e6, 10e6]
    x1 = list(np.linspace(0.0, 1.0, 5))
    u = [1.0, 1.25, 1.5, 1.75, 2.0]
    assert points == [
        {"q21": a, "x1_0": b, "u_bound": c} for a, b, c in itertools.product(q21, x1, u)
    ]
    assert spec.n_runs() == 2 * 5 * 5


def test_a_controller_runs_once_per_value_of_the_keys_it_has():
    spec = validate(
        base(
            controllers=[{"label": "IOC", "law": "ioc"}, {"label": "L", "law": "lyapunov"}],
            sweep={"q21": [1e6, 2e6, 3e6], "u_bound": [10.0, None]},
        )
    )
    assert spec.grid_size(spec.controllers[0]) == 6
    assert spec.grid_size(spec.controllers[1]) == 2
    assert list(spec.grid(spec.controllers[1])) == [{"u_bound": 10.0}, {"u_bound": None}]


@pytest.mark.parametrize(
    ("sweep", "needle"),
    [
        ({"q21": []}, "at least 1"),
        ({"zeta": [1.0]}, "unknown key"),
        ({"k1": [1.0]}, "no controller"),
        ({"q21": ["big"]}, "numbers"),
        ({"f_variant": ["sideways"]}, "not an option"),
        ({"f_variant": [1.0]}, "strings"),
        ({"Ts": [1e-3, 0.0]}, "positive"),
        ({"x1_0": [None]}, "numbers"),
        ({"q21": [float("nan")]}, "finite"),
        ({"q21": 3.0}, "a sweep is"),
        ({"q21": {"start": 1.0, "stop": 0.0, "step": 0.1}}, "stop"),
        ({"q21": {"start": 0.0, "stop": 1.0, "step": 0.0}}, "greater than 0"),
        ({"q21": {"start": 0.0, "stop": 1.0, "num": 0}}, "greater than or equal to 1"),
    ],
)
def test_bad_sweeps_are_refused(sweep, needle):
    loc, message = field_error(base(sweep=sweep))
    assert loc[0 if loc[0] == "sweep" else 1] == "sweep"
    assert needle in message


def test_grid_size_limit():
    at_limit = base(
        sweep={
            "q21": {"start": 1.0, "stop": 2.0, "num": 2000},
            "q22": {"start": 1.0, "stop": 2.0, "num": MAX_RUNS // 2000},
        }
    )
    assert validate(at_limit).n_runs() == MAX_RUNS
    over = base(
        sweep={
            "q21": {"start": 1.0, "stop": 2.0, "num": 2001},
            "q22": {"start": 1.0, "stop": 2.0, "num": 1000},
        }
    )
    loc, message = field_error(over)
    assert loc == ("sweep",) and str(MAX_RUNS) in message


def test_reconstructed_from_keys_are_in_the_vocabulary():
    good = base(reconstructed_from={"experiment": "search", "apply": {"x1_0": "x"}})
    assert validate(good).reconstructed_from.rank == 1
    loc, _ = field_error(base(reconstructed_from={"experiment": "search", "apply": {"speed": "x"}}))
    assert loc == ("reconstructed_from", "apply", "speed")


def test_vocabulary_and_json_schema():
    words = vocabulary()
    for key in (
        "x1_0",
        "x2_0",
        "u_bound",
        "a",
        "b",
        "c",
        "Ts",
        "band_value",
        "q21",
        "k1",
        "alpha",
        "f_variant",
        "scaling",
    ):
        assert key in words
    schema = json_schema()
    defs = schema["$defs"]
    assert {"SimulationSpec", "AnalysisSpec", "PlantSpec", "ControllerSpec"} <= set(defs)
    assert defs["SimulationSpec"]["additionalProperties"] is False
    assert set(defs["SimulationSpec"]["required"]) == {
        "title",
        "setup",
        "initial_state",
        "controllers",
    }


@pytest.mark.parametrize(
    "raw",
    [
        [1.0, 2.0],
        {"start": 1.0, "stop": 10.0, "num": 10},
        {"start": 10.0, "stop": 50.0, "step": 5.0},
    ],
)
def test_a_validated_sweep_serialises_by_its_tag_without_warnings(raw, recwarn):
    """Serialising picks the union member by the same tag as validating (a model instance is
    tagged by its class), so no 'failed to get discriminator value' warning, and the dump
    validates back to the same values."""
    from pydantic import TypeAdapter

    from rwp.spec.schema import SweepValues, sweep_values

    adapter = TypeAdapter(SweepValues)
    value = adapter.validate_python(raw)
    dumped = adapter.dump_python(value)
    assert not [w for w in recwarn if "discriminator" in str(w.message)]
    assert dumped == raw
    assert sweep_values(adapter.validate_python(dumped)) == sweep_values(value)
