"""Experiment specs: pydantic models of the YAML files in ``experiments/``.

Two kinds of spec, told apart by ``kind`` (default ``simulation``):

- :class:`SimulationSpec` — closed-loop runs of registered laws (``rwp.controllers``) on the
  discrete model eq. (4), optionally swept over a grid, measured by ``rwp.metrics``;
- :class:`AnalysisSpec` — a registered analysis (``rwp.analyses``) with its own ``config``.

Every model refuses unknown keys, numbers must be finite (``.nan``/``.inf`` are refused,
booleans and strings are not numbers), and every cross-field rule (controller laws and
their parameters, the sweep vocabulary, the grid size limit) is checked on validation.
A rule that fails after field validation raises :class:`SpecFieldError`, which carries the
field path; :func:`rwp.spec.load.load_spec` turns both kinds of failure into one line.
"""

from __future__ import annotations

import functools
import itertools
import math
import re
import unicodedata
from collections.abc import Iterable, Iterator, Mapping
from typing import Annotated, Any, Literal

import numpy as np
from pydantic import (
    AfterValidator,
    BaseModel,
    ConfigDict,
    Discriminator,
    Field,
    PlainValidator,
    Strict,
    Tag,
    TypeAdapter,
    ValidationError,
    WithJsonSchema,
    model_validator,
)

from rwp import controllers
from rwp.controllers.registry import Domain
from rwp.model import MAX_ABS_X1, PAPER_A, PAPER_B, PAPER_C, PAPER_TS
from rwp.registry import did_you_mean

#: Largest number of runs a simulation spec may expand to (all controllers, full grid).
MAX_RUNS = 2_000_000
#: Largest number of samples per run.
MAX_SAMPLES = 1_000_000

FiniteFloat = Annotated[float, Strict(), Field(allow_inf_nan=False)]
PositiveFloat = Annotated[float, Strict(), Field(allow_inf_nan=False, gt=0)]
#: Longest title, reading and label (characters): text is shown in figures and tables.
MAX_LINE = 300
#: Longest description (characters).
MAX_TEXT = 10_000
#: Largest initial angle magnitude: one turn (the pendulum's state is an angle), in each unit
#: (:data:`rwp.model.MAX_ABS_X1`, which ``rwp.sim.simulate`` enforces too).
MAX_ANGLE = {"deg": 360.0, "rad": MAX_ABS_X1}

#: Characters no text of a spec may hold: C0 and C1 controls and DEL (a terminal acts on
#: them; a figure cannot draw them). A description may break lines (newline, tab).
#: Nor the characters that change how the text around them shows without showing
#: themselves, which could make a title or label read otherwise on a terminal or in the
#: report: Unicode's format characters (category Cf: the bidi embeddings, overrides and
#: isolates U+202A-202E and U+2066-2069, zero-width spaces and joiners U+200B-200F, the
#: byte-order mark U+FEFF, ...) and the line and paragraph separators U+2028, U+2029. The
#: ranges are those of the Basic Multilingual Plane in Unicode 15 (they enter the JSON
#: Schema's patterns; a test checks them against this Python's ``unicodedata``); the
#: validator also asks ``unicodedata`` itself, which finds those beyond (U+E0001 ...).
_FORMAT = (
    "\u00ad\u0600-\u0605\u061c\u06dd\u070f\u0890\u0891\u08e2\u180e\u200b-\u200f"
    "\u2028-\u202e\u2060-\u2064\u2066-\u206f\ufeff\ufff9-\ufffb"
)
_FORMAT_CATEGORIES = frozenset({"Cf", "Zl", "Zp"})
_CONTROL = "\u0000-\u001f\u007f-\u009f" + _FORMAT
_CONTROL_RE = re.compile(f"[{_CONTROL}]")
_TEXT_CONTROL_RE = re.compile(f"[\u0000-\u0008\u000b-\u001f\u007f-\u009f{_FORMAT}]")


