kind: analysis
analysis: ts_study
title: "Discretisation study: Euler model eq. (4) against the continuous plant eq. (2)"
description: >
  The paper designs and simulates on the Euler model eq. (4) with Ts = 1 ms. This study
  repeats three runs at Ts = 1e-3, 5e-4 and 1e-4 s over the same 0.5 s horizon, (a) with the
  law recomputed at each Ts and (b) with the law at 1 ms while the Euler model is
  sub-stepped, and measures the error against the continuous plant under the same sampled
  law (input held), with its observed order. The runs are ones that are stabilised, so the
  error measures the model and not a fall: the IOC law eq. (33) from 0.12 rad (ref. [8]'s
  initial state) with |u| <= 10 (saturated at first, then not), the same unsaturated, and
  the Lyapunov law eq. (34) in the 1/b form of ref. [8], unsaturated, whose formula does not
  contain Ts, so that (a) is also compared with the continuous-time law.
depends_on: []
config:
  plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
  # 0.5 s: the errors peak by t = 0.28 s (ioc_sat, where the saturation ends; the others
  # by 0.02 s); a 1.0 s horizon gives the same maxima
  # at twice the cost (the reference at Ts = 1e-4 integrates one interval per sample).
  horizon_s: 0.5
  sample_times: [1.0e-3, 5.0e-4, 1.0e-4]
  controller_Ts: 1.0e-3
  substeps: [1, 2, 10]
  rtol: 1.0e-10
  atol: 1.0e-12
  cases:
    - name: ioc_sat
      why: "stabilised despite saturation at the start (the switching instants shift with Ts)"
      controller: {label: IOC, law: ioc, params: {q21: 32.0e+6, q22: 1.2e+6}, options: {f_variant: paper}}
      x1_0: 0.12
      unit: rad
      u_bound: 10.0
    - name: ioc_unsat
      why: "smooth closed loop (no saturation), small angle: the clean case for the order"
      controller: {label: IOC, law: ioc, params: {q21: 32.0e+6, q22: 1.2e+6}, options: {f_variant: paper}}
      x1_0: 0.12
      unit: rad
      u_bound: null
    - name: lyapunov_ref8_unsat
      why: "a law without Ts (1/b of ref. [8]): (a) converges to the continuous-time law"
      controller: {label: Lyapunov, law: lyapunov, params: {k1: 3500.0, k2: 135.0}, options: {scaling: ref8}}
      x1_0: 0.12
      unit: rad
      u_bound: null
      continuous_law: true
