kind: analysis
analysis: limits
title: "Laws against the time-optimal limit under |u| <= U, and the printed setup swung up"
description: >
  Beyond the paper. For each listed Fig. 2 / Fig. 3 experiment that holds the bar, the
  fewest samples any input with |u| <= U needs on the Euler model eq. (4) (CasADi, direct
  multiple shooting, IPOPT, bisection over the number of samples): to reach the origin and
  hold it, and to enter the experiment's settling band and stay (at rest by the run's last
  sample). Each law's settling samples (the experiment's metrics.csv) are given as a ratio
  to it. The unsaturated experiments are not listed: without a bound every state reaches
  the origin in 2 samples, so a ratio to that says nothing. The printed setup (76 deg,
  |u| <= 10, beyond the holding limit asin(b U / a) = 7.9 deg) is handled by a swing law:
  energy pumping u = k_energy (E - a) x2 with E = x2^2/2 + a cos x1, switched to the IOC
  eq. (33) (q21 = 32e6, q22 = 12e5) where |x1| <= theta_catch and |x2| <= omega_catch
  (x1 wrapped to (-pi, pi]); the gains were chosen by hand on this setup (a coarse look at
  k_energy 0.5-10, theta_catch 0.1-0.3 rad, omega_catch 1-4 rad/s: 0.1 rad and 2 rad/s
  settle, larger catch regions miss the first pass or fail). Its minimum-time manoeuvre
  is started from the swing law's trajectory. Horizons are the experiments' own runs
  (1000 samples); for the printed setup the swing law runs 2500 samples (it settles in
  about 1.35 s) and the time-optimal NLPs use 1500 steps (the band problem keeps the bar in
  the band to that sample), with max_iter bounding failed solves, to stay within the
  reproduce budget (a solve costs about linearly in the horizon). The nonlinear MPC
  baseline (not in the paper) runs on the Fig. 3 setups that hold the bar: a 500-sample
  horizon (0.5 s, long enough to span the whole manoeuvre, whose time-optimal length is
  0.33-0.49 s) in 50 blocks of 10 samples with the input held over each block, re-solved
  every block (10 ms) and warm-started; a solve per sample would be 1000 solves per run.
  The weights (q1 = 1 on x1^2, q2 = 1e-3 on x2^2, r = 1e-7 on u^2, terminal 100) were
  chosen by hand for a fast approach (a look at q2 = 1e-2, r = 1e-6, terminal 10 settled
  about 40 % slower). The printed setup is not given to the MPC: a 0.5 s horizon cannot
  see a swing-up. Region of attraction against the possible: on the grid of the roa
  analysis (its states, its 2 s runs and its capture box, rule copied here) at |u| <= 10,
  a state is possible when some admissible input brings the bar upright (x1 wrapped: after
  whole turns) by 1.9 s and holds it; certified by the swing law where it captures the
  state, else by a feasible time-optimal solve (started from the swing law's trajectory,
  then from a linear guess; one of each mirror pair). States whose solves fail at IPOPT's
  iteration limit (80 here, which keeps this part near 20 s) stay unknown: the possible
  fraction is given as a lower and an upper bound. The laws' fractions are the roa
  analysis's, under the same rule: x1 wrapped (rule.wrap_x1, as in roa.yaml; a roa result
  made under the other rule is refused). One
  rule for both, and wrapped, because x1 is an angle: the bar at x1 = 2 pi n is upright,
  and the possible set is necessarily counted that way (a swing-up passes over the top);
  the swing law's fraction with x1 regulated to 0 is given beside it.
depends_on: [fig2_bound85, fig2_reconstructed, fig2_x0_7p6deg, fig2_x0_ref8,
             fig3_bound85, fig3_reconstructed, fig3_x0_7p6deg, fig3_x0_ref8, roa]
config:
  setups: [fig2_bound85, fig2_reconstructed, fig2_x0_7p6deg, fig2_x0_ref8,
           fig3_bound85, fig3_reconstructed, fig3_x0_7p6deg, fig3_x0_ref8]
  headline: {experiment: fig3_x0_7p6deg, controller: IOC}
  solver: {max_iter: 200, check_tol: 1.0e-6}
  printed:
    x1_0_deg: 76.0
    x2_0: 0.0
    u_bound: 10.0
    plant: {a: 78.4, b: 1.08, c: 198.0, Ts: 1.0e-3}
    n_samples: 2500
    nlp_horizon: 1500
    band: {kind: relative, value: 0.02}
    band_limit: true
    controller:
      label: "Swing + IOC"
      law: swing_ioc
      params: {k_energy: 2.0, theta_catch: 0.1, omega_catch: 2.0, q21: 32.0e+6, q22: 12.0e+5}
  mpc:
    setups: [fig3_bound85, fig3_reconstructed, fig3_x0_7p6deg, fig3_x0_ref8]
    blocks: 50
    block: 10
    weights: {q1: 1.0, q2: 1.0e-3, r: 1.0e-7, qf: 100.0}
    max_iter: 100
  roa:
    experiment: roa
    u_bound: 10.0
    rule: {x1_tol_rad: 0.0175, x2_tol_rad_s: 0.1, hold_s: 0.1, wrap_x1: true}   # as roa.yaml
    nlp: true
    max_iter: 80
    controller:
      label: "Swing + IOC"
      law: swing_ioc
      params: {k_energy: 2.0, theta_catch: 0.1, omega_catch: 2.0, q21: 32.0e+6, q22: 12.0e+5}
