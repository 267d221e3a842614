# Published claims of Montoya, Gil-González & Serra (2020), one checkable statement per entry.
# Schema: rwp/claims/schema.py. Evaluated by `rwp check` on every experiment (spec in this
# folder, results in results/<stem>/) whose setup is listed; verdicts go to results/claims.csv.
#
# Tolerances were fixed from the paper's wording, before any result was looked at:
# - "about X" (a value read off a figure): +-10 % of X.
# - a count stated without "about" ("110 samples"): +-10 samples, because the two times it is
#   the difference of are printed to 10 ms.
# - "at least X" read off a figure: >= X - 10 %.
# - "no overshoot" / "first-order-like": overshoot <= 1 % of |x1(0)|, below a line width at the
#   figures' scale; "overshoot" / "second-order-like": overshoot > 1 %.
# - "overlapping" curves: max |x1_a - x1_b| <= 1 % of |x1(0)| (drawn on top of each other).
# - theory statements are exact (a matrix is symmetric or not), except where a finite run
#   stands for an infinite sum (Lemma 3: 1 %).
# Settling times use each experiment's band (default 2 % of |x1(0)|); seconds throughout.
claims:
  # ------------------------------------------------------------------ Fig. 2 (Section 4.1)
  - id: fig2_fastest_settling
    where:
      section: "Section 4.1, Fig. 2(a)"
      quote: "the lowest time to stabilize the system is about 400 samples, i.e., 400 ms"
    statement: "The fastest settling time over the q21 sweep is about 400 samples (0.4 s)."
    source: {kind: metrics, figure: [fig2]}
    measure:
      select: {column: settling_time_s, where: {law: ioc}, aggregate: min}
    compare: {op: approx, value: 0.4, rel: 0.10}
    unit: s
    tolerance_note: "'about 400 samples' read off Fig. 2(a): +-10 %."

  - id: fig2_first_order_below_30e6
    where:
      section: "Section 4.1, Fig. 2(a)"
      quote: "Values for the gain q22 lower than 30x10^6 produce responses ... such as a first-order dynamical system"
    statement: "Every run with q21 < 30e6 approaches zero without overshoot (first-order-like)."
    source: {kind: metrics, figure: [fig2]}
    measure:
      select: {column: overshoot_pct, where: {law: ioc, q21: {lt: 3.0e+7}}, aggregate: max}
    compare: {op: le, value: 1.0}
    unit: "%"
    tolerance_note: "No visible overshoot: at most 1 % of |x1(0)|, below a line width in Fig. 2(a)."

  - id: fig2_overshoot_above_30e6
    where:
      section: "Section 4.1, Fig. 2(a)"
      quote: "while values greater than these produce responses similar to second-order dynamical systems"
    statement: "Every run with q21 > 30e6 overshoots zero (second-order-like)."
    source: {kind: metrics, figure: [fig2]}
    measure:
      select: {column: overshoot_pct, where: {law: ioc, q21: {gt: 3.0e+7}}, aggregate: min}
    compare: {op: gt, value: 1.0}
    unit: "%"
    tolerance_note: "A visible overshoot: more than 1 % of |x1(0)|, the same threshold as above."

  - id: fig2_u_saturates
    where:
      section: "Section 4.1, Fig. 2(c)"
      quote: "the control input is saturated to its bounds"
    statement: "In every run of the sweep the control input reaches its saturation bound."
    source: {kind: metrics, figure: [fig2]}
    measure:
      select: {column: frac_at_bound, where: {law: ioc}, aggregate: min}
    compare: {op: gt, value: 0.0}
    # The statement is about u, not the bar: a run whose bar fell still shows whether u
    # reached its bound (it does), so fallen runs do not decide this claim.
    fallen_runs: ignore
    applies_when:
      - where: {u_bound: {finite: true}}
        otherwise: "u has no bound in this experiment, so there is no bound for it to reach."
    tolerance_note: "Qualitative: at least one sample at the bound in every run (none: fails)."

  - id: fig2_x2_at_least_500ms
    where:
      section: "Section 4.1, Fig. 2(b)"
      quote: "the convergence of the angular speed to the origin ... takes at least 500 ms in the best scenario"
    statement: "The fastest x2 settling time over the sweep is at least 500 ms (and finite)."
    source: {kind: metrics, figure: [fig2]}
    measure:
      select: {column: x2_settling_time_s, where: {law: ioc}, aggregate: min}
    compare: {op: ge, value: 0.5, rel: 0.10}
    unit: s
    tolerance_note: "'at least 500 ms' read off Fig. 2(b): >= 500 ms - 10 %; x2 band 2 % of max |x2|."

  # ------------------------------------------------------------------ Fig. 3 (Section 4.2)
  - id: fig3_ioc_370ms
    where:
      section: "Section 4.2, Fig. 3"
      quote: "the proposed inverse optimal control approach reaches the reference signal in about 370 ms"
    statement: "The IOC eq. (33) settles in about 370 ms."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select: {column: settling_time_s, where: {law: ioc}, aggregate: only}
    compare: {op: approx, value: 0.37, rel: 0.10}
    unit: s
    tolerance_note: "'about 370 ms' read off Fig. 3: +-10 %."

  - id: fig3_ioc_360ms_conclusion
    where:
      section: "Section 5 (Conclusions)"
      quote: "the proposed controller stabilized the system in about 360 ms"
    statement: "The IOC eq. (33) settles in about 360 ms."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select: {column: settling_time_s, where: {law: ioc}, aggregate: only}
    compare: {op: approx, value: 0.36, rel: 0.10}
    unit: s
    tolerance_note: "'about 360 ms': +-10 %, the same rule as the 370 ms of Section 4.2."

  - id: fig3_lyapunov_470ms
    where:
      section: "Section 4.2, Fig. 3"
      quote: "these controllers take about 470 ms to establish around the reference"
    statement: "The Lyapunov law eq. (34) settles in about 470 ms."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select: {column: settling_time_s, where: {law: lyapunov}, aggregate: only}
    compare: {op: approx, value: 0.47, rel: 0.10}
    unit: s
    note_chattering: true
    tolerance_note: "'about 470 ms' read off Fig. 3: +-10 %."

  - id: fig3_idapbc_470ms
    where:
      section: "Section 4.2, Fig. 3"
      quote: "these controllers take about 470 ms to establish around the reference"
    statement: "The IDA-PBC law eq. (35) settles in about 470 ms."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select: {column: settling_time_s, where: {law: idapbc}, aggregate: only}
    compare: {op: approx, value: 0.47, rel: 0.10}
    unit: s
    note_chattering: true
    tolerance_note: "'about 470 ms' read off Fig. 3: +-10 %."

  - id: fig3_comparators_overlap
    where:
      section: "Section 4.2, Fig. 3"
      quote: "the Lyapunov-based and the passivity-based approaches have the same numerical performances since the angular position are overlapping"
    statement: "The x1 curves of eqs. (34) and (35) overlap sample by sample."
    source: {kind: trajectories, figure: [fig3]}
    measure:
      pair:
        left: {column: x1, where: {law: lyapunov}}
        right: {column: x1, where: {law: idapbc}}
        align_on: k
        relative: true
    compare: {op: le, value: 0.01}
    unit: "of |x1(0)|"
    note_chattering: true
    tolerance_note: "Overlapping in a plot: max |x1_Lyap - x1_IDA| <= 1 % of |x1(0)|."

  - id: fig3_comparators_overshoot
    where:
      section: "Section 4.2, Fig. 3"
      quote: "the comparative approaches present an overpass to the reference signal"
    statement: "Both comparators, eqs. (34) and (35), overshoot zero."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select:
        column: overshoot_pct
        where: {law: {in: [lyapunov, idapbc]}}
        aggregate: min
    compare: {op: gt, value: 1.0}
    unit: "%"
    note_chattering: true
    tolerance_note: "A visible overshoot: more than 1 % of |x1(0)|."

  - id: fig3_ioc_no_overshoot
    where:
      section: "Section 4.2, Fig. 3"
      quote: "the proposed method does not present this behavior"
    statement: "The IOC eq. (33) approaches zero without overshoot."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select: {column: overshoot_pct, where: {law: ioc}, aggregate: only}
    compare: {op: le, value: 1.0}
    unit: "%"
    tolerance_note: "No visible overshoot: at most 1 % of |x1(0)|."

  - id: fig3_ioc_110_samples_faster
    where:
      section: "Section 5 (Conclusions)"
      quote: "the comparative approaches make it in 470 ms, i.e., 110 samples before"
    statement: "The IOC settles 110 samples (110 ms) before the faster of the two comparators."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select:
        column: settling_time_s
        where: {law: {in: [lyapunov, idapbc]}}
        aggregate: min
      minus: {column: settling_time_s, where: {law: ioc}, aggregate: only}
    compare: {op: approx, value: 0.110, abs: 0.010}
    unit: s
    note_chattering: true
    applies_when:
      - where: {law: lyapunov, diverged: false}
        rows: any
        otherwise: "The premise fails: the Lyapunov law eq. (34) diverges in this experiment (its state grows without bound), so there are no regulating comparators for the IOC to be faster than."
      - where: {law: idapbc, diverged: false}
        rows: any
        otherwise: "The premise fails: the IDA-PBC law eq. (35) diverges in this experiment (its state grows without bound), so there are no regulating comparators for the IOC to be faster than."
    tolerance_note: "A count without 'about': +-10 samples, the printing precision of 470 and 360 ms."

  - id: fig3_ioc_faster
    where:
      section: "Section 4.2, Fig. 3"
      quote: "which demonstrates its superiority in performance"
    statement: "The IOC settles strictly before both comparators."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select:
        column: settling_time_s
        where: {law: {in: [lyapunov, idapbc]}}
        aggregate: min
      minus: {column: settling_time_s, where: {law: ioc}, aggregate: only}
    compare: {op: gt, value: 0.0}
    unit: s
    note_chattering: true
    applies_when:
      - where: {law: lyapunov, diverged: false}
        rows: any
        otherwise: "The premise fails: the Lyapunov law eq. (34) diverges in this experiment (its state grows without bound), so there are no regulating comparators for the IOC to be faster than."
      - where: {law: idapbc, diverged: false}
        rows: any
        otherwise: "The premise fails: the IDA-PBC law eq. (35) diverges in this experiment (its state grows without bound), so there are no regulating comparators for the IOC to be faster than."
    tolerance_note: "Qualitative: any positive margin; an IOC that does not settle fails."

  # ------------------------------------------------------------------ Appendix 1
  - id: appendix_regulates
    where:
      section: "Appendix 1"
      quote: "the MATLAB/OCTAVE implementation of the proposed inverse optimal control to regulate state variables"
    statement: "The appendix script, run as printed, regulates x1 to zero within its N samples."
    source: {kind: metrics, experiments: ["appendix*"]}
    measure:
      select: {column: settled, aggregate: all}
    compare: {op: eq, value: true}
    fallen_runs: ignore
    setups: [as_printed]
    tolerance_note: "Exact: the run settles in the experiment's band or it does not."

  # ------------------------------------------------------------------ Theory (Section 3)
  - id: q_printed_symmetric
    where:
      section: "Section 3, Definition 1 and Appendix 1, line 9"
      quote: "being Q a symmetry positive definite matrix, i.e., Q = Q^T > 0"
    statement: "The printed Q = [12e3, 2e4; 32e6, 12e5] is symmetric."
    source: {kind: summary, analysis: theory_checks, key: q_printed_symmetric}
    compare: {op: eq, value: true}
    setups: [as_printed]
    tolerance_note: "Exact: a matrix is symmetric or it is not."

  - id: q_printed_positive_definite
    where:
      section: "Section 3, Definition 1 and Appendix 1, line 9"
      quote: "being Q a symmetry positive definite matrix, i.e., Q = Q^T > 0"
    statement: "x^T Q x > 0 for x != 0: the symmetric part of the printed Q has a positive smallest eigenvalue."
    source: {kind: summary, analysis: theory_checks, key: q_printed_sym_min_eig}
    compare: {op: gt, value: 0.0}
    setups: [as_printed]
    tolerance_note: "Exact sign of an eigenvalue of a 2x2 matrix."

  - id: lemma2_v_decreases
    where:
      section: "Section 3.2, Lemma 2, eq. (23)"
      quote: "Delta V = 1/2 (f~^T Q f~ - x^T Q x) - ||w||^2 < 0"
    statement: "V = 1/2 x^T Q x (printed Q) decreases at every step of the closed-loop trajectory."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: as_printed, key: lemma2_frac_dV_nonneg_printed_printed, label: printed}
        - {setup: reading, key: lemma2_frac_dV_nonneg_printed_unsat_printed, label: printed_unsat}
        - {setup: reading, key: lemma2_frac_dV_nonneg_stabilised_printed, label: stabilised}
        - {setup: reading, key: lemma2_frac_dV_nonneg_stabilised_unsat_printed, label: stabilised_unsat}
    compare: {op: eq, value: 0.0}
    setups: [as_printed, reading]
    tolerance_note: "Exact: the fraction of steps with Delta V >= 0 must be zero."

  - id: ineq12_holds
    where:
      section: "Section 3, Definition 2, inequality (12)"
      quote: "(f + g beta)^T Q (f + g beta) <= x^T Q x"
    statement: "Inequality (12) (printed Q) holds at every state of the checked grid."
    source: {kind: summary, analysis: theory_checks, key: ineq12_violation_fraction_printed}
    compare: {op: eq, value: 0.0}
    setups: [as_printed]
    tolerance_note: "Exact: the fraction of grid states violating (12) must be zero."

  - id: ineq12_holds_near_origin
    where:
      section: "Section 3, Definition 2, inequality (12)"
      quote: "The dynamical system (7) exhibits passivity properties if there is a matrix Q such that the following inequality is held"
    statement: "No state violating inequality (12) (printed Q) lies arbitrarily close to the origin."
    source: {kind: summary, analysis: theory_checks, key: ineq12_violation_reaches_origin_printed}
    compare: {op: eq, value: false}
    setups: [as_printed]
    tolerance_note: "Exact: whether the violating set reaches the origin."

  - id: lemma3_cost_equals_v0
    where:
      section: "Section 3.3, Lemma 3"
      quote: "the optimal solution for the functional cost is F* = V(x0)"
    statement: "The cost eq. (24) (printed Q) accumulated along the closed loop equals V(x0)."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: as_printed, key: lemma3_cost_over_V0_printed_printed, label: printed}
        - {setup: reading, key: lemma3_cost_over_V0_printed_unsat_printed, label: printed_unsat}
        - {setup: reading, key: lemma3_cost_over_V0_stabilised_printed, label: stabilised}
        - {setup: reading, key: lemma3_cost_over_V0_stabilised_unsat_printed, label: stabilised_unsat}
    compare: {op: approx, value: 1.0, rel: 0.01}
    setups: [as_printed, reading]
    tolerance_note: "Equality, compared at 1 % of V(x0) as first set; the gap is not truncation (F = V(x0) + sum beta^2 on a converged run): see lemma3_cost_equals_v0_converged."

  # The same theory statements under one more reading: Q replaced by the symmetric positive
  # definite matrix with the printed second row (eq. (33) uses only q21 and q22, so the control
  # law is the same; results/theory/ builds it). Added after the printed-Q claims, with the
  # same pre-set rules (exact; Lemma 3: 1 %), to separate what fails because the printed Q is
  # not symmetric from what fails for any Q.
  - id: q_sym_equivalent_exists
    where:
      section: "Section 3, Definition 1, after eq. (8b)"
      quote: "being Q a symmetry positive definite matrix, i.e., Q = Q^T > 0"
    statement: "A symmetric positive definite Q gives the same control law eq. (33) as the printed Q."
    source: {kind: summary, analysis: theory_checks, key: q_sym_positive_definite}
    compare: {op: eq, value: true}
    setups: [reading]
    tolerance_note: "Exact: the smallest eigenvalue of the constructed Q is positive or not."

  - id: lemma2_v_decreases_qsym
    where:
      section: "Section 3.2, Lemma 2, eq. (23)"
      quote: "Delta V = 1/2 (f~^T Q f~ - x^T Q x) - ||w||^2 < 0"
    statement: "V = 1/2 x^T Q x with the symmetric equivalent Q decreases at every step of the closed loop."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: reading, key: lemma2_frac_dV_nonneg_printed_qsym, label: printed}
        - {setup: reading, key: lemma2_frac_dV_nonneg_printed_unsat_qsym, label: printed_unsat}
        - {setup: reading, key: lemma2_frac_dV_nonneg_stabilised_qsym, label: stabilised}
        - {setup: reading, key: lemma2_frac_dV_nonneg_stabilised_unsat_qsym, label: stabilised_unsat}
    compare: {op: eq, value: 0.0}
    setups: [reading]
    tolerance_note: "Exact: the fraction of steps with Delta V >= 0 must be zero."

  - id: ineq12_holds_qsym
    where:
      section: "Section 3, Definition 2, inequality (12)"
      quote: "(f + g beta)^T Q (f + g beta) <= x^T Q x"
    statement: "Inequality (12) with the symmetric equivalent Q holds at every state of the checked grid."
    source: {kind: summary, analysis: theory_checks, key: ineq12_violation_fraction_qsym}
    compare: {op: eq, value: 0.0}
    setups: [reading]
    tolerance_note: "Exact: the fraction of grid states violating (12) must be zero."

  - id: lemma3_cost_equals_v0_qsym
    where:
      section: "Section 3.3, Lemma 3"
      quote: "the optimal solution for the functional cost is F* = V(x0)"
    statement: "The cost eq. (24) with the symmetric equivalent Q accumulated along the closed loop equals V(x0)."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: reading, key: lemma3_cost_over_V0_printed_qsym, label: printed}
        - {setup: reading, key: lemma3_cost_over_V0_printed_unsat_qsym, label: printed_unsat}
        - {setup: reading, key: lemma3_cost_over_V0_stabilised_qsym, label: stabilised}
        - {setup: reading, key: lemma3_cost_over_V0_stabilised_unsat_qsym, label: stabilised_unsat}
    compare: {op: approx, value: 1.0, rel: 0.01}
    setups: [reading]
    tolerance_note: "Equality, compared at 1 % of V(x0) as first set; the gap is not truncation (F = V(x0) + sum beta^2 on a converged run): see lemma3_cost_equals_v0_converged."

  # ------------------------------------------------------------------ Lemmas 2-3, examined
  # Computed by rwp/analyses/lemma3.py (results/theory/: cost_decomposition, kappa_curve,
  # kappa_minimum, lemma2_law). Tolerances set before these results were computed:
  # - an identity that holds up to rounding (Lemma 3's F* = V(x0) on a run that has
  #   converged, V(x_N) <= 1e-12 V(x0)): |F - V(x0)| / V(x0) <= 1e-9, far above the rounding
  #   of a 3000-term double sum and the 1e-12 truncation, so no truncation excuse remains;
  # - "beta minimises the cost": the minimiser of the cost of u = kappa beta on a kappa grid
  #   of step 0.01 within 0.05 (five grid steps) of kappa = 1;
  # - Delta V < 0 along a run: exact, as for lemma2_v_decreases.
  - id: lemma3_cost_equals_v0_converged
    where:
      section: "Section 3.3, Lemma 3"
      quote: "the optimal solution for the functional cost is F* = V(x0)"
    statement: "Along a run of u = beta that has converged (V(x_N) <= 1e-12 V(x0)), the cost eq. (24) equals V(x0)."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: reading, key: lemma3_gap_over_V0_printed_unsat_printed, label: printed_unsat}
        - {setup: reading, key: lemma3_gap_over_V0_stabilised_unsat_printed, label: stabilised_unsat}
        - {setup: reading, key: lemma3_gap_over_V0_printed_unsat_qsym, label: printed_unsat_qsym}
        - {setup: reading, key: lemma3_gap_over_V0_stabilised_unsat_qsym, label: stabilised_unsat_qsym}
    compare: {op: approx, value: 0.0, abs: 1.0e-9}
    unit: "of V(x0)"
    setups: [reading]
    tolerance_note: "Identity up to rounding on a converged run: |F - V(x0)|/V(x0) <= 1e-9 (no truncation left)."

  - id: lemma3_beta_minimises_cost
    where:
      section: "Section 3.3, Lemma 3, eqs. (28)-(31)"
      quote: "which confirms control function initially defined in (11) as an optimal control law since it minimizes the functional cost (24)"
    statement: "Among the scaled laws u = kappa beta (0 <= kappa <= 1.5, unsaturated), kappa = 1 gives the smallest cost eq. (24)."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: reading, key: kappa_min_abs_dev_printed_unsat_printed, label: printed_unsat}
        - {setup: reading, key: kappa_min_abs_dev_stabilised_unsat_printed, label: stabilised_unsat}
        - {setup: reading, key: kappa_min_abs_dev_printed_unsat_qsym, label: printed_unsat_qsym}
        - {setup: reading, key: kappa_min_abs_dev_stabilised_unsat_qsym, label: stabilised_unsat_qsym}
    compare: {op: le, value: 0.05}
    setups: [reading]
    tolerance_note: "|kappa_min - 1| <= 0.05: five steps of the 0.01 kappa grid."

  - id: lemma2_own_law_v_decreases
    where:
      section: "Section 3.2, Lemma 2, eqs. (19) and (23)"
      quote: "The system (7) is asymptotically stable in the sense of Lyapunov with the control input (10) if w_k is defined as w_k = -y~_k"
    statement: "With Lemma 2's own law u = beta + w (eq. (19)), V = 1/2 x^T Q x decreases at every step, also in the setups that reproduce the figures."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: as_printed, key: lemma2_law_frac_dV_nonneg_printed_beta_plus_w_printed, label: printed}
        - {setup: reading, key: lemma2_law_frac_dV_nonneg_printed_unsat_beta_plus_w_printed, label: printed_unsat}
        - {setup: reading, key: lemma2_law_frac_dV_nonneg_printed_unsat_beta_plus_w_qsym, label: printed_unsat_qsym}
        - {setup: reading, key: lemma2_law_frac_dV_nonneg_stabilised_beta_plus_w_qsym, label: stabilised_qsym}
        - {setup: reconstructed, key: lemma2_law_frac_dV_nonneg_reconstructed_beta_plus_w_printed, label: reconstructed}
        - {setup: reconstructed, key: lemma2_law_frac_dV_nonneg_reconstructed_beta_plus_w_qsym, label: reconstructed_qsym}
        - {setup: reconstructed, key: lemma2_law_frac_dV_nonneg_reconstructed_q30e6_beta_plus_w_qsym, label: reconstructed_q30e6_qsym}
    compare: {op: eq, value: 0.0}
    setups: [as_printed, reading, reconstructed]
    tolerance_note: "Exact: the fraction of steps with Delta V >= 0 must be zero."

  - id: lemma2_v_decreases_reconstructed
    where:
      section: "Section 3.2, Lemma 2, eq. (23)"
      quote: "Delta V = 1/2 (f~^T Q f~ - x^T Q x) - ||w||^2 < 0"
    statement: "With the implemented law u = beta (eq. (33)), V decreases at every step in the setups that reproduce the figures (75 deg, |u| <= 85)."
    source:
      kind: summary
      analysis: theory_checks
      keys:
        - {setup: reconstructed, key: lemma2_law_frac_dV_nonneg_reconstructed_beta_printed, label: reconstructed}
        - {setup: reconstructed, key: lemma2_law_frac_dV_nonneg_reconstructed_beta_qsym, label: reconstructed_qsym}
        - {setup: reconstructed, key: lemma2_law_frac_dV_nonneg_reconstructed_q30e6_beta_qsym, label: reconstructed_q30e6_qsym}
    compare: {op: eq, value: 0.0}
    setups: [reconstructed]
    tolerance_note: "Exact: the fraction of steps with Delta V >= 0 must be zero."

  - id: gas_ioc_runs
    where:
      section: "Section 3.2 (Lemma 2) and Section 4.2"
      quote: "all of them have global asymptotic stability properties for the closed-loop operation"
    statement: "Every simulated run of the IOC (eq. (33) or eqs. (8)-(11)), from any initial state, settles."
    source: {kind: metrics}
    measure:
      select: {column: decided_settled, where: {law: {in: [ioc, ioc_general]}}, aggregate: all}
    compare: {op: eq, value: true}
    fallen_runs: ignore
    tolerance_note: "Exact: one run that does not settle contradicts global asymptotic stability."
    # Judged on the decision horizon (decided_settled): a run not settled within N is run
    # on to 20 s (rwp.runs.horizon), since "did not settle within N" is not "unstable".

  - id: gas_lyapunov_runs
    where:
      section: "Section 4.2"
      quote: "all of them have global asymptotic stability properties for the closed-loop operation"
    statement: "Every simulated run of the Lyapunov law eq. (34) settles."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select: {column: decided_settled, where: {law: lyapunov}, aggregate: all}
    compare: {op: eq, value: true}
    fallen_runs: ignore
    tolerance_note: "Exact: one run that does not settle contradicts global asymptotic stability."
    # Judged on the decision horizon (decided_settled): a run not settled within N is run
    # on to 20 s (rwp.runs.horizon), since "did not settle within N" is not "unstable".

  - id: gas_idapbc_runs
    where:
      section: "Section 4.2"
      quote: "all of them have global asymptotic stability properties for the closed-loop operation"
    statement: "Every simulated run of the IDA-PBC law eq. (35) settles."
    source: {kind: metrics, figure: [fig3]}
    measure:
      select: {column: decided_settled, where: {law: idapbc}, aggregate: all}
    compare: {op: eq, value: true}
    fallen_runs: ignore
    tolerance_note: "Exact: one run that does not settle contradicts global asymptotic stability."
    # Judged on the decision horizon (decided_settled): a run not settled within N is run
    # on to 20 s (rwp.runs.horizon), since "did not settle within N" is not "unstable".

  - id: gas_ioc_region
    where:
      section: "Section 3.2 (Lemma 2)"
      quote: "the system (7) is globally asymptotically stable in x_k = 0"
    statement: "The IOC eq. (33) stabilises every initial state of the region-of-attraction grid at |u| <= 10."
    source: {kind: table, analysis: roa, table: basin_area}
    measure:
      select: {column: fraction, where: {controller: "IOC", u_bound: 10.0}, aggregate: only}
    compare: {op: eq, value: 1.0}
    setups: [as_printed]
    tolerance_note: "Exact: global means the whole grid (fraction 1)."

  - id: gas_lyapunov_region
    where:
      section: "Section 4.2"
      quote: "all of them have global asymptotic stability properties for the closed-loop operation"
    statement: "The Lyapunov law eq. (34) stabilises every initial state of the region-of-attraction grid at |u| <= 10."
    source: {kind: table, analysis: roa, table: basin_area}
    measure:
      select: {column: fraction, where: {controller: "Lyapunov (printed)", u_bound: 10.0}, aggregate: only}
    compare: {op: eq, value: 1.0}
    setups: [as_printed]
    tolerance_note: "Exact: global means the whole grid (fraction 1)."

  - id: gas_idapbc_region
    where:
      section: "Section 4.2"
      quote: "all of them have global asymptotic stability properties for the closed-loop operation"
    statement: "The IDA-PBC law eq. (35) stabilises every initial state of the region-of-attraction grid at |u| <= 10."
    source: {kind: table, analysis: roa, table: basin_area}
    measure:
      select: {column: fraction, where: {controller: "IDA-PBC (printed)", u_bound: 10.0}, aggregate: only}
    compare: {op: eq, value: 1.0}
    setups: [as_printed]
    tolerance_note: "Exact: global means the whole grid (fraction 1)."

  - id: wheel_speed_to_zero
    where:
      section: "Section 2.1"
      quote: "the speed position of the wheel will tend to zero when the angular position of the pendulum reach the equilibrium point"
    statement: "In every run that settles, the wheel speed at the end is near zero."
    source: {kind: metrics}
    measure:
      select:
        expr: "abs(final_wheel_speed) / peak_abs_wheel_speed"
        # the paper's controllers only: the LQR baseline of the Fig. 3 specs is not in the paper
        where:
          settled: true
          peak_abs_wheel_speed: {gt: 0.0}
          law: {in: [ioc, ioc_general, lyapunov, idapbc]}
        aggregate: max
    compare: {op: le, value: 0.05}
    unit: "of peak"
    fallen_runs: ignore
    applies_when:
      - where:
          settled: true
          law: {in: [ioc, ioc_general, lyapunov, idapbc]}
        rows: any
        otherwise: "No run of the paper's laws settles in this experiment, so there is no settled run whose final wheel speed could be judged."
    tolerance_note: "'tends to zero' within one run: the final speed at most 5 % of its peak."

  # ------------------------------------------------------------------ The lemmas, measured
  # Rows that measure each lemma's own statement on the run where it can hold: the
  # unsaturated printed setup (76 deg, no bound), with the symmetric Q that gives the same
  # law eq. (33) (results/theory/, rwp/analyses/theory_checks.py and lemma3.py). Added after
  # the claims above, with their tolerances (Lemma 3: 1 % of V(x0); Lemma 2: exact).
  - id: lemma3_gap_unsaturated
    where:
      section: "Section 3.3, Lemma 3"
      quote: "the optimal solution for the functional cost is F* = V(x0)"
    statement: "On the unsaturated run with the symmetric Q, the cost eq. (24) is V(x0): the gap F - V(x0) = sum beta^2 is zero (measured: sum beta^2 / V(x0))."
    source: {kind: summary, analysis: theory_checks, key: lemma3_sum_beta_sq_over_V0_printed_unsat_qsym}
    compare: {op: approx, value: 0.0, abs: 0.01}
    unit: "of V(x0)"
    setups: [reading]
    tolerance_note: "Equality at 1 % of V(x0), as lemma3_cost_equals_v0; F = V(x0) + sum beta^2 on this converged run."

  - id: lemma3_kappa_star_unsaturated
    where:
      section: "Section 3.3, Lemma 3, eqs. (28)-(31)"
      quote: "which confirms control function initially defined in (11) as an optimal control law since it minimizes the functional cost (24)"
    statement: "On the unsaturated run with the symmetric Q, the cost of u = kappa beta is smallest at kappa* = 1."
    source: {kind: summary, analysis: theory_checks, key: kappa_min_printed_unsat_qsym}
    compare: {op: approx, value: 1.0, abs: 0.05}
    setups: [reading]
    tolerance_note: "|kappa* - 1| <= 0.05: five steps of the 0.01 kappa grid, as lemma3_beta_minimises_cost."

  - id: lemma2_unsaturated_symmetric_q
    where:
      section: "Section 3.2, Lemma 2, eq. (23)"
      quote: "Delta V = 1/2 (f~^T Q f~ - x^T Q x) - ||w||^2 < 0"
    statement: "On the unsaturated run with the symmetric Q, V decreases at every step (measured: the fraction of steps where Delta V >= 0)."
    source: {kind: summary, analysis: theory_checks, key: lemma2_frac_dV_nonneg_printed_unsat_qsym}
    compare: {op: eq, value: 0.0}
    setups: [reading]
    tolerance_note: "Exact: the fraction of steps with Delta V >= 0 must be zero."

  - id: lemma2_unsaturated_printed_q
    where:
      section: "Section 3.2, Lemma 2, eq. (23)"
      quote: "Delta V = 1/2 (f~^T Q f~ - x^T Q x) - ||w||^2 < 0"
    statement: "On the unsaturated run with the printed Q, V decreases at every step (measured: the fraction of steps where Delta V >= 0, inequality (12) failing)."
    source: {kind: summary, analysis: theory_checks, key: lemma2_frac_dV_nonneg_printed_unsat_printed}
    compare: {op: eq, value: 0.0}
    setups: [reading]
    tolerance_note: "Exact: the fraction of steps with Delta V >= 0 must be zero."

  - id: stability_basin_share
    where:
      section: "Section 3.2 (Lemma 2)"
      quote: "the system (7) is globally asymptotically stable in x_k = 0"
    statement: "At |u| <= 10 the IOC eq. (33) brings upright every state of the region-of-attraction grid that some admissible law can bring upright (measured: its basin over the certified possible set, an upper bound of the share)."
    source: {kind: table, analysis: limits, table: roa_fractions}
    measure:
      select: {column: fraction, where: {what: "IOC (roa rule, x1 wrapped)"}, aggregate: only}
      divide_by: {column: fraction, where: {what: "possible, lower bound (certified states)"}, aggregate: only}
    compare: {op: ge, value: 1.0}
    setups: [as_printed]
    tolerance_note: "Exact: global (within what the bound allows) means the whole possible set. The possible set is known between its certified lower bound and the states no solver found infeasible; dividing by the lower bound gives the share's upper bound, the reading most favourable to the paper. The IOC brings no further state upright by a full turn (results/roa/basin_area.csv: n_upright_by_wrap), so the wrapping rule does not change its count."

  # ------------------------------------------------------------------ Limits (beyond the paper)
  - id: printed_setup_upright_possible
    where:
      section: "Appendix 1, line 6 and Section 4 (a question the paper does not ask)"
      quote: "x1(1) = 76 * pi/180; x2(1) = 0; ... the magnitude of the control function, i.e., |u_k| can be at most 10"
    statement: "Some admissible controller (|u| <= 10) brings the bar upright from x1(0) = 76 deg: a swing law (energy pumping, then eq. (33)) settles in the run."
    source: {kind: summary, analysis: limits, key: printed_upright_by_admissible_controller}
    compare: {op: eq, value: true}
    setups: [as_printed]
    beyond_paper: true
    tolerance_note: "Exact: the swing law's run settles in its band (2 % of 76 deg) or it does not; the bar cannot be held at 76 deg (holding limit 7.9 deg), only swung up."
