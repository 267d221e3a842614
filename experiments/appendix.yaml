# Appendix 1 of the paper exactly as printed (the MATLAB/OCTAVE script).
title: "Appendix 1 as printed"
setup: as_printed
reading: "Appendix 1 line by line: general IOC (Eqs. (8)-(11)), appendix f, appendix Q, 76 deg, |u| <= 10, N = 1000"
description: >-
  The script of Appendix 1: N = 1000 samples (line 2), a = 78.4, b = 1.08 (line 3),
  x1(0) = 76 deg, x2(0) = 0 (line 6), Ts = 1e-3 (line 8), the non-symmetric
  Q = [12e3, 2e4; 32e6, 12e5] (line 9), the controller's drift with Ts*a*x2 + x1 in its
  first row (line 12, f_variant appendix), h = g'Qf, j = g'Qg/2, u = -(1 + j)^-1 h
  (lines 15-17, Eqs. (8a), (8b), (11)), u clipped to [-10, 10] (lines 18-22) and the Euler
  update of Eq. (4) (lines 23-25).
plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
n_samples: 1000
initial_state: {x1: 76.0, x2: 0.0, unit: deg}
u_bound: 10.0
controllers:
  - label: IOC (Appendix 1)
    law: ioc_general
    params: {q11: 1.2e+4, q12: 2.0e+4, q21: 3.2e+7, q22: 1.2e+6}
    options: {f_variant: appendix}
metrics:
  band: {kind: relative, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
reference: {enabled: true}
figure: {kind: none}
outputs: {trajectories: true}
