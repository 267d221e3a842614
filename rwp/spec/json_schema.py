"""The JSON Schema of a spec file, for editors and CI (``rwp schema``).

Built from the same pydantic models :func:`rwp.spec.load.load_spec` validates with, plus
what those models check in code, wherever JSON Schema can say it:

- a controller's ``params`` and ``options`` are those of its ``law`` (one ``if``/``then`` per
  registered law), each parameter within its domain (the registry's ``domains``), each
  option among its allowed values;
- an analysis spec's ``config`` is its analysis's own config model (one ``if``/``then`` per
  registered analysis, from the analysis registry: the models stay in ``rwp.analyses``);
- sweep and ``reconstructed_from.apply`` keys are of the sweep vocabulary;
- a spec with ``extends`` states only what differs: every field is optional there (at any
  depth) but unknown keys are still refused, and a controller needs its ``label`` (the
  controllers merge by label).

What JSON Schema cannot say (a sweep value in a law parameter's domain, rules across
fields, the merged spec of ``extends``, a computable LQR gain) only the loader checks; its
errors are one line. One difference of meaning: JSON Schema counts ``1000.0`` as an integer,
the loader (strict) asks for ``1000`` where a count is meant.
"""

from __future__ import annotations

from collections.abc import Mapping
from typing import Any

from pydantic import BaseModel
from pydantic.json_schema import models_json_schema

from rwp import controllers
from rwp.spec.schema import MAX_RUNS, AnalysisSpec, SimulationSpec, vocabulary

#: The dialect of the schema.
DIALECT = "https://json-schema.org/draft/2020-12/schema"
#: The schema's identifier (a name, not a download address: `rwp schema` prints it).
SCHEMA_ID = "urn:rwp:experiment-spec"
#: How ``extends`` names its base: a spec file name of the same folder or a replication
#: spec's stem, never a path.
EXTENDS_PATTERN = r"^[A-Za-z0-9][A-Za-z0-9_-]*(\.yaml)?$"
_REF = "#/$defs/{model}"
PARTIAL = "Partial"


def _refs(node: Any, rename: Mapping[str, str]) -> Any:
    """``node`` with every ``$ref`` to a renamed definition rewritten."""
    if isinstance(node, dict):
        out = {}
        for key, value in node.items():
            if key == "$ref" and isinstance(value, str):
                name = value.rsplit("/", 1)[-1]
                out[key] = _REF.format(model=rename.get(name, name))
            else:
                out[key] = _refs(value, rename)
        return out
    if isinstance(node, list):
        return [_refs(v, rename) for v in node]
    return node


def _add_model(defs: dict[str, Any], model: type[BaseModel], prefix: str) -> dict[str, Any]:
    """``model``'s schema with its definitions added to ``defs`` (renamed with ``prefix``
    where a name is taken by a different definition); returns the model's own schema."""
    schema = model.model_json_schema(ref_template=_REF)
    own = schema.pop("$defs", {})
    rename = {
        name: f"{prefix}_{name}"
        for name, body in own.items()
        if name in defs and defs[name] != _refs(body, {})
    }
    for name, body in own.items():
        defs.setdefault(rename.get(name, name), _refs(body, rename))
    return _refs(schema, rename)


def _law_rules() -> list[dict[str, Any]]:
    """One ``if law == X then params/options of X`` per registered law."""
    rules = []
    for name in controllers.names():
        law = controllers.get(name)
        params = {p: {**law.domain(p).json_schema(), "description": law.units.get(p, "")}
                  for p in law.defaults}  # fmt: skip
        options = {o: {"enum": list(allowed), "default": allowed[0]}
                   for o, allowed in law.options.items()}  # fmt: skip
        rules.append(
            {
                "if": {"properties": {"law": {"const": name}}, "required": ["law"]},
                "then": {
                    "properties": {
                        "params": {
                            "type": "object",
                            "properties": params,
                            "additionalProperties": False,
                        },
                        "options": {
                            "type": "object",
                            "properties": options,
                            "additionalProperties": False,
                        },
                    }
                },
            }
        )
    return rules


def _analysis_rules(defs: dict[str, Any]) -> tuple[list[str], list[dict[str, Any]]]:
    """The registered analyses and one ``if analysis == X then config of X`` per analysis."""
    from rwp import analyses

    rules = []
    for name in analyses.names():
        model = analyses.get(name).config_model
        try:
            config = _add_model(defs, model, name)
        except Exception:  # noqa: BLE001 - a config without a JSON Schema: any mapping
            config = {"type": "object"}
        rules.append(
            {
                "if": {"properties": {"analysis": {"const": name}}, "required": ["analysis"]},
                "then": {"properties": {"config": config}},
            }
        )
    return analyses.names(), rules


