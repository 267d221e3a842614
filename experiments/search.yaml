kind: analysis
analysis: search
title: "Reconstruction search over the readings the paper leaves open"
description: >
  The paper leaves open the initial angle against the saturation bound (x1(0) = 76 deg
  cannot be held with |u| <= 10: the holding limit is asin(b U / a) = 7.9 deg), the first
  row of f (eq. (6): Ts x2 + x1; Appendix 1: Ts a x2 + x1), the scaling of eqs. (34)-(35)
  (printed 1/(Ts b); ref. [8] 1/b), which of the Fig. 2 values of q21 Fig. 3 used, and the
  settling band. Every point of this grid is scored against the Fig. 2 and Fig. 3 claims of
  claims.yaml with the code of rwp check, and the points are ranked. The best points become
  the reconstructed setups fig2_reconstructed and fig3_reconstructed: found after the fact
  by this search, not what the authors ran.
  Scoring: a grid point scores the number of observables it reproduces. The claims
  fig3_ioc_370ms ("about 370 ms") and fig3_ioc_360ms_conclusion ("about 360 ms", the
  conclusions) read the same IOC settling time of Fig. 3 off one curve: they are one
  observable (config.observables) and count once, as reproduced when both are. Times are
  compared in whole samples (360 samples reproduce "about 400 samples +- 10 %"; a value at
  a tolerance edge passes). Ties are broken by the fit (mean |measured - published| /
  tolerance over the approx claims, capped at 10; smaller first), then by grid order.
  ranked.csv also keeps score_claims (every claim counted). The tie set (all points at the
  best score) is reported as a region, with the best setup for Fig. 2 alone, Fig. 3 alone
  and both, in summary.json under "region" and, as counts and ranges, in region.json.
  Identifiability (config.identifiability): the bar sees only b u, so the comparators see
  (b, U) only through b U and the IOC through b U and its gain kappa(b) (exact; see
  rwp/analyses/identifiability.py). Beyond the main grid (x1(0) to 96 deg, U to 110, at the
  printed a and b) the search scores coarse stages: x1(0) up to 179 deg, other b (up to
  b = 1e4, where kappa reaches its limit 2/Ts) and other a, in rounds at the best point's a
  and b, extending the b and a lists while their ends tie, then a fine stage around the
  best point. identifiability.csv gives each unknown's tied range and whether it closes;
  profiles.csv the best score against each value (the others free); tie_points.csv the tie
  set; the *_printed_a files the same at the printed a; best_guess.json the stated best
  guess, found after the fact.
depends_on: []
config:
  x1_0_deg: {start: 1.0, stop: 96.0, step: 1.0}
  x1_0_rad_extra: [0.12]                      # ref. [8]'s initial angle
  u_bound: {start: 10.0, stop: 110.0, step: 5.0}
  include_unbounded: true
  f_variant: [paper, appendix]
  scaling: [printed, ref8]
  q21: [5.0e+6, 10.0e+6, 15.0e+6, 20.0e+6, 25.0e+6, 30.0e+6, 32.0e+6, 35.0e+6, 40.0e+6]
  q22: 1.2e+6
  bands:
    - {kind: relative, value: 0.02}
    - {kind: absolute, value: 0.01}
    - {kind: absolute, value: 0.02}
  x2_band: {kind: relative, value: 0.02}
  n_samples: 1000
  plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
  claims:                                     # the Fig. 2 and Fig. 3 claims of claims.yaml
    - fig2_fastest_settling
    - fig2_first_order_below_30e6
    - fig2_overshoot_above_30e6
    - fig2_u_saturates
    - fig2_x2_at_least_500ms
    - fig3_ioc_370ms
    - fig3_ioc_360ms_conclusion
    - fig3_lyapunov_470ms
    - fig3_idapbc_470ms
    - fig3_comparators_overlap
    - fig3_comparators_overshoot
    - fig3_ioc_no_overshoot
    - fig3_ioc_110_samples_faster
    - fig3_ioc_faster
  observables:                                # claims on one observable count once
    - [fig3_ioc_370ms, fig3_ioc_360ms_conclusion]
  top: 200
  chunk_size: 50000
  identifiability:                            # stages beyond the main grid (coarse)
    b: [0.27, 2.16, 8.64]                     # plant b (1e4 = b -> inf added)
    a: [39.2, 58.8, 98.0, 156.8]               # plant a
    x1_0_deg: {start: 34.0, stop: 106.0, step: 8.0}
    b_times_u: {start: 43.2, stop: 129.6, step: 10.8}   # b U; U = 40 ... 120 at b = 1.08
    domain_x1_0_deg: {start: 103.0, stop: 179.0, step: 4.0}   # printed a, b; x1(0) < 180 deg
    extend: 3