def _renders(text: str) -> str:
    """Refuse text a figure cannot draw: an even number of unescaped ``$`` makes matplotlib
    read it as mathtext, which must then parse (``\\$`` writes a dollar sign)."""
    if "$" not in text:
        return text
    from matplotlib import cbook
    from matplotlib.mathtext import MathTextParser

    if cbook.is_math_text(text):
        try:
            MathTextParser("path").parse(text)
        except (ValueError, RuntimeError, KeyError, IndexError) as exc:
            reason = " ".join(str(exc).split())[:80]
            raise ValueError(
                f"does not render in a figure (matplotlib reads $...$ as math: {reason}); "
                "write \\$ for a dollar sign"
            ) from None
    return text


def _printable(text: str, pattern: re.Pattern[str], allowed: str = "") -> str:
    """``text``, or a ValueError naming its first character matched by ``pattern`` or of a
    format category (:data:`_FORMAT_CATEGORIES`)."""
    match = pattern.search(text)
    at = match.start() if match else None
    if at is None and not text.isascii():
        at = next(
            (i for i, c in enumerate(text) if unicodedata.category(c) in _FORMAT_CATEGORIES),
            None,
        )
    if at is not None:
        char = text[at]
        kind, name = "control character", ""
        if unicodedata.category(char) != "Cc":
            kind, name = "invisible format character", f" ({unicodedata.name(char, '?')})"
        raise ValueError(
            f"contains the {kind} U+{ord(char):04X}{name} at position {at}; text must be "
            f"printable{allowed}"
        )
    return text


def _one_line(text: str) -> str:
    return _renders(_printable(text, _CONTROL_RE))


def _name(text: str) -> str:
    if not text or text != text.strip():
        raise ValueError("must be non-empty, without leading or trailing spaces")
    return _one_line(text)


def _text(text: str) -> str:
    return _printable(text, _TEXT_CONTROL_RE, " (newlines and tabs allowed)")


_NAME_PATTERN = f"^[^\\s{_CONTROL}]([^{_CONTROL}]*[^\\s{_CONTROL}])?$"
_LINE_PATTERN = f"^[^{_CONTROL}]*$"

Name = Annotated[
    str,
    Strict(),
    Field(min_length=1, max_length=MAX_LINE),
    AfterValidator(_name),
    WithJsonSchema(
        {"type": "string", "minLength": 1, "maxLength": MAX_LINE, "pattern": _NAME_PATTERN}
    ),
]
OneLine = Annotated[
    str,
    Strict(),
    Field(max_length=MAX_LINE),
    AfterValidator(_one_line),
    WithJsonSchema({"type": "string", "maxLength": MAX_LINE, "pattern": _LINE_PATTERN}),
]
Text = Annotated[
    str,
    Strict(),
    Field(max_length=MAX_TEXT),
    AfterValidator(_text),
    WithJsonSchema(
        {
            "type": "string",
            "maxLength": MAX_TEXT,
            "pattern": "^[^\\u0000-\\u0008\\u000b-\\u001f\\u007f-\\u009f]*$",
        }
    ),
]
Stem = Annotated[str, Strict(), Field(pattern=r"^[A-Za-z0-9][A-Za-z0-9_.-]*$")]


class SpecFieldError(Exception):
    """A spec rule failed after field validation; ``loc`` is the path to the field.

    Deliberately not a ``ValueError``: pydantic lets it pass through unchanged, so the field
    path survives.
    """

    def __init__(self, loc: tuple[str | int, ...], message: str) -> None:
        super().__init__(message)
        self.loc = loc
        self.message = message


class _Strict(BaseModel):
    model_config = ConfigDict(extra="forbid", frozen=True)


# ----------------------------------------------------------------------------- plant, state


