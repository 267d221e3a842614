# Fig. 3, reading: unsaturated
extends: fig3_as_printed.yaml
title: "Fig. 3, reading: unsaturated"
setup: reading
reading: "no bound on u (unsaturated), everything else as printed"
description: >-
  Section 4.2 and Fig. 3: the IOC Eq. (33) with the appendix's Q (q21 = 32e6, q22 = 12e5)
  against the Lyapunov law Eq. (34) (k1 = 3500, k2 = 135) and the IDA-PBC law Eq. (35) (j1 =
  -1, alpha = 3500, r2 = 135), on the Euler model Eq. (4), N = 1000 samples. Without
  saturation any angle short of horizontal can be held; the comparators' printed 1/(Ts b)
  scaling then acts at full gain. The LQR (q1 = 1e4, q2 = 1e2, r = 1, its default weights)
  is a baseline not in the paper: u = -K x with K from dlqr on the Euler model Eq. (4)
  linearised at the origin.
u_bound: null
figure: {kind: fig3, title: "Fig. 3, unsaturated"}
