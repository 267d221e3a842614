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
# # The model and the control laws
#
# Montoya, Gil-González, Serra (2020), *Discrete-time inverse optimal control for a reaction
# wheel pendulum: a passivity-based control approach*. Each equation of the paper stands
# next to the `rwp` call that computes it; every number below is computed here, none is
# typed in.

# %%

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
from IPython.display import display

from rwp import controllers
from rwp.appendix import appendix_script, run_appendix
from rwp.controllers.ioc import APPENDIX_Q, ioc_general
from rwp.metrics import Band, summarise
from rwp.model import (
    Plant,
    continuous_rhs,
    discrete_f,
    discrete_g,
    discrete_step,
    linearised,
)
from rwp.paths import repo_root
from rwp.sim import simulate
from rwp.theory import is_symmetric, lyapunov_value, symmetric_eigenvalues

ROOT = repo_root()
print("repository root:", ROOT)

# %% [markdown]
# ## Plant constants
#
# Section 4 takes $a = 78.4\ (\mathrm{rad/s})^2$ and $b = 1.08\ \mathrm{rad/s^2}$ from ref. [8];
# $c$ (the wheel gain) is ref. [8]'s; $T_s$ is Appendix 1's. `rwp.model.Plant()` holds them.

# %%
plant = Plant()
model = {"a": plant.a, "b": plant.b, "Ts": plant.Ts}
pd.Series({"a": plant.a, "b": plant.b, "c": plant.c, "Ts": plant.Ts}, name="Plant()")

# %% [markdown]
# ## Continuous model, eq. (2)
#
# $$\dot x_1 = x_2, \qquad \dot x_2 = a \sin(x_1) - b u$$
#
# `rwp.model.continuous_rhs(x, u, a, b)`:

# %%
x_example = np.array([np.radians(5.0), -0.3])
u_example = 2.0
rhs = continuous_rhs(x_example, u_example, plant.a, plant.b)
display(rhs)

# %% [markdown]
# ## Discrete model, eqs. (3)-(6)
#
# The difference quotient eq. (3), $\dot x \approx (x_{k+1} - x_k)/T_s$, applied to eq. (2)
# gives eq. (4),
#
# $$x_{1,k+1} = T_s x_{2,k} + x_{1,k}, \qquad
#   x_{2,k+1} = T_s a \sin(x_{1,k}) + x_{2,k} - T_s b u_k,$$
#
# written as eq. (5), $x_{k+1} = f(x_k) + g(x_k) u_k$, with eq. (6):
#
# $$f(x_k) = \begin{bmatrix} T_s x_{2,k} + x_{1,k} \\ T_s a \sin(x_{1,k}) + x_{2,k}
#   \end{bmatrix}, \qquad g(x_k) = \begin{bmatrix} 0 \\ -T_s b \end{bmatrix}.$$
#
# Appendix 1 (line 12) uses $T_s a x_{2,k} + x_{1,k}$ in the first row of $f$ instead: the
# `appendix` variant of `discrete_f`.

# %%
f_paper = discrete_f(x_example, plant.a, plant.Ts, "paper")
f_appendix = discrete_f(x_example, plant.a, plant.Ts, "appendix")
g = discrete_g(x_example, plant.b, plant.Ts)
step = discrete_step(x_example, u_example, plant.a, plant.b, plant.Ts)
pd.DataFrame(
    {
        "f, eq. (6)": f_paper,
        "f, Appendix 1": f_appendix,
        "g, eq. (6)": g,
        "x_{k+1}, eq. (4)": step,
        "x_k + Ts * eq. (2)": x_example + plant.Ts * rhs,
    },
    index=["row 1", "row 2"],
)

# %% [markdown]
# The last two columns agree: eq. (4) is one Euler step of eq. (2). At the origin the model
# linearises to $\dot x = A x + B u$, $A = \begin{bmatrix} 0 & 1 \\ a & 0 \end{bmatrix}$,
# $B = \begin{bmatrix} 0 \\ -b \end{bmatrix}$, and its Euler form to $A_d = I + T_s A$,
# $B_d = T_s B$ (`rwp.model.linearised`). The open loop is unstable:

# %%
A, B, Ad, Bd = linearised(plant)
print("A =\n", A, "\neigenvalues of A:", np.linalg.eigvals(A))
print("Ad =\n", Ad, "\n|eigenvalues of Ad|:", np.abs(np.linalg.eigvals(Ad)))

# %% [markdown]
# ## The control laws: the registry
#
# Every law is registered in `rwp.controllers` under a name, with its paper equation, its
# default parameters and its options; experiment specs name laws from this table.

# %%
pd.DataFrame(
    [
        {
            "name": name,
            "equation": d.equation,
            "description": d.description,
            "defaults": d.defaults,
            "options": {k: list(v) for k, v in d.options.items()},
        }
        for name in controllers.names()
        for d in [controllers.get(name)]
    ]
).set_index("name")

