kind: analysis
analysis: theory_checks
title: "Lemmas 1-3 checked numerically: Q, Delta V, inequality (12), cost eq. (24)"
description: >
  Section 3 asks Q = Q^T > 0 (eq. (8)) and proves Delta V < 0 (Lemma 2, eq. (23)) from
  inequality (12) and F* = V(x0) (Lemma 3). These checks evaluate each statement for the Q
  printed in Appendix 1 and for a symmetric positive definite Q with the same second row,
  which gives the same law eq. (33): on a state grid (inequality (12)) and along the
  closed-loop runs of the discrete model eq. (4) for the printed setup (76 deg, |u| <= 10),
  the stabilised setup of ref. [8] (0.12 rad, |u| <= 10), and both unsaturated.
  Section lemma3 (rwp/analyses/lemma3.py): the cost eq. (24) telescoped per run into
  V(x0) - V(x_N) + sum beta^2 (F* = V(x0) fails for every Q by sum beta^2, not by
  truncation); the cost of u = kappa beta over a kappa grid, unsaturated (is the minimum at
  kappa = 1?); F/V(x0) against the q11 that eq. (33) ignores, with the q11 interval where
  Q > 0 and inequality (12) holds near the origin; and Lemma 2's own law u = beta + w
  (eq. (19)) with Delta V checked in the setups that reproduce the figures (75 deg,
  |u| <= 85, q21 = 32e6 and 30e6).
depends_on: []
config:
  q: [[12.0e+3, 2.0e+4], [32.0e+6, 12.0e+5]]   # Appendix 1, line 9 (row-major)
  q11_sym: null        # null: the q11 maximising the linearised decay rate of V (see module)
  plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
  setups:
    - {name: printed, x1_0: 76.0, unit: deg, u_bound: 10.0, n_samples: 1000}
    - {name: printed_unsat, x1_0: 76.0, unit: deg, u_bound: null, n_samples: 1000}
    - {name: stabilised, x1_0: 0.12, unit: rad, u_bound: 10.0, n_samples: 1000}
    - {name: stabilised_unsat, x1_0: 0.12, unit: rad, u_bound: null, n_samples: 1000}
  grid:
    x1_max_rad: 1.5707963267948966
    x2_max_rad_s: 10.0
    n: 401
    radius_min_exp: -8.0
    radius_max_exp: 0.0
    n_radii: 33
    n_angles: 720
  lemma3:
    n_samples: 3000          # 3 s: V(x_N)/V(x0) < 1e-12 is required to count a run converged
    converged_tol: 1.0e-12
    kappa: {start: 0.0, stop: 1.5, step: 0.01}
    kappa_setups: [printed_unsat, stabilised_unsat]
    q11: {lo_factor: 1.0001, hi: 1.0e+13, n: 81}
    lemma2_setups:
      - {name: printed, x1_0: 76.0, unit: deg, u_bound: 10.0, n_samples: 1000}
      - {name: printed_unsat, x1_0: 76.0, unit: deg, u_bound: null, n_samples: 1000}
      - {name: stabilised, x1_0: 0.12, unit: rad, u_bound: 10.0, n_samples: 1000}
      - {name: reconstructed, x1_0: 75.0, unit: deg, u_bound: 85.0, q21: 32.0e+6, n_samples: 1000}
      - {name: reconstructed_q30e6, x1_0: 75.0, unit: deg, u_bound: 85.0, q21: 30.0e+6, n_samples: 1000}