#: Physically sensible ranges of the plant constants of eq. (2) and of the sampling time of
#: eq. (3): a, b, c from about 1/100 of the paper's (a = 78.4 1/s^2, b = 1.08, c = 198) to
#: about 100 times; Ts from 1 us to 0.1 s (the Euler model eq. (4) no longer follows eq. (2)
#: once Ts sqrt(a) nears 1, 0.11 s here).
PLANT_RANGES: dict[str, Domain] = {
    "a": Domain(1.0e-2, 1.0e4, why="the gravity term a = m g l / J, 1/s^2"),
    "b": Domain(1.0e-3, 1.0e3, why="the input gain b"),
    "c": Domain(1.0e-3, 1.0e5, why="the wheel's input gain c"),
    "Ts": Domain(1.0e-6, 0.1, why="a sampling time from 1 us to 0.1 s"),
}
#: Ranges of every run-wide sweep/override key with a number.
GLOBAL_RANGES: dict[str, Domain] = {
    **PLANT_RANGES,
    "u_bound": Domain(0.0, 1.0e6, low_open=True, why="a bound |u| <= U with U > 0"),
    "band_value": Domain(0.0, 1.0, low_open=True, why="a settling band > 0"),
}


def _bounded(key: str) -> Any:
    d = GLOBAL_RANGES[key]
    if d.low_open:
        return Annotated[float, Strict(), Field(allow_inf_nan=False, gt=d.low, le=d.high)]
    return Annotated[float, Strict(), Field(allow_inf_nan=False, ge=d.low, le=d.high)]


def range_problem(key: str, value: float) -> str | None:
    """Why ``value`` is outside the range of the run-wide key ``key``, or None."""
    domain = GLOBAL_RANGES.get(key)
    return None if domain is None else domain.problem(key, value)


class PlantSpec(_Strict):
    """Plant constants of eq. (2) and the sampling time of eq. (3); defaults are the paper's.

    Each lies in its :data:`PLANT_RANGES`."""

    a: _bounded("a") = PAPER_A  # type: ignore[valid-type]
    b: _bounded("b") = PAPER_B  # type: ignore[valid-type]
    c: _bounded("c") = PAPER_C  # type: ignore[valid-type]
    Ts: _bounded("Ts") = PAPER_TS  # type: ignore[valid-type]


class InitialState(_Strict):
    """``x(0) = (x1, x2)``; ``unit`` (required) applies to x1 and to x2 per second."""

    x1: FiniteFloat
    x2: FiniteFloat = 0.0
    unit: Literal["deg", "rad"]

    def to_rad(self, value: float) -> float:
        """A value in this spec's unit, in rad (or rad/s).

        Degrees convert as Appendix 1, line 6 does, ``value * pi / 180`` (in that order, so
        the result is bit-identical to the MATLAB script's).
        """
        return value * math.pi / 180 if self.unit == "deg" else float(value)


def initial_value_problem(name: str, value: float, unit: str) -> str | None:
    """Why ``value`` (in ``unit``) cannot be the initial ``x1`` or ``x2``, or None.

    The value must stay finite once converted to rad (``1e308`` degrees overflows), and an
    angle ``x1`` must lie within one turn, :data:`MAX_ANGLE`.
    """
    converted = value * math.pi / 180 if unit == "deg" else float(value)
    if not math.isfinite(converted):
        return f"{value!r} {unit} is not finite in rad"
    if name == "x1" and abs(value) > MAX_ANGLE[unit]:
        return f"{value!r} {unit} is beyond one turn (|x1| <= {MAX_ANGLE[unit]:g} {unit})"
    return None


class ControllerSpec(_Strict):
    """One controller of the comparison: a registered law with parameters and options."""

    label: Name
    law: Name
    params: dict[Name, FiniteFloat] = Field(default_factory=dict)
    options: dict[Name, Annotated[str, Strict()]] = Field(default_factory=dict)


# ----------------------------------------------------------------------------- sweeps


def _sweep_scalar(value: Any) -> float | str | None:
    """A list entry of a sweep: a finite number, a string (an option value) or null."""
    if value is None or isinstance(value, str):
        return value
    if isinstance(value, bool) or not isinstance(value, int | float):
        raise ValueError("a sweep value must be a number, a string or null")
    if not math.isfinite(value):
        raise ValueError("a sweep value must be finite (use null for an unsaturated u_bound)")
    return float(value)


