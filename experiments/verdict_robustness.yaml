kind: analysis
analysis: verdict_robustness
title: "Robustness of each verdict under perturbations of arbitrary choices and of the printed parameters"
description: >-
  Every claim x simulation experiment of the Fig. 2, Fig. 3 and Appendix specs is evaluated
  again with one arbitrary choice changed at a time: the continuous-time reference instead
  of the Euler model Eq. (4); the settling band halved and doubled; the other band kind
  (2 % of |x1(0)| <-> 0.01 rad); N doubled. A verdict that changes under one of them is
  fragile (results/claims.csv: robustness, flipped_by). These were chosen from the choices
  the paper leaves open or that this replication made, before looking at which verdicts
  they flip. The initial angle of the reconstructed setups 1 deg up and down (the search's
  grid step) was added after a first look, to show how far the reconstruction's angle can
  be trusted. Apart from them (family printed, results/claims.csv: printed_ts_sensitive),
  the paper's own printed parameters: Ts halved (declared with the first choices, before any
  result was seen) and, added after it showed that Ts matters, Ts divided by ten, plant and controller re-discretised (Eq.
  (33) depends on Ts) with N scaled so the horizon in seconds is the same. A verdict that
  flips there hangs on a value the paper prints, not on a choice of this replication.
  Apart again (family reading: a reading of the paper, not a printed parameter), the
  printed gain scaling 1/(Ts b) of the comparators Eqs. (34)-(35) swapped for ref. [8]'s
  1/b (and back, in the ref. [8] reading).
depends_on:
  - appendix
  - fig2_as_printed
  - fig2_appendix_f
  - fig2_bound85
  - fig2_unsaturated
  - fig2_x0_7p6deg
  - fig2_x0_ref8
  - fig2_reconstructed
  - fig3_as_printed
  - fig3_appendix_f
  - fig3_bound85
  - fig3_scaling_ref8
  - fig3_unsaturated
  - fig3_x0_7p6deg
  - fig3_x0_ref8
  - fig3_reconstructed
config:
  experiments: ["fig2_*", "fig3_*", "appendix"]
  perturbations:
    - name: continuous_reference
      kind: reference
      description: "the continuous-time reference (zero-order hold on the nonlinear plant) instead of the Euler model"
    - name: band_halved
      kind: band_scale
      factor: 0.5
      description: "the settling band halved"
    - name: band_doubled
      kind: band_scale
      factor: 2.0
      description: "the settling band doubled"
    - name: band_other_kind
      kind: band_kind
      values: {relative: 0.02, absolute: 0.01}
      description: "the other band kind: 0.01 rad instead of 2 % of |x1(0)|, or 2 % instead of 0.01 rad"
    - name: n_doubled
      kind: n_scale
      factor: 2.0
      description: "N doubled (2000 samples)"
    - name: x1_0_plus_1deg
      kind: x1_0_shift
      shift_deg: 1.0
      experiments: ["*_reconstructed"]
      description: "reconstructed setups only: the initial angle 1 deg larger (the search's grid step)"
    - name: x1_0_minus_1deg
      kind: x1_0_shift
      shift_deg: -1.0
      experiments: ["*_reconstructed"]
      description: "reconstructed setups only: the initial angle 1 deg smaller (the search's grid step)"
    # The paper's printed parameters (family printed), reported apart from the choices above;
    # the gain scaling is a reading (family reading), apart from both.
    - name: ts_halved
      kind: ts_scale
      factor: 0.5
      family: printed
      description: "Ts halved (0.5 ms), plant and controller re-discretised, N doubled (same horizon in seconds)"
    - name: ts_tenth
      kind: ts_scale
      factor: 0.1
      family: printed
      description: "Ts divided by ten (0.1 ms), plant and controller re-discretised, N times ten (same horizon in seconds)"
    - name: gain_scaling_other
      kind: scaling
      scaling: other
      family: reading
      experiments: ["fig3_*"]
      description: "the comparators' printed gain scaling 1/(Ts b) swapped for ref. [8]'s 1/b (1/(Ts b) in the ref. [8] reading)"
