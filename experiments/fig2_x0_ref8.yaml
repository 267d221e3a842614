# Fig. 2, reading: x1(0) = 0.12 rad (ref. [8])
extends: fig2_as_printed.yaml
title: "Fig. 2, reading: x1(0) = 0.12 rad (ref. [8])"
setup: reading
reading: "initial angle x1(0) = 0.12 rad as in ref. [8], everything else as printed"
description: >-
  Section 4.1 and Fig. 2: the closed form Eq. (33) with q22 = 12e5 and q21 swept over 5e6
  ... 40e6 (the nine values include the appendix's 32e6), on the Euler model Eq. (4) with a
  = 78.4, b = 1.08, Ts = 1 ms, N = 1000 samples (Appendix 1). Ref. [8] starts from x1(0) =
  0.12 rad (6.9 deg), inside the holding limit asin(b U / a) = 7.9 deg of |u| <= 10; 76 deg
  is outside it.
initial_state: {x1: 0.12, x2: 0.0, unit: rad}
figure: {kind: fig2, title: "Fig. 2, x1(0) = 0.12 rad (ref. [8])"}
