"""The field names a JSON Schema allows at a place in a document (for "did you mean").

Written here, apart from :mod:`rwp.spec.json_schema`, so that the spec models of
:mod:`rwp.spec.schema` can suggest names without importing the schema builder (which imports
them): no import circle. JSON Schema libraries validate but do not list allowed keys.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any


def keys_at(schema: Mapping[str, Any], loc: tuple[Any, ...]) -> list[str]:
    """The field names a JSON Schema allows in the mapping at ``loc`` (for "did you mean"):
    references, ``anyOf``/``oneOf``/``allOf`` and ``if``/``then``/``else`` are followed."""
    defs = schema.get("$defs", {})

    def alternatives(node: Any, depth: int = 0) -> list[Mapping[str, Any]]:
        while isinstance(node, Mapping) and "$ref" in node and depth < 20:
            node = defs.get(str(node["$ref"]).rsplit("/", 1)[-1], {})
            depth += 1
        if not isinstance(node, Mapping) or depth >= 20:
            return []
        out = [node]
        for key in ("anyOf", "oneOf", "allOf"):
            for sub in node.get(key, []):
                out += alternatives(sub, depth + 1)
        for key in ("then", "else"):
            if key in node:
                out += alternatives(node[key], depth + 1)
        return out

    nodes: list[Any] = [schema]
    for part in loc:
        following = []
        for node in nodes:
            for alt in alternatives(node):
                if isinstance(part, int) and isinstance(alt.get("items"), Mapping):
                    following.append(alt["items"])
                elif isinstance(part, str) and part in alt.get("properties", {}):
                    following.append(alt["properties"][part])
                elif isinstance(part, str) and isinstance(alt.get("additionalProperties"), Mapping):
                    following.append(alt["additionalProperties"])
        nodes = following
    found = {k for node in nodes for alt in alternatives(node) for k in alt.get("properties", {})}
    return sorted(found)
