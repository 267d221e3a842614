# Fig. 3 as printed
title: "Fig. 3 as printed"
setup: as_printed
description: >-
  Section 4.2 and Fig. 3: the IOC Eq. (33) with the appendix's Q (q21 = 32e6, q22 = 12e5)
  against the Lyapunov law Eq. (34) (k1 = 3500, k2 = 135) and the IDA-PBC law Eq. (35) (j1 =
  -1, alpha = 3500, r2 = 135), on the Euler model Eq. (4), N = 1000 samples. Every value as
  printed: x1(0) = 76 deg (Appendix 1, line 6), |u| <= 10 (Section 4), f of Eq. (6),
  comparators scaled by 1/(Ts b) as in Eqs. (34)-(35). The LQR (q1 = 1e4, q2 = 1e2, r = 1,
  its default weights) is a baseline not in the paper: u = -K x with K from dlqr on the
  Euler model Eq. (4) linearised at the origin.
plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
n_samples: 1000
initial_state: {x1: 76.0, x2: 0.0, unit: deg}
u_bound: 10.0
controllers:
  - label: IOC
    law: ioc
    params: {q21: 3.2e+7, q22: 1.2e+6}
    options: {f_variant: paper}
  - label: Lyapunov
    law: lyapunov
    params: {k1: 3500.0, k2: 135.0}
    options: {scaling: printed}
  - label: IDA-PBC
    law: idapbc
    params: {j1: -1.0, alpha: 3500.0, r2: 135.0}
    options: {scaling: printed}
  - label: LQR
    law: lqr
    params: {q1: 1.0e+4, q2: 1.0e+2, r: 1.0}
metrics:
  band: {kind: relative, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
reference: {enabled: true}
figure: {kind: fig3, title: "Fig. 3, as printed"}
outputs: {trajectories: true}
