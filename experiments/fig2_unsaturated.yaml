# Fig. 2, reading: unsaturated
extends: fig2_as_printed.yaml
title: "Fig. 2, reading: unsaturated"
setup: reading
reading: "no bound on u (unsaturated), everything else as printed"
description: >-
  Section 4.1 and Fig. 2: the closed form Eq. (33) with q22 = 12e5 and q21 swept over 5e6
  ... 40e6 (the nine values include the appendix's 32e6), on the Euler model Eq. (4) with a
  = 78.4, b = 1.08, Ts = 1 ms, N = 1000 samples (Appendix 1). Without saturation any angle
  short of horizontal can be held.
u_bound: null
figure: {kind: fig2, title: "Fig. 2, unsaturated"}
