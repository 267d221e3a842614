"""Every number the paper prints, stated once.

Section 4 (after ref. [8]) gives the plant constants; Appendix 1 gives the sampling time,
the weight matrix, the initial angle, the saturation bound and the horizon; Section 4.2
gives the comparators' gains. Modules read these names; none retypes the values.
"""

from __future__ import annotations

#: Gravity term coefficient a, (rad/s)^2 (Section 4, after ref. [8]).
A = 78.4
#: Input gain on the bar b, rad/s^2 per unit of u (Section 4).
B = 1.08
#: Input gain on the wheel c, ``theta'' = c u`` (ref. [8]).
C = 198.0
#: Sampling time Ts in seconds (Appendix 1).
TS = 1e-3
#: Appendix 1, line 9: ``Q = [12e3, 2e4; 32e6, 12e5]`` (row-major; not symmetric).
APPENDIX_Q = ((12e3, 2e4), (32e6, 12e5))
#: Appendix 1, line 2: number of samples N.
APPENDIX_N = 1000
#: Appendix 1, line 6: the initial angle x1(0) in degrees.
X1_0_DEG = 76.0
#: Appendix 1, lines 18-22: the saturation bound |u| <= 10.
U_BOUND = 10.0
#: Eq. (34) as printed in Section 4.2: k1, k2 of the Lyapunov law.
LYAPUNOV_GAINS = {"k1": 3500.0, "k2": 135.0}
#: Eq. (35) as printed in Section 4.2: j1, alpha, r2 of the IDA-PBC law.
IDAPBC_GAINS = {"j1": -1.0, "alpha": 3500.0, "r2": 135.0}
