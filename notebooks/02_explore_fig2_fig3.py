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
# # Exploring Fig. 2 and Fig. 3
#
# The committed specs `experiments/fig2_as_printed.yaml` (Section 4.1: eq. (33) swept over
# $q_{21}$) and `experiments/fig3_as_printed.yaml` (Section 4.2: eq. (33) against eqs. (34)
# and (35)) are loaded with the spec loader and re-run **in memory** through the runner's
# own steps: `rwp.runs.expand.expand` (spec → one row per run, with overrides),
# `rwp.runs.simulation.simulate_runs` (batched simulation and `rwp.metrics`), and
# `rwp.report.figures.experiment_figures` (the figures `make reproduce` writes). Nothing is
# written to `results/`.
#
# Change the initial angle `x1_0` (in the spec's unit), the bound `u_bound` (`None` =
# unsaturated), `q21`, or any other key of the sweep/override vocabulary, and re-run a cell.
# With `ipywidgets` installed and a front end attached, the last section offers sliders.

# %%
# %matplotlib inline
import os
from pathlib import Path

import numpy as np
import pandas as pd
from IPython.display import display

from rwp.explore import SHOWN, largest_differences
from rwp.explore import rerun as rerun_spec
from rwp.model import Plant
from rwp.paths import repo_root
from rwp.runs.runner import reference_available
from rwp.spec.load import load_spec

ROOT = repo_root()
EXPERIMENTS = ROOT / "experiments"
RESULTS = Path(os.environ.get("RWP_RESULTS", ROOT / "results")).resolve()

# %% [markdown]
# ## One re-run
#
# `rwp.explore.rerun(name, spec, **changes)`: a change to a key the spec sweeps (Fig. 2's
# `q21`) replaces that sweep's values in a copy of the spec (`model_copy(update=...)`, then
# validated again); any other change is an override handed to `expand`, which applies it
# before the sweep to every run it concerns, exactly as the runner applies the values of a
# reconstructed setup. The helpers live in the package (`rwp/explore.py`, tested there).


# %%
def rerun(name: str, spec, *, with_reference: bool = False, **changes):
    """Re-run in memory, print the timing line; returns (metrics, figures)."""
    result = rerun_spec(name, spec, with_reference=with_reference, **changes)
    print(result.timing())
    return result.metrics, result.figures


def show(metrics: pd.DataFrame, figures: dict, keys: tuple[str, ...] = ("fig2", "fig3")):
    """Display the chosen figures and the main metric columns."""
    for key in keys:
        if key in figures:
            display(figures[key])
    display(metrics[[c for c in SHOWN if c in metrics.columns]])


# %% [markdown]
# ## Fig. 2 as printed
#
# Every value as printed: $x_1(0) = 76°$, $|u| \le 10$, $q_{22} = 12 \times 10^5$ and the
# spec's $q_{21}$ values.

# %%
fig2 = load_spec(EXPERIMENTS / "fig2_as_printed.yaml")
plant2 = Plant(a=fig2.plant.a, b=fig2.plant.b, c=fig2.plant.c, Ts=fig2.plant.Ts)
print(
    fig2.title,
    "| x1(0) =",
    fig2.initial_state.x1,
    fig2.initial_state.unit,
    "| u_bound =",
    fig2.u_bound,
    "| sweep:",
    dict(fig2.sweep),
)
metrics, figures = rerun("fig2_as_printed", fig2)
show(metrics, figures)

# %% [markdown]
# The in-memory run goes through the code that wrote `results/fig2_as_printed/metrics.csv`;
# where that file is present, the two agree:


# %%
def compare_with_results(name: str, metrics: pd.DataFrame) -> None:
    """Largest relative difference between an in-memory run and the committed
    ``metrics.csv`` (:func:`rwp.explore.largest_differences`)."""
    path = RESULTS / name
    shown = path.relative_to(ROOT) if path.is_relative_to(ROOT) else path
    found = largest_differences(metrics, path)
    if found is None:
        print(f"note: no {shown}/metrics.csv (run `make reproduce`); nothing to compare with")
        return
    for column, diff in found.items():
        print(
            f"{column}: largest relative difference, in memory against {shown}: "
            f"{diff:.2g} (the CSV keeps every float exactly)"
        )


compare_with_results("fig2_as_printed", metrics)

# %% [markdown]
# ## Fig. 2 inside the holding limit
#
# With $|u| \le U$ the bar can only be held where $|x_1| \le \arcsin(bU/a)$
# (`Plant.holding_limit`). Start at 90 % of that limit instead of the printed angle:

# %%
bound2 = fig2.u_bound if fig2.u_bound is not None else np.inf
limit_deg = np.degrees(plant2.holding_limit(bound2))
x1_inside = 0.9 * limit_deg
print(f"holding limit for |u| <= {bound2:g}: {limit_deg:.3f} deg; x1(0) = {x1_inside:.3f} deg")
unit = fig2.initial_state.unit
x1_0 = x1_inside if unit == "deg" else np.radians(x1_inside)
metrics, figures = rerun("fig2_as_printed", fig2, x1_0=x1_0)
show(metrics, figures)

# %% [markdown]
# ## Fig. 2 with a bound that can hold the printed angle
#
# Keep $x_1(0)$ as printed and raise the bound to 1.2 times the smallest one that can hold
# it, $U_{\min} = a \sin(x_1(0)) / b$:

