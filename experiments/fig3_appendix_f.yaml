# Fig. 3, reading: the appendix's f (line 12)
extends: fig3_as_printed.yaml
title: "Fig. 3, reading: the appendix's f (line 12)"
setup: reading
reading: "the controller's f with Ts*a*x2 + x1 in its first row (Appendix 1, line 12), everything else as printed"
description: >-
  Section 4.2 and Fig. 3: the IOC Eq. (33) with the appendix's Q (q21 = 32e6, q22 = 12e5)
  against the Lyapunov law Eq. (34) (k1 = 3500, k2 = 135) and the IDA-PBC law Eq. (35) (j1 =
  -1, alpha = 3500, r2 = 135), on the Euler model Eq. (4), N = 1000 samples. Appendix 1,
  line 12 writes the first row of f as Ts*a*x2 + x1 where Eq. (6) has Ts*x2 + x1; only the
  IOC law uses f, the comparators are as printed. The LQR (q1 = 1e4, q2 = 1e2, r = 1, its
  default weights) is a baseline not in the paper: u = -K x with K from dlqr on the Euler
  model Eq. (4) linearised at the origin.
controllers:   # merged by label onto fig3_as_printed's: only what changes
  - {label: IOC, options: {f_variant: appendix}}
figure: {kind: fig3, title: "Fig. 3, the appendix's f (line 12)"}
