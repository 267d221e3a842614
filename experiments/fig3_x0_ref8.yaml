# Fig. 3, reading: x1(0) = 0.12 rad (ref. [8])
extends: fig3_as_printed.yaml
title: "Fig. 3, reading: x1(0) = 0.12 rad (ref. [8])"
setup: reading
reading: "initial angle x1(0) = 0.12 rad as in ref. [8], everything else as printed"
description: >-
  Section 4.2 and Fig. 3: the IOC Eq. (33) with the appendix's Q (q21 = 32e6, q22 = 12e5)
  against the Lyapunov law Eq. (34) (k1 = 3500, k2 = 135) and the IDA-PBC law Eq. (35) (j1 =
  -1, alpha = 3500, r2 = 135), on the Euler model Eq. (4), N = 1000 samples. Ref. [8] starts
  from x1(0) = 0.12 rad (6.9 deg), inside the holding limit asin(b U / a) = 7.9 deg of |u|
  <= 10; 76 deg is outside it. The LQR (q1 = 1e4, q2 = 1e2, r = 1, its default weights) is a
  baseline not in the paper: u = -K x with K from dlqr on the Euler model Eq. (4) linearised
  at the origin.
initial_state: {x1: 0.12, x2: 0.0, unit: rad}
figure: {kind: fig3, title: "Fig. 3, x1(0) = 0.12 rad (ref. [8])"}
