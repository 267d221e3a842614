# Fig. 3 in the setup ranked first by the reconstruction search (experiments/search.yaml).
extends: fig3_as_printed.yaml
title: "Fig. 3, reconstructed (found after the fact by the reconstruction search)"
setup: reconstructed
reading: "Rank 1 of results/search/ranked.csv: x1(0), |u| bound, f variant, comparator scaling, Fig. 3 q21 and band value found after the fact, not what the authors ran"
description: >-
  Found after the fact by the reconstruction search, not what the authors ran. The IOC Eq.
  (33) (q22 = 12e5, q21 one of the Fig. 2 values) against the Lyapunov law Eq. (34) (k1 =
  3500, k2 = 135) and the IDA-PBC law Eq. (35) (j1 = -1, alpha = 3500, r2 = 135), with the
  initial angle, the saturation bound, the first row of f, the comparators' scaling (1/(Ts
  b) printed or 1/b of ref. [8]), the IOC's q21 and the settling-band value of the grid
  point that reproduces the most Fig. 2 and Fig. 3 claims (results/search/ranked.csv, rank
  1). The band kind is fixed here to the kind of that point (absolute, in rad). The LQR (q1
  = 1e4, q2 = 1e2, r = 1, its default weights) is a baseline not in the paper: u = -K x with
  K from dlqr on the Euler model Eq. (4) linearised at the origin.
depends_on: [search]
metrics:
  band: {kind: absolute, value: 0.01}
  x2_band: {kind: relative, value: 0.02}
figure: {kind: fig3, title: "Fig. 3, reconstructed (search rank 1, found after the fact)"}
reconstructed_from:
  experiment: search
  rank: 1
  apply:
    x1_0: setup_x1_0_deg
    u_bound: setup_u_bound
    f_variant: setup_f_variant
    scaling: setup_scaling
    q21: setup_fig3_q21
    band_value: setup_band_value
