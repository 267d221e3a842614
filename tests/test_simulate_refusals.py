"""``rwp.sim.simulate`` refuses what the spec loader refuses, one clear exception each: a start
beyond one turn (degrees given as radians), a non-finite state, a law parameter outside its
domain (the registry's ``PARAM_DOMAINS``, NaN and inf included), an unknown law (with a
close-match hint)."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rwp import controllers, sim
from rwp.controllers.registry import MAX_GAIN, PARAM_DOMAINS
from rwp.model import MAX_ABS_X1
from rwp.registry import UnknownNameError
from rwp.spec.schema import MAX_ANGLE, ControllerSpec, controller_problem

BACKENDS = ["numpy", "numba"]
X0 = [[0.1, 0.0]]


@pytest.mark.parametrize("backend", BACKENDS)
@pytest.mark.parametrize("x1", [76.0, -7.0, MAX_ABS_X1 * (1 + 1e-12)])
def test_a_start_beyond_one_turn_is_refused(backend, x1):
    with pytest.raises(ValueError, match=r"beyond one turn.*deg2rad"):
        sim.simulate("ioc", [[x1, 0.0]], 50, backend=backend)
    with pytest.raises(ValueError, match=r"x0\[1, 0\]"):
        sim.simulate("ioc", [[0.1, 0.0], [x1, 0.0]], 50, backend=backend, output="metrics")
    with pytest.raises(ValueError, match="beyond one turn"):
        sim.simulate("ioc", [[x1, 0.0]], 50, method="zoh")
    with pytest.raises(ValueError, match="beyond one turn"):
        sim.runner("ioc", 50, backend=backend)(x1)


def test_one_turn_is_the_spec_loaders_limit_and_still_runs():
    assert MAX_ANGLE["rad"] == MAX_ABS_X1 == 2 * math.pi
    traj = sim.simulate("ioc", [[-MAX_ABS_X1, 0.0], [np.deg2rad(76.0), 0.0]], 50)
    assert traj.n_runs == 2


@pytest.mark.parametrize("bad", [np.nan, np.inf, -np.inf])
@pytest.mark.parametrize("column", [0, 1])
def test_a_non_finite_state_is_refused(bad, column):
    x0 = [[0.1, 0.0]]
    x0[0][column] = bad
    with pytest.raises(ValueError, match=rf"x0\[0, {column}\] = .* is not finite"):
        sim.simulate("ioc", x0, 50)
    with pytest.raises(ValueError, match="wheel_speed0 must be finite"):
        sim.simulate("ioc", X0, 50, wheel_speed0=bad)


def _outside(domain):
    """Values just outside a domain, and the non-finite ones."""
    out = [np.nan, np.inf, -np.inf]
    if domain.low > -MAX_GAIN:
        out.append(domain.low if domain.low_open else np.nextafter(domain.low, -np.inf))
    if domain.high < MAX_GAIN:
        out.append(domain.high if domain.high_open else np.nextafter(domain.high, np.inf))
    return out


CASES = [
    (law, key, value)
    for law, domains in PARAM_DOMAINS.items()
    for key, domain in domains.items()
    for value in _outside(domain)
]


@pytest.mark.parametrize(("law", "key", "value"), CASES)
def test_a_parameter_outside_its_domain_is_refused_as_the_spec_loader_refuses_it(law, key, value):
    # the spec loader refuses the same value, from the same domain object
    spec = ControllerSpec.model_construct(label="c", law=law, params={key: value}, options={})
    assert controller_problem(spec) is not None
    with pytest.raises(ValueError, match=rf"controller '{law}': {key} = .* outside its domain"):
        sim.simulate(law, X0, 20, params={key: value}, backend="numpy")
    # an array with one bad run names the run
    good = controllers.get(law).defaults[key]
    with pytest.raises(ValueError, match=r"\(run 1\)"):
        sim.simulate(law, [[0.1, 0.0]] * 3, 20, params={key: [good, value, good]},
                     backend="numpy", output="metrics")  # fmt: skip


@pytest.mark.parametrize("backend", BACKENDS)
def test_q22_minus_one_and_nan_are_refused(backend):
    for value in (-1.0, 0.0, np.nan):
        with pytest.raises(ValueError, match=r"q22 = .* outside its domain \(0, 1e\+20\]"):
            sim.simulate("ioc", X0, 50, params={"q22": value}, backend=backend)
        with pytest.raises(ValueError, match="q22"):
            sim.runner("ioc", 50, backend=backend)(0.1, q22=value)


@pytest.mark.parametrize(("name", "hint"), [("iocc", "ioc"), ("Lyapunov", "lyapunov"),
                                            ("ida_pbc", "idapbc"), ("qwerty", None)])  # fmt: skip
def test_an_unknown_law_names_the_known_ones_with_a_hint(name, hint):
    with pytest.raises(UnknownNameError) as info:
        sim.simulate(name, X0, 50)
    text = str(info.value)
    assert text.startswith(f"unknown controller {name!r}")
    assert text.endswith("known: " + ", ".join(controllers.names()))
    if hint is None:
        assert "did you mean" not in text
    else:
        assert f"(did you mean {hint!r}?)" in text
    assert isinstance(info.value, KeyError)  # a failed lookup, as before
    assert not text.startswith('"')  # the plain message, not KeyError's quoted repr
