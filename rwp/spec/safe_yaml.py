"""Read a YAML data file safely, in bounded time and memory, with YAML 1.2 meanings.

Every YAML file rwp reads (experiment specs, ``claims.yaml``, ``deviations.yaml``) goes
through :func:`load_yaml_file`. PyYAML is the parser; on top of its safe loader this module
adds what PyYAML does not offer:

- **Only regular text files**: a named pipe, a device or a folder is refused before it is
  opened (opening a pipe would wait forever); so is a file over :data:`MAX_BYTES`, a file with
  NUL bytes (binary) and one that is not UTF-8.
- **YAML 1.2 core schema** instead of PyYAML's YAML 1.1 resolution: ``true``/``false`` only
  are booleans, ``1e6`` is a float. A plain scalar that YAML 1.1 and 1.2 read differently is
  refused with a message saying how to write it: ``yes``/``no``/``on``/``off`` (booleans in
  1.1, strings in 1.2), integers with a leading zero (``076`` is 62 in 1.1, 76 in 1.2),
  binary ``0b101``, sexagesimal ``1:30`` and digits grouped with ``_``.
- **Bounded structure**: aliases may not expand to more than :data:`MAX_NODES` values (a
  few hundred bytes of nested aliases expand to gigabytes; the size is counted on the node
  graph, without expanding it) nor refer to themselves; at most :data:`MAX_DEPTH` levels of
  nesting (deeper input would exhaust the recursion of the composer); scalars of at most
  :data:`MAX_SCALAR_CHARS` characters and integers of at most :data:`MAX_INT_DIGITS` digits.
- **No duplicate mapping keys** (the second would silently win).
- **Parsed once per process**: the pure-Python parser costs about 15 ms a spec and the same
  few dozen files are read hundreds of times in a reproduce, so each distinct text is parsed
  once (:func:`_parse_once`, keyed by the text itself: a changed file is a new text) and every
  caller gets its own deep copy of the data and a shared, read-only node tree.

Errors are :class:`SpecError`, one line ``<file>: <field> (line N): <message>``, built from
bounded previews of the offending text (:func:`preview`), never from a rendered value.
"""

from __future__ import annotations

import copy
import functools
import os
import re
import reprlib
import stat
from collections.abc import Callable
from pathlib import Path
from typing import Any

import yaml

#: Largest YAML file read, in bytes (the largest committed spec is about 4 kB).
MAX_BYTES = 1_000_000
#: Deepest nesting of mappings and sequences (committed files use 4).
MAX_DEPTH = 40
#: Most nodes (scalars, mappings, sequences) in one file.
MAX_NODES = 200_000
#: Longest scalar, in characters (the longest committed text is about 1500).
MAX_SCALAR_CHARS = 20_000
#: Most digits of an integer (the spec's largest counts have 7).
MAX_INT_DIGITS = 30


class SpecError(ValueError):
    """An input file that cannot be used; ``str()`` is one line naming the file and field."""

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


class UnsafeYamlError(yaml.MarkedYAMLError):
    """A YAML construct refused by :class:`SafeLoader12` (alias, depth, ambiguous literal)."""


_PREVIEW = reprlib.Repr()
_PREVIEW.maxstring = 60
_PREVIEW.maxother = 60
_PREVIEW.maxlist = _PREVIEW.maxtuple = _PREVIEW.maxdict = _PREVIEW.maxset = 4
_PREVIEW.maxlevel = 2
_PREVIEW.maxlong = 40


def preview(value: Any, limit: int = 60) -> str:
    """A short ``repr`` of ``value`` built in bounded time and memory (never the whole)."""
    text = _PREVIEW.repr(value)
    return text if len(text) <= limit else text[: limit - 3] + "..."


_CORE_RESOLVERS: list[tuple[str, re.Pattern[str], str]] = [
    ("tag:yaml.org,2002:bool", re.compile(r"^(?:true|True|TRUE|false|False|FALSE)$"), "tTfF"),
    ("tag:yaml.org,2002:null", re.compile(r"^(?:~|null|Null|NULL|)$"), "~nN"),
    ("tag:yaml.org,2002:int", re.compile(r"^(?:[-+]?(?:0|[1-9][0-9]*)|0o[0-7]+|0x[0-9a-fA-F]+)$"),
     "-+0123456789"),
    (
        "tag:yaml.org,2002:float",
        re.compile(
            r"^(?:[-+]?(?:\.[0-9]+|[0-9]+(?:\.[0-9]*)?)(?:[eE][-+]?[0-9]+)?"
            r"|[-+]?\.(?:inf|Inf|INF)|\.(?:nan|NaN|NAN))$"
        ),
        "-+0123456789.",
    ),
]

