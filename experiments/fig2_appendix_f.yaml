# Fig. 2, reading: the appendix's f (line 12)
extends: fig2_as_printed.yaml
title: "Fig. 2, reading: the appendix's f (line 12)"
setup: reading
reading: "the controller's f with Ts*a*x2 + x1 in its first row (Appendix 1, line 12), everything else as printed"
description: >-
  Section 4.1 and Fig. 2: the closed form Eq. (33) with q22 = 12e5 and q21 swept over 5e6
  ... 40e6 (the nine values include the appendix's 32e6), on the Euler model Eq. (4) with a
  = 78.4, b = 1.08, Ts = 1 ms, N = 1000 samples (Appendix 1). Appendix 1, line 12 writes
  the first row of f as Ts*a*x2 + x1 where Eq. (6) has Ts*x2 + x1.
controllers:   # merged by label onto fig2_as_printed's: only what changes
  - {label: IOC, options: {f_variant: appendix}}
figure: {kind: fig2, title: "Fig. 2, the appendix's f (line 12)"}
