kind: analysis
analysis: roa
title: "Region of attraction under input saturation"
description: >
  For each controller (IOC eq. (33) with the paper's gains q21 = 32e6, q22 = 12e5;
  Lyapunov eq. (34) and IDA-PBC eq. (35), each with the ref. [8] scaling 1/b and the
  printed scaling 1/(Ts b); the LQR baseline, its weights by Bryson's rule) and each bound U on |u|, a grid of initial
  states (x1(0), x2(0)) is simulated on the discrete model eq. (4) and classified as
  stabilised (never diverged; from some sample to the end of the run, for at least hold_s,
  |x1| <= x1_tol_rad and |x2| <= x2_tol_rad_s) or not. This tests the "global asymptotic
  stability" of Section 4.2 under the bound |u| <= 10 of the paper and larger ones.
  The default resolution (21 x 15 states, 2 s runs, half the grid simulated by symmetry)
  keeps make reproduce within its time budget; a finer setting for a detailed map is
  grid: {x1: {min: -3.141592653589793, max: 3.141592653589793, num: 121},
  x2: {min: -20.0, max: 20.0, num: 81}} with n_samples: 4000
  (about 60 times the default cost; run it with --executor dask).
  Runs use the compiled batch simulator (rwp.fast.simulate_fast, equal to rwp.simulate to
  rounding). x1 is tested wrapped to [-pi, pi) (rule.wrap_x1): a bar that goes over the top
  and ends upright at 2 pi n is upright. Every state is also run from four initial states
  perturbed by 1e-12 relative (sensitivity_rel); a state whose runs disagree is reported
  as "sensitive" (its class hangs on rounding: chattering or saturation-held loops, e.g.
  the printed scaling 1/(Ts b) at U = 85), so no class depends on the simulator backend.
depends_on: []
config:
  controllers:
    - {label: IOC, law: ioc, params: {q21: 32.0e+6, q22: 1.2e+6}, options: {f_variant: paper}}
    - {label: Lyapunov (ref8), law: lyapunov, params: {k1: 3500.0, k2: 135.0}, options: {scaling: ref8}}
    - {label: Lyapunov (printed), law: lyapunov, params: {k1: 3500.0, k2: 135.0}, options: {scaling: printed}}
    - {label: IDA-PBC (ref8), law: idapbc, params: {j1: -1.0, alpha: 3500.0, r2: 135.0}, options: {scaling: ref8}}
    - {label: IDA-PBC (printed), law: idapbc, params: {j1: -1.0, alpha: 3500.0, r2: 135.0}, options: {scaling: printed}}
    - {label: LQR, law: lqr, params: {q1: 1.0e+4, q2: 1.0e+2, r: 1.0}}
  lqr_weights: {x1_max_rad: 0.1, x2_max_rad_s: 1.0, u_max: 10.0}   # Bryson's rule for the LQR
  u_bounds: [10.0, 20.0, 50.0, 85.0, null]
  grid:
    x1: {min: -3.141592653589793, max: 3.141592653589793, num: 21}
    x2: {min: -20.0, max: 20.0, num: 15}
  n_samples: 2000
  plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
  # wrap_x1: one rule with limits.yaml (roa.rule.wrap_x1): x1 is an angle, so the bar at
  # x1 = 2 pi n is upright; the limits analysis refuses a roa result made otherwise.
  rule: {x1_tol_rad: 0.0175, x2_tol_rad_s: 0.1, hold_s: 0.1, wrap_x1: true}
  sensitivity_rel: 1.0e-12    # four perturbed runs per state find the sensitive ones
  symmetric: true
  horizon_checkpoints_s: [0.5, 1.0, 1.5]
  chunk_size: 1024