_AMBIGUOUS_TAG = "tag:rwp,2026:ambiguous"
#: Plain scalars that YAML 1.1 (PyYAML's default) and YAML 1.2 read differently.
_AMBIGUOUS = re.compile(
    r"""^(?:yes|Yes|YES|no|No|NO|on|On|ON|off|Off|OFF
    |[-+]?0[0-9_]+
    |[-+]?0b[0-1_]+
    |[-+]?[0-9][0-9_]*(?::[0-5]?[0-9])+(?:\.[0-9_]*)?
    |[-+]?[0-9][0-9]*_[0-9_]*(?:\.[0-9_]*)?(?:[eE][-+]?[0-9]+)?
    |[-+]?(?:[0-9]+)?\.[0-9]*_[0-9_]*)$""",
    re.VERBOSE,
)


def _ambiguous_message(text: str) -> str:
    if text.lower() in ("yes", "no", "on", "off"):
        return (
            f"{text!r} is a boolean in YAML 1.1 but a string in YAML 1.2; "
            "write true or false, or quote it"
        )
    if re.match(r"^[-+]?0[0-9]", text):
        digits = text.lstrip("+-").lstrip("0") or "0"
        return (
            f"{text!r}: a number with a leading zero is octal in YAML 1.1 and decimal in "
            f"YAML 1.2; write {digits!r} (decimal) or quote it"
        )
    return (
        f"{text!r} is a number in YAML 1.1 but a string in YAML 1.2; write plain decimal "
        "digits, or quote it"
    )


class SafeLoader12(yaml.SafeLoader):
    """PyYAML's safe loader with the YAML 1.2 core schema and the bounds of this module."""

    yaml_implicit_resolvers: dict[Any, Any] = {}

    def __init__(self, stream: str) -> None:
        super().__init__(stream)
        self._depth = 0
        self._nodes = 0

    def compose_node(self, parent: Any, index: Any) -> Any:
        event = self.peek_event()
        self._nodes += 1
        if self._nodes > MAX_NODES:
            raise UnsafeYamlError(
                None, None, f"more than {MAX_NODES} values in one file", event.start_mark
            )
        if isinstance(event, yaml.ScalarEvent) and len(event.value) > MAX_SCALAR_CHARS:
            raise UnsafeYamlError(
                None,
                None,
                f"a text of {len(event.value)} characters (at most {MAX_SCALAR_CHARS})",
                event.start_mark,  # type: ignore[arg-type]  # the C loader's Mark
            )
        if isinstance(event, yaml.CollectionStartEvent):
            self._depth += 1
            if self._depth > MAX_DEPTH:
                raise UnsafeYamlError(
                    None,
                    None,
                    f"nested more than {MAX_DEPTH} levels deep",
                    event.start_mark,  # type: ignore[arg-type]  # the C loader's Mark
                )
            try:
                return super().compose_node(parent, index)
            finally:
                self._depth -= 1
        return super().compose_node(parent, index)

    def check_expansion(self, root: yaml.Node) -> None:
        """Refuse a tree whose aliases expand beyond :data:`MAX_NODES` values or
        :data:`MAX_DEPTH` levels, or refer to themselves (counted without expanding)."""
        sizes: dict[int, tuple[int, int]] = {}
        open_nodes: set[int] = set()

        def measure(node: yaml.Node) -> tuple[int, int]:
            key = id(node)
            if key in sizes:
                return sizes[key]
            if key in open_nodes:
                raise UnsafeYamlError(
                    None, None, "an alias refers to the value that contains it", node.start_mark
                )
            if isinstance(node, yaml.ScalarNode):
                return 1, 0
            open_nodes.add(key)
            children = node.value if isinstance(node, yaml.SequenceNode) else [
                child for pair in node.value for child in pair
            ]
            size, depth = 1, 1
            for child in children:
                child_size, child_depth = measure(child)
                size, depth = size + child_size, max(depth, child_depth + 1)
                if size > MAX_NODES or depth > MAX_DEPTH:
                    raise UnsafeYamlError(
                        None,
                        None,
                        f"aliases expand to more than {MAX_NODES} values or "
                        f"{MAX_DEPTH} levels",
                        child.start_mark,
                    )
            open_nodes.discard(key)
            sizes[key] = (size, depth)
            return size, depth

        measure(root)

    def construct_mapping(self, node: yaml.MappingNode, deep: bool = False) -> dict[Any, Any]:
        seen: set[Any] = set()
        for key_node, _ in node.value:
            if key_node.tag == "tag:yaml.org,2002:merge":
                raise UnsafeYamlError(
                    None, None, "merge keys (<<) are not allowed", key_node.start_mark
                )
            key = self.construct_object(key_node, deep=True)
            try:
                duplicate = key in seen
            except TypeError:
                raise UnsafeYamlError(
                    None, None, f"unhashable mapping key {preview(key)}", key_node.start_mark
                ) from None
            if duplicate:
                raise UnsafeYamlError(
                    None, None, f"duplicate key {preview(key)}", key_node.start_mark
                )
            seen.add(key)
        return super().construct_mapping(node, deep=deep)

    def construct_yaml_int(self, node: yaml.ScalarNode) -> int:
        text = str(node.value).replace("_", "")
        digits = text.lstrip("+-")
        if len(digits) > MAX_INT_DIGITS:
            raise UnsafeYamlError(
                None,
                None,
                f"an integer of {len(digits)} digits (at most {MAX_INT_DIGITS})",
                node.start_mark,
            )
        sign = -1 if text.startswith("-") else 1
        if digits.startswith("0o"):
            return sign * int(digits[2:], 8)
        if digits.startswith("0x"):
            return sign * int(digits[2:], 16)
        return sign * int(digits)

    def construct_yaml_float(self, node: yaml.ScalarNode) -> float:
        text = str(node.value)
        lowered = text.lower()
        if lowered.endswith((".inf", ".nan")):
            return super().construct_yaml_float(node)
        return float(text)

    def construct_ambiguous(self, node: yaml.ScalarNode) -> Any:
        raise UnsafeYamlError(None, None, _ambiguous_message(str(node.value)), node.start_mark)


