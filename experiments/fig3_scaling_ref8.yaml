# Fig. 3, reading: comparators scaled by 1/b (ref. [8])
extends: fig3_as_printed.yaml
title: "Fig. 3, reading: comparators scaled by 1/b (ref. [8])"
setup: reading
reading: "comparators Eqs. (34)-(35) scaled by 1/b as in ref. [8] instead of the printed 1/(Ts b), everything else as printed"
description: >-
  Section 4.2 and Fig. 3: the IOC Eq. (33) with the appendix's Q (q21 = 32e6, q22 = 12e5)
  against the Lyapunov law Eq. (34) (k1 = 3500, k2 = 135) and the IDA-PBC law Eq. (35) (j1 =
  -1, alpha = 3500, r2 = 135), on the Euler model Eq. (4), N = 1000 samples. Ref. [8]
  designs the Lyapunov law in continuous time, u = (1/b)(k1 x1 + k2 x2 + 2 a sin x1), with
  no Ts. The LQR (q1 = 1e4, q2 = 1e2, r = 1, its default weights) is a baseline not in the
  paper: u = -K x with K from dlqr on the Euler model Eq. (4) linearised at the origin.
controllers:   # merged by label onto fig3_as_printed's: only what changes
  - {label: Lyapunov, options: {scaling: ref8}}
  - {label: IDA-PBC, options: {scaling: ref8}}
figure: {kind: fig3, title: "Fig. 3, comparators scaled by 1/b (ref. [8])"}