# %% [markdown]
# ## Inverse optimal control, eqs. (8)-(11)
#
# $$h(x_k) = g^T(x_k) Q f(x_k) \quad (8a), \qquad
#   j(x_k) = \tfrac12 g^T(x_k) Q g(x_k) \quad (8b),$$
#
# $$\mathcal V(x_k) = \tfrac12 x_k^T Q x_k \quad (9), \qquad
#   u_k = \beta(x_k) + w_k \quad (10), \qquad
#   \beta(x_k) = -(I + j(x_k))^{-1} h(x_k) \quad (11).$$
#
# The paper's $Q$ is Appendix 1's, line 9, `rwp.controllers.ioc.APPENDIX_Q`. Eq. (8) asks for
# $Q = Q^T > 0$; the printed $Q$ is not symmetric (`rwp.theory.is_symmetric`), and the
# quadratic form eq. (9) only sees its symmetric part, whose eigenvalues are:

# %%
Q = np.array(APPENDIX_Q)
print("Q =\n", Q)
print("symmetric:", is_symmetric(Q))
print("eigenvalues of (Q + Q^T)/2:", symmetric_eigenvalues(Q))
print("V(x_example), eq. (9):", lyapunov_value(x_example, Q))

# %% [markdown]
# `rwp.controllers.ioc.ioc_general(f, g, Q)` evaluates eqs. (8a), (8b), (11) with $w_k = 0$
# for any control-affine model; on the RWP model eq. (6):

# %%
beta = ioc_general(f_paper, g[:, None], Q)
display(beta)

# %% [markdown]
# ## The closed form, eq. (33)
#
# With $g = [0, -T_s b]^T$ the first row of $Q$ is multiplied by zero, and eq. (11) becomes
#
# $$u_k = \frac{T_s b \left(q_{21}(T_s x_{2k} + x_{1k})
#   + q_{22}(T_s a \sin(x_{1k}) + x_{2k})\right)}{1 + \tfrac12 q_{22} (T_s b)^2} \quad (33)$$
#
# registered as `ioc`; the general form is registered as `ioc_general`. On a grid of
# states the two agree, for either drift, and $q_{11}, q_{12}$ play no part:

# %%
x1_grid, x2_grid = np.meshgrid(np.radians(np.linspace(-30, 30, 61)), np.linspace(-3, 3, 41))
x1_flat, x2_flat = x1_grid.ravel(), x2_grid.ravel()
n_states = x1_flat.size
batch_model = {k: np.full(n_states, v) for k, v in model.items()}
ioc = controllers.get("ioc")
ioc_gen = controllers.get("ioc_general")
rows = []
for variant in ("paper", "appendix"):
    closed = ioc.law(
        x1_flat, x2_flat, ioc.resolve_params(None, n_states), batch_model, f_variant=variant
    )
    for q11, q12 in ((Q[0, 0], Q[0, 1]), (0.0, 0.0), (1e9, -5e8)):
        p = ioc_gen.resolve_params(
            {"q11": q11, "q12": q12, "q21": Q[1, 0], "q22": Q[1, 1]}, n_states
        )
        general = ioc_gen.law(x1_flat, x2_flat, p, batch_model, f_variant=variant)
        rows.append(
            {
                "f_variant": variant,
                "q11": q11,
                "q12": q12,
                "max |eq. (33) - eqs. (8)-(11)|": np.max(np.abs(closed - general)),
                "max |u|": np.max(np.abs(closed)),
            }
        )
pd.DataFrame(rows)

# %% [markdown]
# ## The comparators, eqs. (34) and (35)
#
# Lyapunov-based control of ref. [8] and IDA-PBC of ref. [14], as printed:
#
# $$u_k = \frac{1}{T_s b}\left(k_1 x_{1k} + k_2 x_{2k} + 2 a \sin(x_{1k})\right) \quad (34),
#   \qquad k_1 = 3500,\ k_2 = 135,$$
#
# $$u_k = \frac{1}{T_s b}\left(-j_1 \alpha x_{1k} + r_2 x_{2k} + a \sin(x_{1k})\right)
#   \quad (35), \qquad j_1 = -1,\ \alpha = 3500,\ r_2 = 135.$$
#
# Ref. [8] writes the factor as $1/b$ (continuous time, no $T_s$). The option `scaling`
# selects `printed` ($1/(T_s b)$) or `ref8` ($1/b$). The two laws share their linear part
# and differ by $a \sin(x_1)$ times the factor:

# %%
rows = []
for scaling in ("printed", "ref8"):
    u_law = {}
    for name in ("lyapunov", "idapbc"):
        d = controllers.get(name)
        u_law[name] = d.law(
            x1_flat, x2_flat, d.resolve_params(None, n_states), batch_model, scaling=scaling
        )
    rows.append(
        {
            "scaling": scaling,
            "max |u| eq. (34)": np.max(np.abs(u_law["lyapunov"])),
            "max |u| eq. (35)": np.max(np.abs(u_law["idapbc"])),
            "max |(34) - (35)|": np.max(np.abs(u_law["lyapunov"] - u_law["idapbc"])),
        }
    )
pd.DataFrame(rows)