# The ambiguous forms first: PyYAML tries the resolvers of a first character in order.
SafeLoader12.add_implicit_resolver(_AMBIGUOUS_TAG, _AMBIGUOUS, list("-+0123456789.yYnNoO"))
for _tag, _regexp, _first in _CORE_RESOLVERS:
    SafeLoader12.add_implicit_resolver(_tag, _regexp, list(_first))
SafeLoader12.add_constructor("tag:yaml.org,2002:int", SafeLoader12.construct_yaml_int)
SafeLoader12.add_constructor("tag:yaml.org,2002:float", SafeLoader12.construct_yaml_float)
SafeLoader12.add_constructor(_AMBIGUOUS_TAG, SafeLoader12.construct_ambiguous)


def read_text_file(path: Path | str, max_bytes: int = MAX_BYTES) -> str:
    """The UTF-8 text of a regular file, refusing pipes, devices, binary and huge files."""
    path = Path(path)
    try:
        info = os.stat(path)
    except FileNotFoundError:
        raise SpecError(path, "", "file not found") from None
    except OSError as exc:
        raise SpecError(path, "", f"cannot read: {exc.strerror or exc}") from None
    if stat.S_ISDIR(info.st_mode):
        raise SpecError(path, "", "is a directory, not a YAML file")
    if not stat.S_ISREG(info.st_mode):
        raise SpecError(path, "", "not a regular file (a pipe, socket or device); not read")
    if info.st_size > max_bytes:
        raise SpecError(path, "", f"file of {info.st_size} bytes (at most {max_bytes})")
    try:
        with open(path, "rb") as handle:
            data = handle.read(max_bytes + 1)
    except OSError as exc:
        raise SpecError(path, "", f"cannot read: {exc.strerror or exc}") from None
    if len(data) > max_bytes:
        raise SpecError(path, "", f"file over {max_bytes} bytes")
    nul = data.find(b"\0")
    if nul >= 0:
        raise SpecError(path, "", f"binary file (NUL byte at {nul}), not YAML text")
    try:
        return data.decode("utf-8")
    except UnicodeDecodeError as exc:
        raise SpecError(path, "", f"not UTF-8 text (byte {exc.start})") from None


class _ReadOnly:
    """Mixin: attributes are set once, when the copy is made; any later change is refused."""

    __slots__ = ()

    def __setattr__(self, name: str, value: Any) -> None:
        raise AttributeError(f"a parsed YAML {type(self).__name__} is read-only")

    def __delattr__(self, name: str) -> None:
        raise AttributeError(f"a parsed YAML {type(self).__name__} is read-only")


class FrozenMark(_ReadOnly, yaml.Mark):
    """A read-only :class:`yaml.Mark` (position of a node in the text)."""


class FrozenScalarNode(_ReadOnly, yaml.ScalarNode):
    """A read-only :class:`yaml.ScalarNode`."""


class FrozenSequenceNode(_ReadOnly, yaml.SequenceNode):
    """A read-only :class:`yaml.SequenceNode`; its children are a tuple."""


