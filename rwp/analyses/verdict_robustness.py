"""The ``verdict_robustness`` analysis: each claim x simulation experiment re-evaluated under
the perturbations its spec declares (``rwp.claims.robustness``).

Tables: ``verdicts.csv`` (one row per claim x experiment x perturbation: its family, measured
value, verdict, margin, reason). Summary: how many base verdicts were assessed, how many are
robust and fragile under the arbitrary choices, each fragile one with the perturbations that
flip it, and apart from them the verdicts that flip under the paper's own printed parameters
(family ``printed``: Ts/2, Ts/10, the printed gain scaling). ``rwp check`` reads the table into
the ``robustness``, ``flipped_by`` and ``printed_ts_sensitive`` columns of ``claims.csv``.
"""

from __future__ import annotations

import fnmatch
import math
from pathlib import Path

from pydantic import BaseModel

from rwp.analyses.registry import (
    BYTES_PER_HELD_SAMPLE,
    AnalysisContext,
    AnalysisDef,
    AnalysisOutput,
    Cost,
    register,
)
from rwp.claims.evaluate import (
    ResultFiles,
    discover_specs,
    evaluate,
    format_value,
    load_claims,
)
from rwp.claims.robustness import (
    ANALYSIS,
    TABLE,
    Perturbation,
    RobustnessConfig,
    perturbed_verdicts,
    robustness_columns,
)


def run(cfg: BaseModel, ctx: AnalysisContext) -> AnalysisOutput:
    """Evaluate the claims on every perturbed experiment; summarise robust and fragile rows
    (arbitrary choices) and, apart, the rows sensitive to the printed parameters."""
    assert isinstance(cfg, RobustnessConfig)  # the registry validated it with config_model
    experiments_dir = ctx.spec_path.parent
    claims = load_claims(experiments_dir / "claims.yaml")  # read once for both evaluations
    specs = discover_specs(experiments_dir)
    files = ResultFiles()  # the base results, read once for both
    table = perturbed_verdicts(
        cfg, experiments_dir, ctx.results_root, ctx.progress,
        claims=claims, specs=specs, files=files,
    )  # fmt: skip
    stems = sorted(set(table["experiment"]))
    infos = [s for s in specs if s.stem in stems]
    base = evaluate(claims, infos, ctx.results_root, files)
    base = base[base["experiment"].isin(stems)].reset_index(drop=True)
    order = [p.name for p in cfg.perturbations]
    marks = robustness_columns(base, table, order)
    assessed = marks["robustness"] != ""
    fragile = base[marks["robustness"] == "fragile"].assign(flipped_by=marks["flipped_by"])
    printed_names = [p.name for p in cfg.perturbations if p.family == "printed"]
    sensitive = base[marks["printed_ts_sensitive"] == "True"]
    printed_flips = []
    for r in sensitive.itertuples():
        rows = table[
            (table["claim_id"] == r.claim_id)
            & (table["setup"] == r.setup)
            & (table["experiment"] == r.experiment)
            & (table["family"] == "printed")
            & (table["verdict"] != r.verdict)
        ]
        names = sorted(set(rows["perturbation"]), key=order.index)
        printed_flips.append({
            "claim_id": r.claim_id, "experiment": r.experiment, "verdict": r.verdict,
            "flipped_by": names,
        })  # fmt: skip
    summary = {
        "perturbations": [p.model_dump() for p in cfg.perturbations],
        "n_assessed": int(assessed.sum()),
        "n_robust": int((marks["robustness"] == "robust").sum()),
        "n_fragile": int(len(fragile)),
        "fragile": [
            {
                "claim_id": r.claim_id,
                "experiment": r.experiment,
                "verdict": r.verdict,
                "flipped_by": r.flipped_by.split(";"),
            }
            for r in fragile.itertuples()
        ],  # fmt: skip
        "printed_perturbations": printed_names,
        "n_printed_assessed": int((marks["printed_ts_sensitive"] != "").sum()),
        "n_printed_sensitive": int(len(sensitive)),
        "printed_sensitive": printed_flips,
        "flips_per_perturbation": {
            name: int(sum(name in f.split(";") for f in marks["flipped_by"]))
            + sum(name in f["flipped_by"] for f in printed_flips)
            for name in order
        },
    }
    out = table.copy()
    out["measured"] = [format_value(v) for v in out["measured"]]
    out["margin"] = [format_value(v) for v in out["margin"]]
    return AnalysisOutput(
        tables={TABLE: out},
        summary=summary,
        captions={
            TABLE: "Every claim x simulation experiment under each declared perturbation: "
            "measured value, verdict, margin to the threshold and reason"
        },
    )


def _scale(p: Perturbation) -> float:
    """How many times the samples of a run a perturbation re-simulates."""
    if p.kind == "n_scale" and p.factor is not None:
        return p.factor
    if p.kind == "ts_scale" and p.factor is not None:
        return max(1.0, 1.0 / p.factor)
    return 1.0


def cost(cfg: RobustnessConfig, spec_path: Path) -> Cost:
    """Each perturbation re-simulates every run of the simulation experiments it covers
    (the specs beside this one whose stems match ``experiments``), at its own horizon; the
    trajectories of one experiment are held at once."""
    from rwp.spec.load import load_spec
    from rwp.spec.schema import SimulationSpec

    sizes: dict[str, int] = {}
    for path in sorted(spec_path.parent.glob("*.yaml")):
        if not any(fnmatch.fnmatchcase(path.stem, pattern) for pattern in cfg.experiments):
            continue
        try:
            spec = load_spec(path)
        except Exception:  # noqa: BLE001 - a spec that does not load is refused where it runs
            continue
        if isinstance(spec, SimulationSpec):
            sizes[path.stem] = spec.n_runs() * spec.n_samples
    samples = 0.0
    for p in cfg.perturbations:
        covered = [
            size
            for stem, size in sizes.items()
            if p.experiments is None or any(fnmatch.fnmatchcase(stem, e) for e in p.experiments)
        ]
        samples += _scale(p) * sum(covered)
    largest = max(sizes.values(), default=0) * max(_scale(p) for p in cfg.perturbations)
    return Cost(
        samples=int(math.ceil(samples)),
        bytes=int(largest * BYTES_PER_HELD_SAMPLE),
        what=f"{len(cfg.perturbations)} perturbations of {len(sizes)} experiments",
    )


register(
    AnalysisDef(
        name=ANALYSIS,
        config_model=RobustnessConfig,
        run=run,
        description="Robustness of each verdict under declared perturbations of arbitrary choices",
        input_files=("claims.yaml",),
        cost=cost,
    )
)