# %% [markdown]
# ## The holding limit
#
# The bar can be held still at $x_1$ only if eq. (2) has an equilibrium there,
# $a \sin(x_1) = b u$; with $|u| \le U$ that needs
#
# $$|x_1| \le \arcsin\left(\frac{b U}{a}\right)$$
#
# (`Plant.holding_limit(U)`). Section 4 bounds $|u| \le 10$; the paper's initial angle is
# $x_1(0) = 76°$ (Appendix 1, line 6).

# %%
U = 10.0
limit_deg = np.degrees(plant.holding_limit(U))
print(f"holding limit for |u| <= {U:g}: {limit_deg:.3f} deg")

angles = np.linspace(0.0, 90.0, 361)
fig, ax = plt.subplots(figsize=(6.5, 3.2), layout="constrained")
ax.plot(angles, plant.a * np.sin(np.radians(angles)), label=r"$a \sin x_1$")
ax.axhline(plant.b * U, color="C1", ls="--", label=rf"$b U$, $U = {U:g}$")
ax.axvline(limit_deg, color="0.4", ls=":", label=f"holding limit {limit_deg:.2f}°")
ax.set_xlabel(r"$x_1$ [deg]")
ax.set_ylabel(r"[rad/s$^2$]")
ax.legend()
ax.grid(True, lw=0.4)
plt.show()

# %% [markdown]
# ## Appendix 1: the printed script, run
#
# `rwp.appendix.run_appendix()` runs the general law eqs. (8)-(11) with Appendix 1's drift
# and non-symmetric $Q$, $x_1(0) = 76°$, $|u| \le 10$, $N = 1000$, through
# `rwp.sim.simulate`. `rwp.appendix.appendix_script()` is a line-by-line
# transcription of the MATLAB loop, as an independent check.

# %%
appendix = run_appendix()
script = appendix_script()
print("max |x1 run_appendix - x1 script|:", np.max(np.abs(appendix.x1[0] - script.x1)))
print("max |x2 run_appendix - x2 script|:", np.max(np.abs(appendix.x2[0] - script.x2)))
summary = summarise(appendix, Band(), Band())
pd.Series(
    {
        "x1(0) [deg]": np.degrees(appendix.x1[0, 0]),
        "x1 at the last sample [deg]": np.degrees(appendix.x1[0, -1]),
        "max |x1| [deg]": np.degrees(np.nanmax(np.abs(appendix.x1[0]))),
        "fraction of samples at the bound": summary["frac_at_bound"][0],
        "settled (2 % band)": summary["settled"][0],
        "fell (|x1| > 90 deg)": summary["fell"][0],
    },
    name="Appendix 1",
)

# %%
k = np.arange(appendix.n_samples)
fig, (ax1, ax2) = plt.subplots(2, 1, figsize=(7, 5), sharex=True, layout="constrained")
ax1.plot(k, np.degrees(appendix.x1[0]), label="$x_1$, Appendix 1")
for sign in (1, -1):
    ax1.axhline(sign * limit_deg, color="0.4", ls=":", lw=1)
ax1.axhline(0, color="k", lw=0.6)
ax1.set_ylabel(r"$x_1$ [deg]")
ax1.set_title(f"Appendix 1 run: dotted = holding limit ±{limit_deg:.2f}°")
ax1.grid(True, lw=0.4)
ax2.plot(k, appendix.u[0], color="C1")
ax2.set_ylabel("$u$")
ax2.set_xlabel("samples $k$")
ax2.grid(True, lw=0.4)
plt.show()

# %% [markdown]
# From 76° the bound $|u| \le 10$ cannot hold the bar: the starting angle lies far outside
# the holding limit, the control sits at its bound, and the bar falls instead of returning
# to the upright (the table above gives the measured angles).
#
# ## Inside the holding limit
#
# Ref. [8] starts at $x_1(0) = 0.12$ rad. From there the same bounded laws, run through
# the same simulator, settle (settling time in a 2 % band of $|x_1(0)|$ by
# `rwp.metrics.summarise`):

# %%
x0 = np.array([[0.12, 0.0]])
runs = {
    "ioc, eq. (33)": simulate("ioc", x0, 1000, u_bound=U),
    "ioc, Appendix 1 f": simulate("ioc", x0, 1000, options={"f_variant": "appendix"}, u_bound=U),
    "lyapunov, eq. (34), 1/b": simulate(
        "lyapunov", x0, 1000, options={"scaling": "ref8"}, u_bound=U
    ),
    "idapbc, eq. (35), 1/b": simulate("idapbc", x0, 1000, options={"scaling": "ref8"}, u_bound=U),
}
table = pd.DataFrame(
    {
        label: {
            key: summarise(traj)[key][0]
            for key in ("settling_time_s", "overshoot_pct", "peak_abs_u", "fell")
        }
        for label, traj in runs.items()
    }
).T
display(table)

# %%
fig, ax = plt.subplots(figsize=(7, 3.5), layout="constrained")
for label, traj in runs.items():
    ax.plot(np.arange(traj.n_samples), traj.x1[0], label=label)
ax.set_xlabel("samples $k$")
ax.set_ylabel("$x_1$ [rad]")
ax.set_title(f"From x1(0) = {x0[0, 0]:g} rad, |u| <= {U:g}")
ax.legend()
ax.grid(True, lw=0.4)
plt.show()