def _partial(node: Any, keep: Mapping[str, list[str]], name: str = "") -> Any:
    """A copy of a definition with no field required (at any depth) except ``keep``'s,
    references renamed to the partial definitions, ``oneOf`` relaxed to ``anyOf`` (partial
    alternatives may overlap); ``if`` conditions are kept as they are."""
    if isinstance(node, list):
        return [_partial(v, keep) for v in node]
    if not isinstance(node, dict):
        return node
    out: dict[str, Any] = {}
    for key, value in node.items():
        if key == "if":
            out[key] = value
        elif key == "required":
            if name in keep:
                out[key] = keep[name]
        elif key == "$ref" and isinstance(value, str):
            out[key] = _REF.format(model=PARTIAL + value.rsplit("/", 1)[-1])
        elif key == "oneOf":
            out["anyOf"] = _partial(value, keep)
        elif key == "properties" and isinstance(value, dict):
            out[key] = {k: _partial(v, keep) for k, v in value.items()}
        else:
            out[key] = _partial(value, keep)
    return out


def spec_json_schema() -> dict[str, Any]:
    """The JSON Schema (2020-12) of a spec file: a simulation or analysis spec, or one with
    ``extends`` and only the fields it changes."""
    _, top = models_json_schema(
        [(SimulationSpec, "validation"), (AnalysisSpec, "validation")], ref_template=_REF
    )
    defs: dict[str, Any] = top["$defs"]
    controller = defs["ControllerSpec"]
    controller["properties"]["law"] = {
        **controller["properties"]["law"], "enum": controllers.names(),
    }  # fmt: skip
    controller["allOf"] = _law_rules()
    simulation = defs["SimulationSpec"]
    words = vocabulary()
    simulation["properties"]["sweep"]["propertyNames"] = {"enum": words}
    recon = defs["ReconstructedFrom"]["properties"]["apply"]
    recon["propertyNames"] = {"enum": words}
    names, rules = _analysis_rules(defs)
    analysis = defs["AnalysisSpec"]
    analysis["properties"]["analysis"] = {**analysis["properties"]["analysis"], "enum": names}
    analysis["allOf"] = rules
    partial = {
        PARTIAL + name: _partial(body, {"ControllerSpec": ["label"]}, name)
        for name, body in defs.items()
    }
    for name in ("SimulationSpec", "AnalysisSpec"):
        partial[PARTIAL + name]["properties"]["extends"] = {
            "type": "string",
            "pattern": EXTENDS_PATTERN,
            "description": "the spec this one changes: a spec file of the same folder, or "
            "a replication spec's stem (e.g. fig3_as_printed)",
        }
        partial[PARTIAL + name]["required"] = ["extends"]
    defs.update(partial)
    return {
        "$schema": DIALECT,
        "$id": SCHEMA_ID,
        "title": "rwp experiment spec",
        "description": (
            "A YAML file in experiments/: kind 'simulation' (default) or 'analysis'. "
            f"Sweep/override keys: {', '.join(words)}. Grid limit: {MAX_RUNS} runs. "
            "A spec may instead give 'extends: <a spec of the same folder, or a "
            "replication spec>' and only the fields it changes (controllers merge by "
            "label); the merged spec is validated by rwp."
        ),
        "type": "object",
        "if": {"type": "object", "required": ["extends"]},
        "then": {
            # an analysis spec's change names its kind, its analysis or its config
            "if": {
                "anyOf": [
                    {"properties": {"kind": {"const": "analysis"}}, "required": ["kind"]},
                    {"required": ["analysis"]},
                    {"required": ["config"]},
                ]
            },
            "then": {"$ref": _REF.format(model=PARTIAL + "AnalysisSpec")},
            "else": {"$ref": _REF.format(model=PARTIAL + "SimulationSpec")},
        },
        "else": {
            "if": {"properties": {"kind": {"const": "analysis"}}, "required": ["kind"]},
            "then": {"$ref": _REF.format(model="AnalysisSpec")},
            "else": {"$ref": _REF.format(model="SimulationSpec")},
        },
        "$defs": defs,
    }
