"""Analyses driven by ``kind: analysis`` specs; each module registers itself on import."""

import importlib

from rwp.analyses.registry import AnalysisContext, AnalysisDef, AnalysisOutput, get, names, register

#: Modules that register analyses; missing ones are skipped so the package imports while
#: analyses are added one by one.
_MODULES = (
    "ts_study", "theory_checks", "search", "roa", "gains", "robustness", "verdict_robustness",
    "limits",
)  # fmt: skip

for _name in _MODULES:
    try:
        importlib.import_module(f"rwp.analyses.{_name}")
    except ModuleNotFoundError as exc:  # pragma: no cover - only while a module is absent
        if exc.name != f"rwp.analyses.{_name}":
            raise

__all__ = ["AnalysisContext", "AnalysisDef", "AnalysisOutput", "get", "names", "register"]
