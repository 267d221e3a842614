"""Values validated, not only types: the laws' parameter domains (the registry's
``domains``), the plant constants' ranges, text that renders; each bad value one line
naming the file and the field. A property test over spec values: the loader accepts the
spec or raises that one line, and an accepted spec's laws prepare finite constants."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from rwp import controllers
from rwp.spec.load import SpecError, load_spec, validate_spec
from rwp.spec.schema import GLOBAL_KEYS, SimulationSpec

SPEC = """\
title: "values"
setup: exploration
n_samples: 50
plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
initial_state: {x1: 0.12, unit: rad}
controllers:
  - {label: IOC, law: ioc, params: {q21: 3.2e+7, q22: 1.2e+6}}
  - {label: LQR, law: lqr, params: {q1: 1.0e+4, q2: 1.0e+2, r: 1.0}}
figure: {kind: fig3, title: "a figure"}
"""


def refused(tmp_path, old: str, new: str, base: str = SPEC) -> SpecError:
    text = base.replace(old, new)
    assert text != base
    path = tmp_path / "values.yaml"
    path.write_text(text, encoding="utf-8")
    with pytest.raises(SpecError) as info:
        load_spec(path)
    message = str(info.value)
    assert "\n" not in message and message.startswith(f"{path}: ")
    return info.value


def test_the_base_spec_is_valid(tmp_path):
    path = tmp_path / "values.yaml"
    path.write_text(SPEC, encoding="utf-8")
    assert load_spec(path).n_runs() == 2


@pytest.mark.parametrize(
    ("old", "new", "field", "needle"),
    [
        ("r: 1.0}", "r: 0.0}", "controllers[1].params.r", "R > 0"),
        ("q1: 1.0e+4", "q1: -1.0", "controllers[1].params.q1", "domain (0, 1e+12]"),
        ("q22: 1.2e+6}", "q22: -2.0}", "controllers[0].params.q22", "q22 > 0"),
        ("q21: 3.2e+7", "q21: 1.0e+300", "controllers[0].params.q21", "domain"),
    ],
)
def test_a_parameter_outside_its_domain_is_one_line(tmp_path, old, new, field, needle):
    error = refused(tmp_path, old, new)
    assert error.field == field and needle in error.message


def test_lqr_weights_without_a_gain_are_one_line(tmp_path):
    """In their domains, but dlqr finds no solution (a LinAlgError deep in scipy before)."""
    text = SPEC.replace("b: 1.08", "b: 1.0e-3")
    error = refused(tmp_path, "q1: 1.0e+4, q2: 1.0e+2, r: 1.0", "q1: 1.0e-6, q2: 0.0, r: 1.0e+6",
                    text)  # fmt: skip
    assert error.field == "controllers[1].params" and "LQR gain" in error.message
    error = refused(tmp_path, "q1: 1.0e+4, q2: 1.0e+2, r: 1.0", "q1: 1.0e+12, q2: 0.0, r: 1.0e+12")
    assert error.field == "controllers[1].params" and "LQR gain" in error.message


def test_a_swept_parameter_outside_its_domain_is_one_line(tmp_path):
    error = refused(tmp_path, 'figure:', "sweep: {r: [1.0, 0.0]}\nfigure:")
    assert error.field == "sweep.r" and "law 'lqr'" in error.message


@pytest.mark.parametrize(
    ("old", "new", "field"),
    [
        ("Ts: 1.0e-3", "Ts: 0.5", "plant.Ts"),
        ("Ts: 1.0e-3", "Ts: 1.0e-300", "plant.Ts"),
        ("a: 78.4", "a: 1.0e+300", "plant.a"),
        ("b: 1.08", "b: 1.0e+200", "plant.b"),
        ("c: 198.0", "c: 1.0e+300", "plant.c"),
        ("n_samples: 50", "n_samples: 50\nu_bound: 1.0e+300", "u_bound"),
        ("figure:", "metrics: {band: {value: 50.0}}\nfigure:", "metrics.band.value"),
        ("figure:", "sweep: {Ts: [1.0e-3, 2.0]}\nfigure:", "sweep.Ts"),
        ("figure:", "sweep: {a: [1.0e+300]}\nfigure:", "sweep.a"),
    ],
)
def test_plant_constants_out_of_range_are_one_line(tmp_path, old, new, field):
    assert refused(tmp_path, old, new).field == field


@pytest.mark.parametrize(
    ("old", "new", "field", "needle"),
    [
        ('title: "values"', 'title: "val\\e[2Jues"', "title", "U+001B"),
        ('title: "values"', 'title: "bell\\a"', "title", "U+0007"),
        ("label: IOC", 'label: "I\\u0085OC"', "controllers[0].label", "U+0085"),
        ('title: "a figure"', 'title: "a $\\\\frac{$ figure"', "figure.title", "does not render"),
        ("label: LQR", 'label: "$x^$"', "controllers[1].label", "does not render"),
        ("setup: exploration", 'setup: exploration\ndescription: "a\\x1bb"', "description",
         "U+001B"),  # fmt: skip
    ],
)
def test_text_that_cannot_be_shown_is_one_line(tmp_path, old, new, field, needle):
    error = refused(tmp_path, old, new)
    assert error.field == field and needle in error.message


def test_text_that_renders_is_kept(tmp_path):
    text = SPEC.replace('title: "a figure"', 'title: "$x_1(0)$ = 76 deg, costs \\\\$5"')
    path = tmp_path / "values.yaml"
    path.write_text(text.replace("label: IOC", "label: IOC (Eq. 33)"), encoding="utf-8")
    spec = load_spec(path)
    assert spec.figure.title == "$x_1(0)$ = 76 deg, costs \\$5"


@pytest.mark.parametrize(
    ("old", "new", "field", "hint"),
    [
        ("n_samples: 50", "n_sample: 50", "n_sample", "did you mean 'n_samples'?"),
        ("law: lqr", "law: lqrr", "controllers[1].law", "did you mean 'lqr'?"),
        ("r: 1.0}", "rr: 1.0}", "controllers[1].params.rr", "did you mean 'r'?"),
        ("Ts: 1.0e-3", "TS: 1.0e-3", "plant.TS", "did you mean 'Ts'?"),
        ("figure:", "sweep: {u_bond: [5.0]}\nfigure:", "sweep.u_bond", "did you mean 'u_bound'?"),
    ],
)
def test_unknown_names_get_a_did_you_mean(tmp_path, old, new, field, hint):
    error = refused(tmp_path, old, new)
    assert error.field == field and hint in error.message


def test_every_law_declares_a_domain_holding_its_defaults():
    for name in controllers.names():
        law = controllers.get(name)
        assert set(law.domains) == set(law.defaults), name
        for key, value in law.defaults.items():
            assert law.param_problem(key, value) is None, (name, key)


# ----------------------------------------------------------------------------- property

numbers = st.one_of(
    st.floats(allow_nan=True, allow_infinity=True),
    st.integers(-(10**20), 10**20),
    st.sampled_from([0.0, -0.0, -1.0, 1e-300, 1e-9, 1e-7, 0.1, 0.5, math.pi, 1e12, 1e15, 1e300]),
)
texts = st.text(st.characters(codec="utf-8"), max_size=12) | st.sampled_from(
    ["IOC", "$x$", "$\\frac$", "a$b", " lead", "\x1b[0m"]
)


@st.composite
def specs(draw) -> dict:
    law = draw(st.sampled_from(controllers.names()))
    definition = controllers.get(law)
    params = draw(
        st.dictionaries(st.sampled_from(sorted(definition.defaults)), numbers, max_size=3)
    )
    plant = draw(st.dictionaries(st.sampled_from(["a", "b", "c", "Ts"]), numbers, max_size=2))
    keys = [*GLOBAL_KEYS[2:], *definition.defaults]
    sweep = draw(
        st.dictionaries(
            st.sampled_from(keys), st.lists(numbers, min_size=1, max_size=2), max_size=2
        )
    )
    return {
        "title": draw(texts),
        "setup": "exploration",
        "n_samples": 20,
        "plant": plant,
        "initial_state": {"x1": draw(numbers), "unit": "rad"},
        "u_bound": draw(st.none() | numbers),
        "controllers": [{"label": draw(texts), "law": law, "params": params}],
        "sweep": sweep,
        "figure": {"kind": "fig3", "title": draw(texts)},
    }


def _constants(spec: SimulationSpec) -> np.ndarray:
    """Every run's law constants ``P`` (the per-run numerics of ``prepare``)."""
    rows = []
    for c in spec.controllers:
        definition = controllers.get(c.law)
        for point in spec.grid(c):
            params = {**c.params, **{k: v for k, v in point.items() if k in definition.defaults}}
            plant = {k: point.get(k, getattr(spec.plant, k)) for k in ("a", "b", "Ts")}
            model = {k: np.array([v]) for k, v in plant.items()}
            p = definition.resolve_params(params, 1)
            rows.append(definition.pack(p, model, definition.resolve_options(c.options)))
    return np.concatenate(rows)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(specs())
def test_the_loader_accepts_or_gives_one_line_and_accepted_values_compute(data):
    try:
        spec = validate_spec(data, "prop.yaml")
    except SpecError as exc:
        message = str(exc)
        assert "\n" not in message and message.startswith("prop.yaml: ") and exc.field
        return
    assert isinstance(spec, SimulationSpec)
    assert np.all(np.isfinite(_constants(spec)))
