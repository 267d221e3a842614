# ---
# jupyter:
#   jupytext:
#     formats: ipynb,py:percent
#     notebook_metadata_filter: -jupytext.text_representation
#   kernelspec:
#     display_name: Python 3 (ipykernel)
#     language: python
#     name: python3
# ---

# %% [markdown]
# # The committed results
#
# Everything here is read from `results/` as `make reproduce` wrote it: the reconstruction
# search (its map and ranked table), the verdict on every published claim
# (`results/claims.csv`), the reconstructed setups, and the comparison of every discrete
# run with the continuous-time reference. The tree is read with `rwp.report.results`, the
# same reader the report uses. A missing file gives a note, not an error.
#
# Set the environment variable `RWP_RESULTS` to read another results folder.

# %%
# %matplotlib inline
import json
import os
from pathlib import Path

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import Image, Markdown, display

from rwp.paths import repo_root
from rwp.replication import listed_names
from rwp.report.results import load_claims, load_experiments, read_csv

ROOT = repo_root()
RESULTS = Path(os.environ.get("RWP_RESULTS", ROOT / "results")).resolve()
pd.set_option("display.max_columns", 40)
pd.set_option("display.width", 160)


def note(message: str) -> None:
    """An explicit note where an input is missing."""
    display(Markdown(f"> **note:** {message}"))


def show_figures(folder: Path, manifest: dict) -> None:
    """Every figure a manifest lists, as the committed PNG, with its caption."""
    for entry in manifest.get("figures", []):
        path = folder / entry["file"]
        if path.is_file():
            display(Image(filename=str(path)))
            display(Markdown(f"*{entry.get('caption', '')}*"))
        else:
            note(f"{path} is listed in the manifest but missing")


# The replication's experiments only (experiments/replication.yaml), as in the report.
REPLICATION = listed_names(ROOT / "experiments")
experiments = load_experiments(RESULTS, REPLICATION) if RESULTS.is_dir() else []
by_name = {exp.name: exp for exp in experiments}
if experiments:
    display(
        pd.DataFrame(
            [
                {"experiment": e.name, "kind": e.kind, "setup": e.setup, "title": e.title}
                for e in experiments
            ]
        ).set_index("experiment")
    )
else:
    note(f"no experiment results under {RESULTS}; run `make reproduce` first")

# %% [markdown]
# ## The reconstruction map
#
# The paper leaves several choices open (the initial angle against the bound, the first row
# of $f$, the scaling of eqs. (34)-(35), Fig. 3's $q_{21}$, the settling band). The
# `search` analysis runs the whole grid of them and scores each point against the Fig. 2 and
# Fig. 3 claims; the map shows, per initial angle and bound, the most claims any point
# there reproduces. Its winners are found after the fact, not what the authors ran.

# %%
search = by_name.get("search")
if search is None:
    note(f"{RESULTS / 'search'} is missing: no reconstruction search results")
else:
    show_figures(search.path, search.manifest)
    summary_path = search.path / "summary.json"
    if summary_path.is_file():
        summary = json.loads(summary_path.read_text(encoding="utf-8"))
        shown = ("grid_shape", "n_points", "n_claims", "best_score", "n_points_with_best_score")
        display(pd.Series({k: summary[k] for k in shown if k in summary}, name="search"))
    else:
        note(f"{summary_path} is missing")

# %% [markdown]
# Per bound, the range of initial angles at which the map reaches its best score
# (from `map.csv`):

# %%
map_table = read_csv(search.path / "map.csv") if search is not None else None
if map_table is None:
    note("search/map.csv is missing")
else:
    top = map_table["best_score"].max()
    best = map_table[map_table["best_score"] == top]
    display(
        best.groupby("u_bound")["x1_0_deg"]
        .agg(["min", "max", "count"])
        .rename(
            columns={"min": "x1(0) from [deg]", "max": "x1(0) to [deg]", "count": "grid points"}
        )
        .rename_axis(f"u_bound (best score {top})")
    )

# %% [markdown]
# ## The ranked table
#
# The best candidate setups, ranked by the number of claims reproduced, then by closeness
# to the published numbers (`fit`, smaller is closer). For rank 1, the claims it does not
# reproduce are listed.

# %%
ranked = read_csv(search.path / "ranked.csv") if search is not None else None
if ranked is None:
    note("search/ranked.csv is missing")
else:
    setup_cols = [c for c in ranked.columns if c.startswith("setup_")]
    display(ranked[["rank", *setup_cols, "score", "n_claims", "fit"]].head(15))
    first = ranked.iloc[0]
    failing = [
        c.removeprefix("pass_")
        for c in ranked.columns
        if c.startswith("pass_") and not bool(first[c])
    ]
    print(
        f"rank 1 reproduces {first['score']} of {first['n_claims']} claims; not: "
        + (", ".join(failing) if failing else "none")
    )

# %% [markdown]
# ## The claims
#
# Every published claim of `experiments/claims.yaml`, checked on every experiment whose
# setup it applies to by `rwp check`. Verdicts per setup kind (as printed, a named reading
# of the paper, reconstructed by the search):