SweepScalar = Annotated[
    float | str | None,
    PlainValidator(_sweep_scalar),
    WithJsonSchema({"anyOf": [{"type": "number"}, {"type": "string"}, {"type": "null"}]}),
]


class Linspace(_Strict):
    """``num`` evenly spaced values from ``start`` to ``stop`` inclusive (``numpy.linspace``)."""

    start: FiniteFloat
    stop: FiniteFloat
    num: Annotated[int, Strict(), Field(ge=1, le=MAX_RUNS)]

    @model_validator(mode="after")
    def _finite(self) -> Linspace:
        with np.errstate(all="ignore"):
            finite = np.isfinite(np.linspace(self.start, self.stop, self.num)).all()
        if not finite:
            raise ValueError("the values overflow to infinity (stop - start is too large)")
        return self

    def size(self) -> int:
        return self.num

    def values(self) -> list[float]:
        return [float(v) for v in np.linspace(self.start, self.stop, self.num)]


class StepRange(_Strict):
    """``start, start + step, ...`` up to ``stop`` inclusive (within 1e-9 of a step)."""

    start: FiniteFloat
    stop: FiniteFloat
    step: PositiveFloat

    @model_validator(mode="after")
    def _ordered(self) -> StepRange:
        if self.stop < self.start:
            raise ValueError("stop must not be below start")
        if (self.stop - self.start) / self.step >= MAX_RUNS:
            raise ValueError(f"more than {MAX_RUNS} values")
        return self

    def size(self) -> int:
        return int(math.floor((self.stop - self.start) / self.step + 1e-9)) + 1

    def values(self) -> list[float]:
        return [self.start + i * self.step for i in range(self.size())]


def _sweep_tag(value: Any) -> str | None:
    """The tag of a sweep entry: raw (a list or a mapping, when validating) or validated (a
    model, when serialising)."""
    if isinstance(value, list):
        return "list"
    if isinstance(value, StepRange):
        return "range"
    if isinstance(value, Linspace):
        return "linspace"
    if isinstance(value, Mapping):
        return "range" if "step" in value else "linspace"
    return None


SweepValues = Annotated[
    Annotated[list[SweepScalar], Tag("list"), Field(min_length=1, max_length=MAX_RUNS)]
    | Annotated[Linspace, Tag("linspace")]
    | Annotated[StepRange, Tag("range")],
    Discriminator(
        _sweep_tag,
        custom_error_type="sweep_values",
        custom_error_message=(
            "a sweep is a non-empty list, {start, stop, num} or {start, stop, step}"
        ),
    ),
]


def sweep_values(values: list[float | str | None] | Linspace | StepRange) -> list[Any]:
    """The explicit list of values of one sweep entry."""
    return list(values) if isinstance(values, list) else values.values()


def sweep_size(values: list[float | str | None] | Linspace | StepRange) -> int:
    """Number of values of one sweep entry, without expanding ranges."""
    return len(values) if isinstance(values, list) else values.size()


# ----------------------------------------------------------------------------- metrics etc.


class BandSpec(_Strict):
    """A settling band (``rwp.metrics.Band``): relative to a reference magnitude, or in rad."""

    kind: Literal["relative", "absolute"] = "relative"
    value: _bounded("band_value") = 0.02  # type: ignore[valid-type]


class MetricsSpec(_Strict):
    """Band on x1 (relative to |x1(0)|) and on x2 (relative to max |x2|)."""

    band: BandSpec = Field(default_factory=BandSpec)
    x2_band: BandSpec = Field(default_factory=BandSpec)


class ReferenceSpec(_Strict):
    """Continuous-time reference (``rwp.sim.reference``): on/off and solver tolerances."""

    enabled: Annotated[bool, Strict()] = False
    rtol: PositiveFloat = 1.0e-10
    atol: PositiveFloat = 1.0e-12


