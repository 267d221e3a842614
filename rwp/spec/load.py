"""Load an experiment spec from YAML, safely, with one-line errors.

Every failure — unreadable file, YAML syntax, a YAML tag that would construct an object
(``!!python/object`` and friends are refused by the safe loader), a duplicate key, a field
that fails validation — raises :class:`SpecError`, whose message is one line:
``<file>: <field path> (line N): <message>``, the line given wherever the YAML has one.
"""

from __future__ import annotations

import re
from pathlib import Path
from typing import Any

import yaml
from pydantic import ValidationError

from rwp.spec.schema import SPEC_ADAPTER, AnalysisSpec, SimulationSpec, SpecFieldError

#: YAML 1.2 floats (``1e6``, ``5.0e6`` without a sign in the exponent), which PyYAML's
#: YAML 1.1 resolver would read as strings.
_FLOAT_12 = re.compile(
    r"""^(?:[-+]?(?:[0-9][0-9_]*)\.[0-9_]*(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9][0-9_]*)(?:[eE][-+]?[0-9]+)
    |\.[0-9_]+(?:[eE][-+]?[0-9]+)?
    |[-+]?\.(?:inf|Inf|INF)
    |\.(?:nan|NaN|NAN))$""",
    re.VERBOSE,
)

_UNION_TAGS = ("simulation", "analysis")
_SWEEP_TAGS = ("list", "linspace", "range")


class SpecError(ValueError):
    """A spec that cannot be used; ``str()`` is one line naming the file and the field."""

    def __reduce__(self):
        return (type(self), (self.path, self.field, self.message, self.line))

    def __init__(self, path: Path | str, field: str, message: str, line: int | None = None):
        self.path = str(path)
        self.field = field
        self.line = line
        self.message = " ".join(str(message).split())
        where = field or ""
        if line is not None:
            where = f"{where} (line {line})" if where else f"line {line}"
        super().__init__(
            f"{self.path}: {where}: {self.message}" if where else f"{self.path}: {self.message}"
        )