# %%
claims = load_claims(RESULTS) if RESULTS.is_dir() else None
if claims is None:
    note(f"{RESULTS / 'claims.csv'} is missing; run `make reproduce` (or `rwp check`)")
else:
    display(pd.crosstab(claims["setup"], claims["verdict"], margins=True))

# %% [markdown]
# The claims on the setups as printed, and on the reconstructed setups:

# %%
if claims is not None:
    for setup in ("as_printed", "reconstructed"):
        rows = claims[claims["setup"] == setup]
        display(Markdown(f"**{setup}** ({len(rows)} rows)"))
        display(rows.drop(columns=["setup"]).reset_index(drop=True))

# %% [markdown]
# Per claim, in how many experiments of each setup kind it is reproduced:

# %%
if claims is not None:
    reproduced = claims.assign(reproduced=claims["verdict"] == "reproduced")
    display(
        reproduced.pivot_table(
            index="claim_id",
            columns="setup",
            values="reproduced",
            aggfunc=lambda s: f"{int(s.sum())}/{len(s)}",
        )
    )

# %% [markdown]
# ## The reconstructed setups and the figures across setups
#
# The reconstructed Fig. 2 and Fig. 3 (rank 1 of the ranked table), then one figure per
# question across every setup (`results/figures/`), as the report shows them.

# %%
for name in ("fig2_reconstructed", "fig3_reconstructed"):
    exp = by_name.get(name)
    if exp is None:
        note(f"{RESULTS / name} is missing")
        continue
    display(Markdown(f"### {exp.title}\n\n{exp.reading}"))
    show_figures(
        exp.path,
        {"figures": [f for f in exp.figures() if Path(f["file"]).stem in ("fig2", "fig3")]},
    )

for stem in ("fig2_comparison", "fig3_comparison"):
    path = RESULTS / "figures" / f"{stem}.png"
    if path.is_file():
        display(Image(filename=str(path)))
    else:
        note(f"{path} is missing")

# %% [markdown]
# ## The continuous-time reference
#
# Every simulation with the reference on also ran the same sampled controller on the
# continuous plant eq. (2) (`rwp.sim.reference`): the `ref_*` columns of its `metrics.csv`.
# Per experiment, the largest state differences and the largest change of settling time
# and overshoot between the Euler model eq. (4) and the continuous plant:

# %%
REF = ["ref_max_abs_dx1", "ref_max_abs_dx2", "ref_d_settling_time_s", "ref_d_overshoot_pct"]
frames = []
for exp in experiments:
    metrics = exp.metrics() if exp.kind == "simulation" else None
    if metrics is not None and all(c in metrics.columns for c in REF):
        frames.append(metrics.assign(experiment=exp.name))
if not frames:
    note("no experiment in the results ran the continuous-time reference")
    reference = None
else:
    reference = pd.concat(frames, ignore_index=True)

    def largest_finite(values: pd.Series) -> float:
        finite = values[np.isfinite(values)]
        return float(finite.abs().max()) if len(finite) else np.nan

    per_experiment = reference.groupby("experiment", sort=False).agg(
        runs=("run_id", "size"),
        fell=("fell", "sum"),
        **{f"max |{c}|": (c, largest_finite) for c in REF},
        settled_in_one_only=("ref_d_settling_time_s", lambda s: int(np.isinf(s).sum())),
    )
    display(per_experiment)

# %% [markdown]
# Run by run, for the setups as printed and reconstructed:

# %%
if reference is not None:
    cols = [
        "experiment",
        "controller",
        "q21",
        "x1_0_deg",
        "u_bound",
        "settling_time_s",
        "ref_settling_time_s",
        "ref_d_settling_time_s",
        "overshoot_pct",
        "ref_overshoot_pct",
        "ref_max_abs_dx1",
        "fell",
    ]
    chosen = reference[reference["setup"].isin(["as_printed", "reconstructed"])]
    display(chosen[[c for c in cols if c in chosen.columns]].reset_index(drop=True))

# %% [markdown]
# The difference $x_1 - x_{1,\mathrm{ref}}$ along the runs of the reconstructed Fig. 3 (from
# its `trajectories.parquet`):

# %%
exp = by_name.get("fig3_reconstructed")
traj = exp.trajectories() if exp is not None else None
if traj is None or "x1_ref" not in traj.columns:
    note("fig3_reconstructed trajectories with the reference columns is missing")
else:
    labels = exp.metrics().set_index("run_id")["controller"]
    fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
    for run_id, group in traj.groupby("run_id"):
        ax.plot(group["k"], group["x1"] - group["x1_ref"], label=str(labels.get(run_id)))
    ax.set_xlabel("samples $k$")
    ax.set_ylabel(r"$x_1 - x_{1,\mathrm{ref}}$ [rad]")
    ax.set_title(exp.title, fontsize=9)
    ax.legend()
    ax.grid(True, lw=0.4)
    plt.show()
