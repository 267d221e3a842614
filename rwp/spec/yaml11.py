"""Numbers that YAML 1.1 tools read as text: a warning line per such value of a spec.

rwp reads specs as YAML 1.2 (:mod:`rwp.spec.safe_yaml`), where ``2e7`` is a number. YAML 1.1
readers (PyYAML's ``safe_load``, many editors, linters and language servers) need a dot in a
float, so there ``2e7`` is the string ``"2e7"``: the same file means two things. The loader
refuses the plain scalars whose meaning differs in a way that could change a run (``yes``,
``076``, ``1_000``); a float without a dot it reads as intended, so it is not an error, but
each one gets a warning line naming the file, the field and the line, and the spelling that
both versions read as the same number (``2.0e+7``).
"""

from __future__ import annotations

import sys
from collections.abc import Iterator
from pathlib import Path
from typing import Any, TextIO

import yaml

__all__ = ["both_versions_spelling", "warn_yaml11_strings", "yaml11_strings"]

_FLOAT = "tag:yaml.org,2002:float"
_STR = "tag:yaml.org,2002:str"
#: PyYAML's own resolver: the YAML 1.1 meaning of a plain scalar.
_YAML11 = yaml.resolver.Resolver()


def both_versions_spelling(text: str) -> str:
    """``text`` (a float in YAML 1.2) written so YAML 1.1 reads the same number: a dot in
    the mantissa and a sign in the exponent (``2e7`` -> ``2.0e+7``, ``1.2e6`` -> ``1.2e+6``),
    else PyYAML's own spelling of the value."""
    mantissa, _, exponent = text.replace("E", "e").partition("e")
    if exponent:
        if "." not in mantissa:
            mantissa += ".0"
        if exponent[0] not in "+-":
            exponent = "+" + exponent
        candidate = f"{mantissa}e{exponent}"
        if _YAML11.resolve(yaml.ScalarNode, candidate, (True, False)) == _FLOAT:
            return candidate
    return yaml.safe_dump(float(text)).splitlines()[0].removesuffix(" ...").strip()


def _walk(
    node: yaml.Node, loc: tuple[Any, ...]
) -> Iterator[tuple[tuple[Any, ...], yaml.ScalarNode]]:
    if isinstance(node, yaml.ScalarNode):
        yield loc, node
    elif isinstance(node, yaml.SequenceNode):
        for i, child in enumerate(node.value):
            yield from _walk(child, (*loc, i))
    elif isinstance(node, yaml.MappingNode):
        for key, value in node.value:
            name = key.value if isinstance(key, yaml.ScalarNode) else "?"
            yield from _walk(value, (*loc, name))


def yaml11_strings(root: yaml.Node | None) -> list[tuple[tuple[Any, ...], int, str]]:
    """The values of the node tree ``root`` (as the YAML 1.2 loader tagged it) that are
    numbers here and strings in YAML 1.1: (field path, 1-based line, the text), in file
    order."""
    if root is None:
        return []
    found = []
    for loc, node in _walk(root, ()):
        if node.tag != _FLOAT or node.style is not None:
            continue
        if _YAML11.resolve(yaml.ScalarNode, node.value, (True, False)) == _STR:
            found.append((loc, node.start_mark.line + 1, node.value))
    return found


def _field(loc: tuple[Any, ...]) -> str:
    out = ""
    for part in loc:
        out += f"[{part}]" if isinstance(part, int) else (f".{part}" if out else str(part))
    return out or "spec"


def warn_yaml11_strings(
    path: Path | str, root: yaml.Node | None, stream: TextIO | None = None
) -> int:
    """Print one warning line per :func:`yaml11_strings` value of the spec file ``path`` on
    ``stream`` (standard error by default); returns how many."""
    stream = sys.stderr if stream is None else stream
    found = yaml11_strings(root)
    for loc, line, text in found:
        print(
            f"rwp: warning: {path}: {_field(loc)} (line {line}): {text} is the number "
            f"{float(text)!r} here (YAML 1.2) but the string {text!r} for YAML 1.1 readers "
            f"(PyYAML's safe_load, many editors); write {both_versions_spelling(text)} for both",
            file=stream,
        )
    return len(found)