class SpecLoader(yaml.SafeLoader):
    """The safe loader, with YAML 1.2 floats and duplicate mapping keys refused."""

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                continue
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:
                raise yaml.constructor.ConstructorError(
                    None, None, f"unhashable mapping key {key!r}", key_node.start_mark
                ) from None
            if duplicate:
                raise yaml.constructor.ConstructorError(
                    None, None, f"duplicate key {key!r}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)


SpecLoader.add_implicit_resolver("tag:yaml.org,2002:float", _FLOAT_12, list("-+0123456789."))


def format_loc(loc: tuple[Any, ...]) -> str:
    """``("controllers", 0, "params", "q21")`` -> ``controllers[0].params.q21``."""
    out = ""
    for part in loc:
        if isinstance(part, int):
            out += f"[{part}]"
        else:
            out += f".{part}" if out else str(part)
    return out


def _clean_loc(loc: tuple[Any, ...]) -> tuple[Any, ...]:
    """Drop the tags pydantic inserts for tagged unions (spec kind, sweep form)."""
    parts = list(loc)
    if parts and parts[0] in _UNION_TAGS:
        parts = parts[1:]
    if len(parts) >= 3 and parts[0] == "sweep" and parts[2] in _SWEEP_TAGS:
        del parts[2]
    return tuple(parts)


def _node_line(root: yaml.Node | None, loc: tuple[Any, ...]) -> int | None:
    """1-based line of the deepest YAML node on the path ``loc`` (None if none)."""
    node = root
    line = None if node is None else node.start_mark.line + 1
    for part in loc:
        child = None
        if isinstance(node, yaml.MappingNode):
            for key_node, value_node in node.value:
                if isinstance(key_node, yaml.ScalarNode) and key_node.value == str(part):
                    child = value_node
                    break
        elif isinstance(node, yaml.SequenceNode) and isinstance(part, int):
            if 0 <= part < len(node.value):
                child = node.value[part]
        if child is None:
            break
        node = child
        line = node.start_mark.line + 1
    return line


def _short(value: Any, limit: int = 60) -> str:
    text = repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


def _message(error: dict[str, Any]) -> str:
    kind = error.get("type", "")
    if kind == "extra_forbidden":
        return "unknown field (see `rwp schema` for the allowed ones)"
    if kind == "missing":
        return "field required"
    message = str(error.get("msg", "invalid"))
    message = message.removeprefix("Value error, ").removeprefix("Assertion failed, ")
    if "input" in error and kind not in ("sweep_values", "spec_kind"):
        message += f", got {_short(error['input'])}"
    return message


def parse_yaml(text: str, path: Path | str) -> tuple[Any, yaml.Node | None]:
    """Parse with :class:`SpecLoader`; returns the data and the composed node tree."""
    try:
        data = yaml.load(text, Loader=SpecLoader)  # noqa: S506 - SpecLoader is a SafeLoader
        root = yaml.compose(text, Loader=SpecLoader)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = None if mark is None else mark.line + 1
        problem = exc.problem or exc.context or "invalid YAML"
        if "could not determine a constructor" in problem:
            tag = problem.split("tag", 1)[-1].strip(" '")
            problem = f"YAML tag {tag!r} is not allowed (only plain data is loaded)"
        raise SpecError(path, "", f"invalid YAML: {problem}", line) from None
    except yaml.YAMLError as exc:
        raise SpecError(path, "", f"invalid YAML: {exc}") from None
    return data, root


def validate_spec(data: Any, path: Path | str, root: yaml.Node | None = None):
    """Validate parsed YAML data as a spec; raises :class:`SpecError` (one line)."""
    path = Path(path)
    if data is None:
        raise SpecError(path, "", "the spec is empty")
    if not isinstance(data, dict):
        raise SpecError(
            path, "", f"top level must be a mapping of fields, got {type(data).__name__}"
        )
    for key in data:
        if not isinstance(key, str):
            raise SpecError(
                path, "spec", f"field names must be strings, got {key!r}", _node_line(root, ())
            )
    try:
        spec = SPEC_ADAPTER.validate_python(data)
    except ValidationError as exc:
        errors = exc.errors()
        first = errors[0]
        loc = _clean_loc(tuple(first["loc"]))
        field = format_loc(loc) or ("kind" if first.get("type") == "spec_kind" else "spec")
        message = _message(first)
        if len(errors) > 1:
            message += f" (and {len(errors) - 1} more)"
        raise SpecError(path, field, message, _node_line(root, loc)) from None
    except SpecFieldError as exc:
        raise SpecError(path, format_loc(exc.loc), exc.message, _node_line(root, exc.loc)) from None
    stem = path.stem
    if stem in spec.depends_on:
        raise SpecError(
            path,
            "depends_on",
            "an experiment cannot depend on itself",
            _node_line(root, ("depends_on",)),
        )
    if isinstance(spec, SimulationSpec) and spec.reconstructed_from is not None:
        if spec.reconstructed_from.experiment == stem:
            raise SpecError(
                path,
                "reconstructed_from.experiment",
                "an experiment cannot be reconstructed from itself",
                _node_line(root, ("reconstructed_from", "experiment")),
            )
    return spec


def load_spec(path: Path | str) -> SimulationSpec | AnalysisSpec:
    """Read, parse and validate one spec file.

    Raises
    ------
    SpecError
        On any failure, with a one-line message ``<file>: <field> (line N): <message>``.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except FileNotFoundError:
        raise SpecError(path, "", "file not found") from None
    except IsADirectoryError:
        raise SpecError(path, "", "is a directory, not a spec file") from None
    except UnicodeDecodeError as exc:
        raise SpecError(path, "", f"not UTF-8 text (byte {exc.start})") from None
    except OSError as exc:
        raise SpecError(path, "", f"cannot read: {exc.strerror or exc}") from None
    data, root = parse_yaml(text, path)
    return validate_spec(data, path, root)
