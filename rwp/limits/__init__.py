"""Physical limits of the reaction wheel pendulum under ``|u| <= U`` (beyond the paper).

``rwp.limits.timeopt`` computes, with CasADi (direct multiple shooting on the Euler model
eq. (4), solved by IPOPT, bisection over the number of samples), the fewest samples after
which some admissible input sequence brings the bar to the origin and holds it there, or
into a settling band and keeps it there. ``rwp.limits.checks`` holds the independent
answers the solver is tested against. The analysis ``limits`` (``rwp.analyses.limits``)
puts every law of the Fig. 2 and Fig. 3 setups against these limits and handles the
printed setup (76 deg, ``|u| <= 10``) with a swing-up law (``rwp.controllers.swing``).

The NLPs are built from the model's own equations (``rwp.limits.symbolic``: eq. (4) of
``rwp.model`` on CasADi symbols), and their solves are cached by the digest of their inputs
(``rwp.limits.solve_cache``). CasADi is imported by ``rwp.limits.timeopt`` only, so
importing this package is cheap.
"""
