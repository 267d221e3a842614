kind: analysis
analysis: robustness
title: "Parametric robustness: nominal designs on plants with a, b off by up to 20 %"
description: >
  Every controller keeps its design model at the nominal a = 78.4, b = 1.08 (Section 4,
  after ref. [8]) while the simulated plant eq. (4) has a and b perturbed by up to +-20 %:
  a 9 x 9 grid (containing the nominal plant) and 200 uniform Monte Carlo draws
  (numpy Generator, seed 20200401). Each perturbed plant starts at rest at half of its own
  holding limit, x1(0) = 0.5 asin(b U / a) with |u| <= 10 (start.mode holding_fraction; the
  nominal plant starts at 3.96 deg, near ref. [8]'s 0.12 rad = 6.9 deg): every start can be
  held, so the fraction stabilised measures the effect of the a, b mismatch on each law and
  not the holding limit (start.mode: fixed with initial_state gives the fixed start). Each
  run is classified with the rule of the roa analysis and measured with
  rwp.metrics.summarise. The LQR weights follow Bryson's rule (lqr_weights: x1_max = 0.1
  rad, x2_max = 1 rad/s, u_max = 10 give q1 = 1e4, q2 = 1e2, r = 1). A finer setting:
  perturbation {grid_num: 41, mc_samples: 5000}.
depends_on: []
config:
  controllers:
    - {label: IOC, law: ioc, params: {q21: 32.0e+6, q22: 1.2e+6}, options: {f_variant: paper}}
    - {label: Lyapunov (ref8), law: lyapunov, params: {k1: 3500.0, k2: 135.0}, options: {scaling: ref8}}
    - {label: Lyapunov (printed), law: lyapunov, params: {k1: 3500.0, k2: 135.0}, options: {scaling: printed}}
    - {label: IDA-PBC (ref8), law: idapbc, params: {j1: -1.0, alpha: 3500.0, r2: 135.0}, options: {scaling: ref8}}
    - {label: IDA-PBC (printed), law: idapbc, params: {j1: -1.0, alpha: 3500.0, r2: 135.0}, options: {scaling: printed}}
    - {label: LQR, law: lqr, params: {q1: 1.0e+4, q2: 1.0e+2, r: 1.0}}
  initial_state: {x1: 0.12, x2: 0.0, unit: rad}   # sign of x1(0) and x2(0); x1(0) from start
  start: {mode: holding_fraction, fraction: 0.5}
  lqr_weights: {x1_max_rad: 0.1, x2_max_rad_s: 1.0, u_max: 10.0}   # Bryson's rule
  u_bound: 10.0
  n_samples: 2000
  plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
  perturbation: {max_rel: 0.2, grid_num: 9, mc_samples: 200, seed: 20200401}
  rule: {x1_tol_rad: 0.0175, x2_tol_rad_s: 0.1, hold_s: 0.1}
  band: {kind: relative, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
  chunk_size: 4096
