# Fig. 3, reading: |u| <= 85
extends: fig3_as_printed.yaml
title: "Fig. 3, reading: |u| <= 85"
setup: reading
reading: "bound |u| <= 85, large enough to hold the bar at 76 deg (a/b = 72.6), everything else as printed"
description: >-
  Section 4.2 and Fig. 3: the IOC Eq. (33) with the appendix's Q (q21 = 32e6, q22 = 12e5)
  against the Lyapunov law Eq. (34) (k1 = 3500, k2 = 135) and the IDA-PBC law Eq. (35) (j1 =
  -1, alpha = 3500, r2 = 135), on the Euler model Eq. (4), N = 1000 samples. Holding the bar
  at 76 deg needs b U >= a sin(76 deg), U >= 70.4; with U = 85 >= a/b = 72.6 the bound can
  hold it at any angle up to horizontal. The LQR (q1 = 1e4, q2 = 1e2, r = 1, its default
  weights) is a baseline not in the paper: u = -K x with K from dlqr on the Euler model Eq.
  (4) linearised at the origin.
u_bound: 85.0
figure: {kind: fig3, title: "Fig. 3, |u| <= 85"}
