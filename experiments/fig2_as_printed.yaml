# Fig. 2 as printed
title: "Fig. 2 as printed"
setup: as_printed
description: >-
  Section 4.1 and Fig. 2: the closed form Eq. (33) with q22 = 12e5 and q21 swept over 5e6
  ... 40e6 (the nine values include the appendix's 32e6), on the Euler model Eq. (4) with a
  = 78.4, b = 1.08, Ts = 1 ms, N = 1000 samples (Appendix 1). Every value as printed: x1(0)
  = 76 deg (Appendix 1, line 6), |u| <= 10 (Section 4), f of Eq. (6).
plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
n_samples: 1000
initial_state: {x1: 76.0, x2: 0.0, unit: deg}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {q22: 1.2e+6}
    options: {f_variant: paper}
sweep:
  q21: [5.0e+6, 1.0e+7, 1.5e+7, 2.0e+7, 2.5e+7, 3.0e+7, 3.2e+7, 3.5e+7, 4.0e+7]
metrics:
  band: {kind: relative, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
reference: {enabled: true}
figure: {kind: fig2, title: "Fig. 2, as printed"}
outputs: {trajectories: true}
