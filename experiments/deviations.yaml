# Register of deviations: every place where the appendix, the equations, the text and the
# figures of the paper disagree, and every inconsistency between its claims. Schema:
# rwp/claims/deviations.py. `experiment` names the spec (in this folder) whose results show
# the effect; measured numbers are in results/, not here. `consequence` says what the deviation
# changes, most consequential first: a verdict, how a claim is read, a measured number, or the
# wording only; the report lists the register in that order.
deviations:
  - id: appendix_f_first_row
    consequence: verdict
    where: "Appendix 1, line 12 vs eq. (6)"
    paper_says: "Eq. (6): f1 = Ts x2 + x1."
    other_says: "Appendix 1, line 12: fxk(1) = Ts*a*x2 + x1 (an extra factor a = 78.4), while the plant update (line 23) uses Ts*x2 + x1."
    effect: "The controller predicts x1 with a 78.4 times larger velocity gain than the plant has. Unsaturated, this closed loop diverges; saturated it can still settle, more slowly."
    experiment: fig2_appendix_f

  - id: q_not_symmetric
    consequence: verdict
    where: "Appendix 1, line 9 vs Definition 1 (after eq. (8b))"
    paper_says: "Q is a symmetric positive definite matrix, Q = Q^T > 0."
    other_says: "Q = [12e3, 2e4; 32e6, 12e5]: q12 = 2e4 differs from q21 = 32e6, and the symmetric part is indefinite."
    effect: "V = 1/2 x^T Q x is not positive definite, so Lemmas 1-3 do not apply to the printed Q; eq. (33) uses only q21 and q22, so a symmetric positive definite Q with the same second row gives the same law."
    experiment: theory

  - id: initial_angle_vs_holding_limit
    consequence: verdict
    where: "Appendix 1, line 6 and Section 4 (|u_k| at most 10)"
    paper_says: "x1(0) = 76 deg with |u| <= 10, and Fig. 2 / Fig. 3 show the bar regulated to zero."
    other_says: "Equilibrium needs a sin(x1) = b u; with |u| <= 10 the bar can be held only where |x1| <= asin(10.8/78.4) = 7.9 deg. Ref. [8] starts from 0.12 rad (6.9 deg)."
    effect: "From 76 deg with |u| <= 10 every law lets the bar fall; the Fig. 2 and Fig. 3 curves cannot come from the printed pair (x1(0), bound)."
    experiment: fig2_as_printed

  - id: comparator_scaling
    consequence: verdict
    where: "Eqs. (34) and (35) vs ref. [8]"
    paper_says: "u = (1/(Ts b)) (k1 x1 + k2 x2 + 2a sin x1) and u = (1/(Ts b)) (-j1 alpha x1 + r2 x2 + a sin x1)."
    other_says: "Ref. [8] (continuous time) uses the factor 1/b; 1/(Ts b) multiplies the gains by 1/Ts = 1000."
    effect: "With 1/(Ts b) the discrete closed loop is unstable without saturation; with 1/b it is stable, with closed-loop poles at -35 and -100 for eq. (35)."
    experiment: fig3_scaling_ref8

  - id: eq35_numbered_30
    consequence: wording
    where: "Section 4.2, the IDA-PBC law"
    paper_says: "The text cites the IDA-PBC law as (35) ('the three controllers defined in (33), (34) and (35)')."
    other_says: "The equation is printed with the number (30), which is also the number of an equation of Section 3.3."
    effect: "Typesetting only; the law is implemented as eq. (35)."
    experiment: fig3_as_printed

  - id: eq1_first_order
    consequence: wording
    where: "Eq. (1) vs eq. (2)"
    paper_says: "Eq. (1): phi' = a sin(phi) - b u (a first derivative)."
    other_says: "Eq. (2), with x1 = phi and x2 = x1': x2' = a sin(x1) - b u, i.e. phi'' = a sin(phi) - b u."
    effect: "Eq. (1) has a missing second derivative; the model implemented is eq. (2), which eqs. (4)-(6) and Appendix 1 also use."
    experiment: appendix

  - id: wheel_angle_integral
    consequence: number
    where: "Section 2.1, after eq. (1)"
    paper_says: "theta = (1/c) integral of u dt, so the wheel speed tends to zero when the bar reaches the equilibrium."
    other_says: "Eq. (1) gives theta'' = c u, so the wheel speed is theta' = c integral of u dt (c, not 1/c, and a speed, not an angle); it tends to zero only if the integral of u does."
    effect: "Once the bar is held upright u tends to zero, but the wheel keeps the speed accumulated during the transient; with c = 198 it does not return to zero."
    experiment: fig3_reconstructed

  - id: settling_370_vs_360
    consequence: reading
    where: "Section 4.2 vs Section 5 (Conclusions)"
    paper_says: "Section 4.2: the IOC reaches the reference in about 370 ms."
    other_says: "Section 5: the IOC stabilised the system in about 360 ms."
    effect: "Two published values for one run; both are checked as separate claims with the same tolerance, which cannot tell them apart unless the measured time falls between their bands."
    experiment: fig3_reconstructed

  - id: samples_faster_110
    consequence: reading
    where: "Section 5 (Conclusions) vs Section 4.2"
    paper_says: "The comparators make it in 470 ms, i.e., 110 samples after the IOC."
    other_says: "470 - 370 = 100 samples with the time of Section 4.2; 110 follows only from the 360 ms of the conclusion."
    effect: "The 110-sample claim is consistent with one of the two IOC times only."
    experiment: fig3_reconstructed

  - id: q22_vs_q21_sweep
    consequence: reading
    where: "Section 4.1, Fig. 2 bullets"
    paper_says: "'The value of the gain q22 ... determines the time'; 'Values for the gain q22 lower than 30x10^6 produce ... first-order' responses."
    other_says: "The sweep is over q21 (5e6 <= q21 <= 40e6) with q22 fixed at 12e5; the same bullet says 'q22 has been fixed as 12x10^5'."
    effect: "Read as q21: the claims about the 30e6 threshold are checked on the q21 sweep."
    experiment: fig2_reconstructed

  - id: backward_vs_forward
    consequence: number
    where: "Section 2.2, eq. (3)-(4), abstract"
    paper_says: "The discretisation uses backward differences ('backward representation')."
    other_says: "Eq. (3) (x' = (x_{k+1} - x_k)/Ts) evaluated at x_k, as in eq. (4) and Appendix 1, is the forward (explicit) Euler method."
    effect: "The model implemented is eq. (4) as printed (forward Euler); its error against the continuous plant is first order in Ts."
    experiment: ts_study

  - id: lemma2_gas_under_saturation
    consequence: verdict
    where: "Section 3.2 (Lemma 2) and Section 4.2"
    paper_says: "The closed loop is globally asymptotically stable; all three controllers 'have global asymptotic stability properties'."
    other_says: "Lemma 2 assumes the unsaturated law, Q = Q^T > 0 and inequality (12); the simulations clip |u| <= 10, and beyond the holding limit no bounded control can hold the bar."
    effect: "With |u| <= 10 the basin of every law is bounded by the holding limit; global stability cannot hold under the paper's own saturation."
    experiment: roa

  - id: lemma2_proof_uses_w
    consequence: reading
    where: "Section 3.2, Lemma 2 and eq. (33)"
    paper_says: "Lemma 2 proves stability with u = beta(x) + w and w = -y~ (eq. (19))."
    other_says: "Eq. (33) and Appendix 1 implement u = beta(x) (w = 0), and eq. (23) needs inequality (12), which the printed Q violates on part of the state space."
    effect: "The Lyapunov decrease of eq. (23) is not guaranteed for the implemented law; it is checked numerically along the trajectories."
    experiment: theory

  - id: lemma3_cost
    consequence: reading
    where: "Section 3.3, Lemma 3, eq. (32)"
    paper_says: "The optimal cost is F* = V(x0)."
    other_says: "Eq. (32) sums over [0, N] but writes the sums to infinity, and ends with the incomplete 'which implies that V(x0)'; F* = V(x0) needs V(x_N) -> 0 and a zero Hamiltonian."
    effect: "The cost eq. (24) accumulated along the runs is compared with V(x0) for the printed Q."
    experiment: theory

  - id: definition3_trajectory
    consequence: wording
    where: "Section 3.4, Definition 3"
    paper_says: "phi(k, x0, 0) is the trajectory of the unforced dynamics x_{k+1} = f(x_k)."
    other_says: "The same sentence sets phi(k, x0, 0) = f~(x_k) = f(x_k) + g(x_k) beta(x_k), the closed-loop drift, and defines zero-state detectability through h, not through y."
    effect: "The detectability condition is not well defined as printed; no experiment depends on it."
    experiment: theory

  - id: eq30_reference
    consequence: wording
    where: "Section 3.3, eqs. (28)-(30)"
    paper_says: "'we can rewrite (26) considering (25)' and 'we can simplify (30)'."
    other_says: "The Hamiltonian is eq. (27) and the equation simplified is eq. (29)."
    effect: "Cross-references only."
    experiment: theory

  - id: global_vs_local_problem
    consequence: reading
    where: "Section 1 vs Section 2.1 and Section 4.2"
    paper_says: "The paper addresses the 'local' problem (stabilisation near the upright position), and the objective is to 'take all of them to zero from any initial condition'."
    other_says: "The local problem excludes swing-up, but 'from any initial condition' and the GAS claims are global statements, contradicted by the holding limit under |u| <= 10."
    effect: "Claims are checked both inside the holding limit (ref. [8]'s 0.12 rad) and at the printed 76 deg."
    experiment: fig3_x0_ref8

  - id: comparators_overlap
    consequence: reading
    where: "Section 4.2, Fig. 3 and eqs. (34)-(35)"
    paper_says: "The Lyapunov and passivity-based curves overlap (same numerical performance)."
    other_says: "With k1 = -j1 alpha = 3500 and k2 = r2 = 135, eq. (34) has the term 2a sin x1 and eq. (35) a sin x1: the two laws differ by a sin x1."
    effect: "The curves are close but not identical; the overlap claim is checked sample by sample with a 1 % tolerance."
    experiment: fig3_reconstructed

  - id: comparators_overshoot_vs_poles
    consequence: reading
    where: "Section 4.2 and Section 5 vs eq. (35) with 1/b"
    paper_says: "The comparators overshoot and oscillate around the reference ('second-order systems ... small oscillations')."
    other_says: "With the 1/b scaling, eq. (35) gives the linear closed loop x1'' + 135 x1' + 3500 x1 = 0, with real poles -35 and -100: no overshoot from rest without saturation."
    effect: "An overshoot of the comparators can come only from saturation or from the discrete 1/(Ts b) scaling."
    experiment: fig3_unsaturated

  - id: u_sign_description
    consequence: reading
    where: "Section 4.1, Fig. 2(c) bullet"
    paper_says: "'u_k is negative and quickly increases when u_k becomes positive'."
    other_says: "With x1(0) > 0, eq. (33) (u = Ts b (q21 f1 + q22 f2)/(1 + ...)) and eq. (2) (x2' = a sin x1 - b u) start with u > 0, at the upper bound."
    effect: "The sign described does not follow from eqs. (2) and (33); the trajectories show u starting at +U."
    experiment: fig2_reconstructed

  - id: saturation_reference
    consequence: wording
    where: "Section 4 and Section 4.1"
    paper_says: "The bound |u_k| <= 10 is 'recommended in [5]'."
    other_says: "The next bullet says the saturation 'is implemented as recommended in [9]'."
    effect: "The source of the bound differs between two sentences; the value 10 is the same."
    experiment: fig2_as_printed

  - id: abstract_no_number
    consequence: wording
    where: "Abstract vs Section 5"
    paper_says: "The abstract states 'superior numerical performance' without a settling time."
    other_says: "Section 5 gives about 360 ms and Section 4.2 about 370 ms."
    effect: "Only the two body values are checked."
    experiment: fig3_as_printed

  - id: appendix_last_control
    consequence: number
    where: "Appendix 1, lines 11-17"
    paper_says: "The loop runs k = 2..N and computes u(k-1), so u(N) stays 0."
    other_says: "Every other sample has u = sat(beta(x_k))."
    effect: "The last control sample differs from the law; it does not change any state of the run."
    experiment: appendix

  - id: b_units
    consequence: wording
    where: "Section 4"
    paper_says: "b = 1.08 rad/s^2 and a = 78.4 (rad/s)^2."
    other_says: "In eq. (2), a multiplies sin x1 in an angular acceleration, so a is in 1/s² (rad/s²), and b is in rad/s² per unit of u."
    effect: "Units only; the values are those of ref. [8]."
    experiment: appendix

  - id: fig2_overshoot_vs_fig3_ioc
    consequence: verdict
    where: "Section 4.1 (Fig. 2) vs Section 4.2 (Fig. 3) and Appendix 1, line 9"
    paper_says: "Fig. 2: every q21 greater than 30e6 gives a second-order-like response that overshoots zero."
    other_says: "Fig. 3 runs the IOC with the appendix's q21 = 32e6 (greater than 30e6) and states that it does not overshoot, unlike the comparators."
    effect: "With the same plant, initial angle, bound and Q, the q21 = 32e6 run of Fig. 2 and the IOC run of Fig. 3 are one run, which cannot both overshoot and not: in every setup at most one of the two claims holds. The measured overshoots of that run in the Fig. 2 and Fig. 3 specs of one setup are listed with this entry (results/deviations_measured.csv); the reconstructed Fig. 3 escapes the conflict only by running a q21 other than the appendix's, also listed."
    experiment: fig2_bound85
    measured:
      - {label: "Fig. 2 sweep, q21 = 32e6, |u| <= 85 at 76 deg: overshoot (%)", experiment: fig2_bound85, column: overshoot_pct, where: {law: ioc, q21: 3.2e+7}}
      - {label: "Fig. 3 IOC, |u| <= 85 at 76 deg: overshoot (%)", experiment: fig3_bound85, column: overshoot_pct, where: {law: ioc}}
      - {label: "Fig. 3 IOC, |u| <= 85 at 76 deg: q21", experiment: fig3_bound85, column: q21, where: {law: ioc}}
      - {label: "Fig. 2 sweep, q21 = 32e6, x1(0) = 7.6 deg: overshoot (%)", experiment: fig2_x0_7p6deg, column: overshoot_pct, where: {law: ioc, q21: 3.2e+7}}
      - {label: "Fig. 3 IOC, x1(0) = 7.6 deg: overshoot (%)", experiment: fig3_x0_7p6deg, column: overshoot_pct, where: {law: ioc}}
      - {label: "Fig. 2 reconstructed, q21 = 32e6: overshoot (%)", experiment: fig2_reconstructed, column: overshoot_pct, where: {law: ioc, q21: 3.2e+7}}
      - {label: "Fig. 3 reconstructed IOC: overshoot (%)", experiment: fig3_reconstructed, column: overshoot_pct, where: {law: ioc}}
      - {label: "Fig. 3 reconstructed IOC: q21", experiment: fig3_reconstructed, column: q21, where: {law: ioc}}

  - id: lemma3_derivation_gap
    consequence: verdict
    where: "Section 3.3, eqs. (26), (28) and (32)"
    paper_says: "l(x) = (x^T Q x - f~^T Q f~)/2 (eq. (26)) and the Hamiltonian l + beta^T beta + V(x+) - V(x) is zero at u = beta (eq. (28)), so F* = V(x0)."
    other_says: "With eq. (26), l(x) = V(x) - V(f~(x)), so at u = beta the Hamiltonian equals beta^T beta, not zero; eq. (28) needs l = V(x) - V(f~(x)) - beta^T beta. The sum of eq. (24) telescopes to F = V(x0) - V(x_inf) + sum beta^2 for every Q."
    effect: "F* = V(x0) fails for every Q by sum beta^2 (results/theory/cost_decomposition.csv), not by truncation: the gap is the same over half the samples. For a symmetric Q the ratio F/V(x0) also depends on the q11 that the law eq. (33) ignores (q11_dependence.csv)."
    experiment: theory

  - id: lemma3_beta_not_minimiser
    consequence: verdict
    where: "Section 3.3, Lemma 3, eqs. (28)-(31)"
    paper_says: "beta(x) = -(I + j)^-1 h minimises the cost eq. (24)."
    other_says: "Minimising l + u^T u + V(f + g u) - V(x) over u gives u = -(1/2)(I + j)^-1 h = beta/2 for a symmetric Q: the weight on u^T u that makes beta optimal is not 1. Over whole runs the cost of u = kappa beta is smallest at a kappa other than 1 (results/theory/kappa_minimum.csv, kappa_curve_plot)."
    effect: "The optimality claim of Lemma 3 does not hold for the stated cost; claim lemma3_beta_minimises_cost checks it on the kappa curve."
    experiment: theory