class FigureSpec(_Strict):
    """Which figure of the paper's form to draw for this experiment."""

    kind: Literal["fig2", "fig3", "none"] = "none"
    title: OneLine = ""


#: The figure file formats rwp writes, in this order; PNG is always written (the report
#: embeds it).
FIGURE_FORMATS = ("png", "svg", "pdf")


def figure_formats(*asked: Iterable[str]) -> tuple[str, ...]:
    """PNG and every format of ``asked``, in :data:`FIGURE_FORMATS` order."""
    wanted = {"png", *(f for group in asked for f in group)}
    return tuple(f for f in FIGURE_FORMATS if f in wanted)


class FigureOutputsSpec(_Strict):
    """Figure formats: ``formats`` (PNG always, SVG and PDF where listed; the command
    line's ``--formats`` adds to them); ``svg: true`` is the older spelling of listing
    ``svg``."""

    formats: Annotated[list[Literal["png", "svg", "pdf"]], Field(min_length=1)] = Field(
        default_factory=lambda: ["png"]
    )
    svg: Annotated[bool, Strict()] = False

    def figure_formats(self) -> tuple[str, ...]:
        """The formats each figure is written in (:func:`figure_formats`)."""
        return figure_formats(self.formats, ["svg"] if self.svg else [])


class OutputsSpec(FigureOutputsSpec):
    """What to keep besides ``metrics.csv``, and the figure formats."""

    trajectories: Annotated[bool, Strict()] = True


class ReconstructedFrom(_Strict):
    """Take override values from row ``rank`` of ``results/<experiment>/ranked.csv``.

    ``apply`` maps a sweep/override key (see :data:`GLOBAL_KEYS`) to a column of that table.
    """

    experiment: Stem
    rank: Annotated[int, Strict(), Field(ge=1)] = 1
    apply: Annotated[dict[Name, Name], Field(min_length=1)]


# ----------------------------------------------------------------------------- vocabulary

#: Sweep/override keys that act on the whole run rather than on a controller.
GLOBAL_KEYS = ("x1_0", "x2_0", "u_bound", "a", "b", "c", "Ts", "band_value")
#: Keys whose values must be positive.
POSITIVE_KEYS = ("u_bound", "a", "b", "c", "Ts", "band_value")


def param_names() -> list[str]:
    """Every numeric parameter of every registered law."""
    return sorted({p for name in controllers.names() for p in controllers.get(name).defaults})


def option_names() -> list[str]:
    """Every categorical option of every registered law."""
    return sorted({o for name in controllers.names() for o in controllers.get(name).options})


def vocabulary() -> list[str]:
    """All sweep/override keys: global keys, law parameters and law options."""
    return [*GLOBAL_KEYS, *param_names(), *option_names()]


def key_applies(key: str, law: str) -> bool:
    """Whether a sweep/override key acts on a run of this law."""
    if key in GLOBAL_KEYS:
        return True
    definition = controllers.get(law)
    return key in definition.defaults or key in definition.options


def check_key_values(key: str, values: list[Any], laws: list[str]) -> str | None:
    """Message if ``values`` are not valid for ``key`` on the given laws, else None.

    Values must be of the key's kind (numbers, or option strings), lie in the range of a
    run-wide key (:data:`GLOBAL_RANGES`) and in the domain of a law's parameter (the
    registry's ``domains``) on every law of ``laws`` that has it.
    """
    if key not in vocabulary():
        return (
            f"unknown key {key!r}{did_you_mean(key, vocabulary())}; "
            f"allowed: {', '.join(vocabulary())}"
        )
    if key not in GLOBAL_KEYS and not any(key_applies(key, law) for law in laws):
        return f"no controller of this spec has {key!r}"
    if key in option_names():
        for value in values:
            if not isinstance(value, str):
                return f"option values must be strings, got {value!r}"
            for law in laws:
                allowed = controllers.get(law).options.get(key)
                if allowed is not None and value not in allowed:
                    return f"{value!r} is not an option of law {law!r}; allowed: {list(allowed)}"
        return None
    for value in values:
        if value is None and key == "u_bound":
            continue
        if not isinstance(value, float | int) or isinstance(value, bool):
            return f"values must be numbers, got {value!r}"
        if not math.isfinite(value):
            return f"values must be finite, got {value!r}"
        if key in POSITIVE_KEYS and value <= 0:
            return f"values must be positive, got {value!r}"
        problem = range_problem(key, value)
        if problem:
            return problem
        for law in laws:
            definition = controllers.get(law) if law in controllers.names() else None
            if definition is not None and key in definition.defaults:
                problem = definition.param_problem(key, value)
                if problem:
                    return f"{problem} for law {law!r}"
    return None