class FrozenMappingNode(_ReadOnly, yaml.MappingNode):
    """A read-only :class:`yaml.MappingNode`; its pairs are a tuple of tuples."""


_FROZEN: dict[type[yaml.Node], type[yaml.Node]] = {
    yaml.ScalarNode: FrozenScalarNode,
    yaml.SequenceNode: FrozenSequenceNode,
    yaml.MappingNode: FrozenMappingNode,
}


def _frozen_mark(mark: Any) -> Any:
    if mark is None or isinstance(mark, FrozenMark):
        return mark
    frozen = FrozenMark.__new__(FrozenMark)
    for name, value in vars(mark).items():
        object.__setattr__(frozen, name, value)
    return frozen


def freeze_node(root: yaml.Node) -> yaml.Node:
    """A read-only copy of a composed node tree (children as tuples, marks read-only),
    an alias's node copied once and shared as in the original (its size is bounded by
    :meth:`SafeLoader12.check_expansion` before this runs)."""
    done: dict[int, yaml.Node] = {}

    def freeze(node: yaml.Node) -> yaml.Node:
        key = id(node)
        if key in done:
            return done[key]
        kind = _FROZEN[type(node)]
        frozen = kind.__new__(kind)
        done[key] = frozen
        for name, value in vars(node).items():
            if name in ("start_mark", "end_mark"):
                value = _frozen_mark(value)
            elif name == "value" and isinstance(node, yaml.SequenceNode):
                value = tuple(freeze(child) for child in value)
            elif name == "value" and isinstance(node, yaml.MappingNode):
                value = tuple((freeze(k), freeze(v)) for k, v in value)
            object.__setattr__(frozen, name, value)
        return frozen

    return freeze(root)


class _ParseFailure(Exception):
    """A refused text, before the file name is known: ``(message, line)``."""


#: How many distinct texts :func:`_parse_once` remembers (the replication reads about 30
#: YAML files, each many times per process; the least recently used is forgotten first).
PARSE_CACHE_SIZE = 64


@functools.lru_cache(maxsize=PARSE_CACHE_SIZE)
def _parse_once(text: str) -> tuple[Any, yaml.Node | None]:
    """The data and the read-only node tree of ``text``, parsed once per process.

    A memo of a pure function keyed by the text itself, so an edited file (another text)
    is parsed anew and never served from the memo. Refused texts are not remembered
    (:class:`_ParseFailure` is raised each time). Callers get a deep copy of the data
    (:func:`parse_yaml_text`); the node tree is read-only, so it is shared.
    """
    loader = SafeLoader12(text)
    try:
        root = loader.get_single_node()
        if root is not None:
            loader.check_expansion(root)
        data = None if root is None else loader.construct_document(root)
    except yaml.MarkedYAMLError as exc:
        mark = exc.problem_mark or exc.context_mark
        line = None if mark is None else mark.line + 1
        problem = exc.problem or exc.context or "invalid YAML"
        if "could not determine a constructor" in problem:
            tag = problem.split("tag", 1)[-1].strip(" '")
            problem = f"YAML tag {preview(tag)} is not allowed (only plain data is loaded)"
        raise _ParseFailure(f"invalid YAML: {problem}", line) from None
    except yaml.YAMLError as exc:
        raise _ParseFailure(f"invalid YAML: {preview(str(exc), 200)}", None) from None
    except RecursionError:  # pragma: no cover - MAX_DEPTH stops nesting long before
        raise _ParseFailure("nested too deeply", None) from None
    finally:
        loader.dispose()
    return data, None if root is None else freeze_node(root)


def parse_yaml_text(text: str, path: Path | str) -> tuple[Any, yaml.Node | None]:
    """Parse one YAML document with :class:`SafeLoader12`: the data and its node tree.

    Each distinct text is parsed once per process (:func:`_parse_once`); every call gets
    its own deep copy of the data, which it may change freely, and the shared read-only
    node tree (:func:`freeze_node`).

    Raises
    ------
    SpecError
        One line naming the file and the line, for invalid YAML or a refused construct.
    """
    try:
        data, root = _parse_once(text)
    except _ParseFailure as exc:
        message, line = exc.args
        raise SpecError(path, "", message, line) from None
    return copy.deepcopy(data), root


def load_yaml_file(path: Path | str, error: Callable[[str], Exception] | None = None) -> Any:
    """Read and parse a YAML data file safely (see the module notes).

    Raises
    ------
    SpecError
        With a one-line message; ``error(message)`` instead where ``error`` is given (a
        module's own error type, e.g. the claims check's).
    """
    try:
        return parse_yaml_text(read_text_file(path), path)[0]
    except SpecError as exc:
        if error is None:
            raise
        raise error(str(exc)) from None
