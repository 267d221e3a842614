# Fig. 2, reading: |u| <= 85
extends: fig2_as_printed.yaml
title: "Fig. 2, reading: |u| <= 85"
setup: reading
reading: "bound |u| <= 85, large enough to hold the bar at 76 deg (a/b = 72.6), everything else as printed"
description: >-
  Section 4.1 and Fig. 2: the closed form Eq. (33) with q22 = 12e5 and q21 swept over 5e6
  ... 40e6 (the nine values include the appendix's 32e6), on the Euler model Eq. (4) with a
  = 78.4, b = 1.08, Ts = 1 ms, N = 1000 samples (Appendix 1). Holding the bar at 76 deg
  needs b U >= a sin(76 deg), U >= 70.4; with U = 85 >= a/b = 72.6 the bound can hold it at
  any angle up to horizontal.
u_bound: 85.0
figure: {kind: fig2, title: "Fig. 2, |u| <= 85"}