def controller_problem(c: ControllerSpec) -> tuple[tuple[str, ...], str] | None:
    """The first problem of a controller against the law registry, or None: the law is
    registered, each parameter is the law's and lies in its domain, each option is the
    law's and takes an allowed value. Returns ``(field path within the controller, message)``
    (for analyses whose configs hold controllers, too)."""
    if c.law not in controllers.names():
        return ("law",), (
            f"unknown law {c.law!r}{did_you_mean(c.law, controllers.names())}; "
            f"known: {', '.join(controllers.names())}"
        )
    definition = controllers.get(c.law)
    for key, value in c.params.items():
        if key not in definition.defaults:
            return ("params", key), (
                f"law {c.law!r} has no parameter {key!r}{did_you_mean(key, definition.defaults)}; "
                f"allowed: {', '.join(definition.defaults) or 'none'}"
            )
        problem = definition.param_problem(key, value)
        if problem:
            return ("params", key), problem
    for key, choice in c.options.items():
        allowed = definition.options.get(key)
        if allowed is None:
            return ("options", key), (
                f"law {c.law!r} has no option {key!r}{did_you_mean(key, definition.options)}; "
                f"allowed: {', '.join(definition.options) or 'none'}"
            )
        if choice not in allowed:
            return ("options", key), (
                f"{choice!r} not allowed{did_you_mean(choice, allowed)}; "
                f"allowed: {', '.join(allowed)}"
            )
    return None


def _lqr_problem(params: Mapping[str, float], plant: Mapping[str, float]) -> str | None:
    """Whether the LQR gain (``control.dlqr``, :func:`rwp.controllers.lqr.lqr_gain`) exists
    and is finite for these weights on this plant: weights far apart (q/r beyond about
    1e10 for a weak input) leave the Riccati equation without a computable solution."""
    return _lqr_problem_of(
        plant["a"], plant["b"], plant["Ts"], params["q1"], params["q2"], params["r"]
    )


@functools.lru_cache(maxsize=1024)
def _lqr_problem_of(a: float, b: float, ts: float, q1: float, q2: float, r: float) -> str | None:
    """:func:`_lqr_problem` of plain numbers, remembered per process: the same weights and
    plant recur in every spec and every load of one (a pure function of six numbers whose
    answer, a message or None, is immutable)."""
    import warnings

    from rwp.controllers.lqr import lqr_gain

    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            gain = lqr_gain(a, b, ts, q1, q2, r)
    except (ValueError, ArithmeticError, np.linalg.LinAlgError) as exc:
        reason = " ".join(str(exc).split())[:100]
        return f"the LQR gain cannot be computed for these weights and plant ({reason})"
    if not np.all(np.isfinite(gain)):
        return "the LQR gain is not finite for these weights and plant"
    return None


#: Checks of a law's design beyond its parameters' domains: law -> check(params, plant)
#: giving a message, or None (run once per distinct parameters and plant of the grid).
LAW_CHECKS: dict[str, Any] = {"lqr": _lqr_problem}


# ----------------------------------------------------------------------------- the specs


