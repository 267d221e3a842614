kind: analysis
analysis: robustness
title: "Parametric robustness: nominal designs on plants with a, b off by up to 20 %"
description: >
  Every controller keeps its design model at the nominal a = 78.4, b = 1.08 (Section 4,
  after ref. [8]) while the simulated plant eq. (4) has a and b perturbed by up to +-20 %:
  a 9 x 9 grid (containing the nominal plant) and 200 uniform Monte Carlo draws
  (numpy Generator, seed 20200401). From ref. [8]'s x(0) = (0.12 rad, 0) with |u| <= 10,
  each run is classified with the rule of the roa analysis and measured with
  rwp.metrics.summarise. Where a perturbed plant has a sin(0.12) > b U the state cannot be
  held at all (column holdable). A finer setting: perturbation {grid_num: 41,
  mc_samples: 5000}.
depends_on: []
config:
  controllers:
    - {label: IOC, law: ioc, params: {q21: 32.0e+6, q22: 1.2e+6}, options: {f_variant: paper}}
    - {label: Lyapunov (ref8), law: lyapunov, params: {k1: 3500.0, k2: 135.0}, options: {scaling: ref8}}
    - {label: Lyapunov (printed), law: lyapunov, params: {k1: 3500.0, k2: 135.0}, options: {scaling: printed}}
    - {label: IDA-PBC (ref8), law: idapbc, params: {j1: -1.0, alpha: 3500.0, r2: 135.0}, options: {scaling: ref8}}
    - {label: IDA-PBC (printed), law: idapbc, params: {j1: -1.0, alpha: 3500.0, r2: 135.0}, options: {scaling: printed}}
    - {label: LQR, law: lqr, params: {q1: 1.0e+4, q2: 1.0e+2, r: 1.0}}
  initial_state: {x1: 0.12, x2: 0.0, unit: rad}
  u_bound: 10.0
  n_samples: 2000
  plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
  perturbation: {max_rel: 0.2, grid_num: 9, mc_samples: 200, seed: 20200401}
  rule: {x1_tol_rad: 0.0175, x2_tol_rad_s: 0.1, hold_s: 0.1}
  band: {kind: relative, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
  chunk_size: 4096