# %%
x1_printed = fig2.initial_state.to_rad(fig2.initial_state.x1)
u_min = plant2.a * np.sin(abs(x1_printed)) / plant2.b
print(f"U_min = {u_min:.3f}; using u_bound = {1.2 * u_min:.3f}")
metrics, figures = rerun("fig2_as_printed", fig2, u_bound=1.2 * u_min)
show(metrics, figures)

# %% [markdown]
# ## Fig. 2 with other values of $q_{21}$
#
# A finer sweep across the spec's range of $q_{21}$, from inside the holding limit:

# %%
q21_printed = [float(v) for v in fig2.sweep["q21"]]
q21_fine = np.linspace(min(q21_printed), max(q21_printed), 15)
metrics, figures = rerun("fig2_as_printed", fig2, q21=q21_fine, x1_0=x1_0)
show(metrics, figures)

# %% [markdown]
# ## Fig. 3 as printed
#
# Eq. (33) with $q_{21} = 32 \times 10^6$ against eqs. (34) and (35), scaled by $1/(T_s b)$
# as printed, from $x_1(0) = 76°$ with $|u| \le 10$:

# %%
fig3 = load_spec(EXPERIMENTS / "fig3_as_printed.yaml")
metrics, figures = rerun("fig3_as_printed", fig3)
show(metrics, figures)
compare_with_results("fig3_as_printed", metrics)

# %% [markdown]
# ## Fig. 3: inside the holding limit, ref. [8]'s scaling, another $q_{21}$
#
# `scaling: ref8` is ref. [8]'s $1/b$ in eqs. (34)-(35); `q21` is an override here (Fig. 3
# does not sweep it), applied to the IOC run only.

# %%
metrics, figures = rerun("fig3_as_printed", fig3, x1_0=x1_0)
show(metrics, figures)
metrics, figures = rerun("fig3_as_printed", fig3, x1_0=x1_0, scaling="ref8")
show(metrics, figures)
metrics, figures = rerun("fig3_as_printed", fig3, x1_0=x1_0, scaling="ref8", q21=min(q21_printed))
show(metrics, figures)

# %% [markdown]
# ## With the continuous-time reference
#
# The specs switch the continuous-time reference on (`reference.enabled`); the re-runs above
# leave it off for speed. One re-run with it (`rwp.sim.reference` on the continuous plant eq.
# (2), same sampled controller), drawn dashed in the run's colour, with the `ref_*` columns:

# %%
if reference_available():
    metrics, figures = rerun(
        "fig3_as_printed", fig3, with_reference=fig3.reference.enabled, x1_0=x1_0, scaling="ref8"
    )
    show(metrics, figures, keys=("fig3",))
    display(metrics[["controller", *[c for c in metrics.columns if c.startswith("ref_")]]])
else:
    print("note: rwp.sim.reference is not available; no continuous-time reference")

# %% [markdown]
# ## Sliders
#
# With a front end such as JupyterLab (`make lab`; `ipywidgets` is in the pinned
# environment), the cell below offers sliders for the initial angle, the bound and $q_{21}$ of
# both figures. Without it, change the arguments of `rerun` in the cells above.

# %%
try:
    import ipywidgets as widgets
except ImportError:
    widgets = None

if widgets is None:
    print("ipywidgets is not installed: edit the rerun(...) calls above to explore")
else:
    q21_lo, q21_hi = min(q21_printed), max(q21_printed)

    def explore(
        figure: str,
        x1_0_deg: float,
        u_bound: float,
        unsaturated: bool,
        q21_1e6: float,
        scaling: str,
    ) -> None:
        name, spec = {"fig2": ("fig2_as_printed", fig2), "fig3": ("fig3_as_printed", fig3)}[figure]
        changes = {
            "x1_0": x1_0_deg if spec.initial_state.unit == "deg" else np.radians(x1_0_deg),
            "u_bound": None if unsaturated else u_bound,
        }
        if figure == "fig2":
            changes["q21"] = np.linspace(q21_lo, q21_1e6 * 1e6, 9)
        else:
            changes["q21"] = q21_1e6 * 1e6
            changes["scaling"] = scaling
        show(*rerun(name, spec, **changes), keys=(figure,))

    widgets.interact(
        explore,
        figure=widgets.ToggleButtons(options=["fig2", "fig3"]),
        x1_0_deg=widgets.FloatSlider(
            value=round(float(np.degrees(x1_printed)), 6),
            min=0.5,
            max=90.0,
            step=0.5,
            continuous_update=False,
        ),
        u_bound=widgets.FloatLogSlider(
            value=float(min(bound2, 1e3)), base=10, min=0, max=3, step=0.05, continuous_update=False
        ),
        unsaturated=widgets.Checkbox(value=fig2.u_bound is None),
        q21_1e6=widgets.FloatSlider(
            value=q21_hi / 1e6,
            min=q21_lo / 1e6,
            max=2 * q21_hi / 1e6,
            step=0.5,
            continuous_update=False,
            description="q21 [1e6] (fig2: top of sweep)",
        ),
        scaling=widgets.ToggleButtons(options=["printed", "ref8"]),
    )