class SimulationSpec(_Strict):
    """A simulation experiment: controllers x sweep grid, one row of metrics per run."""

    kind: Literal["simulation"] = "simulation"
    title: Annotated[OneLine, Field(min_length=1)]
    setup: Literal["as_printed", "reading", "reconstructed", "exploration"]
    reading: OneLine = ""
    description: Text = ""
    depends_on: list[Stem] = Field(default_factory=list)
    plant: PlantSpec = Field(default_factory=PlantSpec)
    n_samples: Annotated[int, Strict(), Field(ge=2, le=MAX_SAMPLES)] = 1000
    initial_state: InitialState
    u_bound: _bounded("u_bound") | None = 10.0  # type: ignore[valid-type]
    controllers: Annotated[list[ControllerSpec], Field(min_length=1)]
    sweep: dict[Name, SweepValues] = Field(default_factory=dict)
    metrics: MetricsSpec = Field(default_factory=MetricsSpec)
    reference: ReferenceSpec = Field(default_factory=ReferenceSpec)
    figure: FigureSpec = Field(default_factory=FigureSpec)
    outputs: OutputsSpec = Field(default_factory=OutputsSpec)
    reconstructed_from: ReconstructedFrom | None = None

    @model_validator(mode="after")
    def _cross_field_rules(self) -> SimulationSpec:
        if self.setup == "reading" and not self.reading.strip():
            raise SpecFieldError(("reading",), "a 'reading' setup needs a one-line reading")
        self._check_controllers()
        state = self.initial_state
        for name in ("x1", "x2"):
            message = initial_value_problem(name, getattr(state, name), state.unit)
            if message:
                raise SpecFieldError(("initial_state", name), message)
        laws = [c.law for c in self.controllers]
        for key, values in self.sweep.items():
            message = check_key_values(key, _values_to_check(values), laws)
            if message is None and key in ("x1_0", "x2_0"):
                message = next(
                    filter(
                        None,
                        (
                            initial_value_problem(key[:2], v, self.initial_state.unit)
                            for v in sweep_values(values)
                        ),
                    ),
                    None,
                )
            if message:
                raise SpecFieldError(("sweep", key), message)
        if self.reconstructed_from is not None:
            for key in self.reconstructed_from.apply:
                if key not in vocabulary():
                    raise SpecFieldError(
                        ("reconstructed_from", "apply", key),
                        f"unknown key {key!r}{did_you_mean(key, vocabulary())}; "
                        f"allowed: {', '.join(vocabulary())}",
                    )
                if key not in GLOBAL_KEYS and not any(key_applies(key, law) for law in laws):
                    raise SpecFieldError(
                        ("reconstructed_from", "apply", key), f"no controller has {key!r}"
                    )
        total = sum(self.grid_size(c) for c in self.controllers)
        if total > MAX_RUNS:
            raise SpecFieldError(
                ("sweep",), f"the grid expands to {total} runs, above the limit of {MAX_RUNS}"
            )
        self._check_law_constants()
        return self

    def _check_law_constants(self) -> None:
        """Run each law's design check (:data:`LAW_CHECKS`) once per distinct set of its
        parameters and plant constants over the grid."""
        for i, c in enumerate(self.controllers):
            check = LAW_CHECKS.get(c.law)
            if check is None:
                continue
            definition = controllers.get(c.law)
            seen: set[tuple[float, ...]] = set()
            for point in self.grid(c):
                params = {**definition.defaults, **c.params}
                params.update({k: v for k, v in point.items() if k in definition.defaults})
                plant = {k: point.get(k, getattr(self.plant, k)) for k in ("a", "b", "Ts")}
                key = (*params.values(), *plant.values())
                if key in seen:
                    continue
                seen.add(key)
                message = check(params, plant)
                if message:
                    raise SpecFieldError(("controllers", i, "params"), message)

    def _check_controllers(self) -> None:
        seen: set[str] = set()
        for i, c in enumerate(self.controllers):
            if c.label in seen:
                raise SpecFieldError(("controllers", i, "label"), f"duplicate label {c.label!r}")
            seen.add(c.label)
            problem = controller_problem(c)
            if problem is not None:
                raise SpecFieldError(("controllers", i, *problem[0]), problem[1])

    def grid_keys(self, controller: ControllerSpec) -> list[str]:
        """Sweep keys that act on this controller, in spec order."""
        return [k for k in self.sweep if key_applies(k, controller.law)]

    def grid_size(self, controller: ControllerSpec) -> int:
        """Number of runs of this controller (product of its applicable sweep sizes)."""
        return math.prod(sweep_size(self.sweep[k]) for k in self.grid_keys(controller))

    def n_runs(self) -> int:
        """Total number of runs of the spec."""
        return sum(self.grid_size(c) for c in self.controllers)

    def grid(self, controller: ControllerSpec) -> Iterator[dict[str, Any]]:
        """The grid points of one controller: dicts ``key -> value`` (cartesian product).

        The first sweep key varies slowest, as in :func:`itertools.product`.
        """
        keys = self.grid_keys(controller)
        for combo in itertools.product(*(sweep_values(self.sweep[k]) for k in keys)):
            yield dict(zip(keys, combo, strict=True))


