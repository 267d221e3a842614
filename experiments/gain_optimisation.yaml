kind: analysis
analysis: gains
title: "Gain optimisation of eq. (33): ISE and settling time under |u| <= 10"
description: >
  The paper's future work (Section 5): choose q21, q22 of the inverse optimal control
  eq. (33) to minimise the ISE of x1, and separately its settling time (2 % band), with the
  input saturated at |u| <= U, from the printed initial state (x1(0) = 76 deg, Section 4
  and Appendix 1), from ref. [8]'s (0.12 rad) and from the reconstructed one (7.6 deg).
  The cost is mapped on a 21 x 21 grid of log10 gains (the landscape), then
  scipy.optimize.differential_evolution (seed 0) refines it within the same box, its first
  population the best grid points. From 76 deg with |u| <= 10 the bar falls for every
  gain, since a sin(76 deg) = 76.1 exceeds b U = 10.8. A finer setting: landscape
  num: 81 on both axes and optimiser {population: 20, maxiter: 60}.
depends_on: []
config:
  cases:
    - {label: printed 76 deg, x1: 76.0, x2: 0.0, unit: deg, u_bound: 10.0}
    - {label: ref8 0.12 rad, x1: 0.12, x2: 0.0, unit: rad, u_bound: 10.0}
    - {label: reconstructed 7.6 deg, x1: 7.6, x2: 0.0, unit: deg, u_bound: 10.0}
  objectives: [ise, settling_time]
  f_variant: paper
  paper_gains: {q21: 32.0e+6, q22: 1.2e+6}
  landscape:
    log10_q21: {min: 5.0, max: 9.0, num: 21}
    log10_q22: {min: 4.0, max: 8.0, num: 21}
  optimiser: {seed: 0, population: 10, maxiter: 10, tol: 1.0e-9, init: landscape}
  n_samples: 1000
  plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
  band: {kind: relative, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
  chunk_size: 4096
