# Fig. 2, reading: the appendix's f (line 12)
title: "Fig. 2, reading: the appendix's f (line 12)"
setup: reading
reading: "the controller's f with Ts*a*x2 + x1 in its first row (Appendix 1, line 12), everything else as printed"
description: >-
  Section 4.1 and Fig. 2: the closed form Eq. (33) with q22 = 12e5 and q21 swept over 5e6
  ... 40e6 (the nine values include the appendix's 32e6), on the Euler model Eq. (4) with a
  = 78.4, b = 1.08, Ts = 1 ms, N = 1000 samples (Appendix 1). Appendix 1, line 12 writes
  the first row of f as Ts*a*x2 + x1 where Eq. (6) has Ts*x2 + x1.
plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
n_samples: 1000
initial_state: {x1: 76.0, x2: 0.0, unit: deg}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {q22: 12.0e5}
    options: {f_variant: appendix}
sweep:
  q21: [5.0e6, 10.0e6, 15.0e6, 20.0e6, 25.0e6, 30.0e6, 32.0e6, 35.0e6, 40.0e6]
metrics:
  band: {kind: relative, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
reference: {enabled: true}
figure: {kind: fig2, title: "Fig. 2, the appendix's f (line 12)"}
outputs: {trajectories: true}