def _values_to_check(values: list[Any] | Linspace | StepRange) -> list[Any]:
    """Values to check: ranges are numeric by construction, so only their ends are checked."""
    if isinstance(values, list):
        return values
    return [values.start, values.stop]


class AnalysisSpec(_Strict):
    """An analysis experiment: a registered analysis and its config (validated by it)."""

    kind: Literal["analysis"]
    analysis: Name
    title: Annotated[OneLine, Field(min_length=1)]
    description: Text = ""
    depends_on: list[Stem] = Field(default_factory=list)
    config: dict[Name, Any] = Field(default_factory=dict)
    outputs: FigureOutputsSpec = Field(default_factory=FigureOutputsSpec)

    @model_validator(mode="after")
    def _config_valid(self) -> AnalysisSpec:
        self.parsed_config()
        return self

    def parsed_config(self) -> BaseModel:
        """The config validated by the analysis's own model (``rwp.analyses``)."""
        from rwp import analyses

        if self.analysis not in analyses.names():
            raise SpecFieldError(
                ("analysis",),
                f"unknown analysis {self.analysis!r}"
                f"{did_you_mean(self.analysis, analyses.names())}; "
                f"known: {', '.join(analyses.names())}",
            )
        model = analyses.get(self.analysis).config_model
        try:
            return model.model_validate(self.config)
        except ValidationError as exc:
            first = exc.errors()[0]
            message = str(first["msg"]).removeprefix("Value error, ")
            if first.get("type") == "extra_forbidden":
                message = "unknown field" + did_you_mean(
                    first["loc"][-1], _fields_at(model, tuple(first["loc"][:-1]))
                )
            raise SpecFieldError(("config", *first["loc"]), message) from None


def _fields_at(model: type[BaseModel], loc: tuple[Any, ...]) -> list[str]:
    """The field names of ``model`` (or of its sub-model at ``loc``)."""
    from rwp.spec.schema_keys import keys_at

    try:
        return keys_at(model.model_json_schema(), loc)
    except Exception:  # noqa: BLE001 - a model without a JSON Schema gets no suggestion
        return []


def _kind(value: Any) -> str | None:
    kind = (
        value.get("kind", "simulation")
        if isinstance(value, Mapping)
        else getattr(value, "kind", None)
    )
    return kind if kind in ("simulation", "analysis") else None


Spec = Annotated[
    Annotated[SimulationSpec, Tag("simulation")] | Annotated[AnalysisSpec, Tag("analysis")],
    Discriminator(
        _kind,
        custom_error_type="spec_kind",
        custom_error_message="kind must be 'simulation' (the default) or 'analysis'",
    ),
]

SPEC_ADAPTER: TypeAdapter[SimulationSpec | AnalysisSpec] = TypeAdapter(Spec)
