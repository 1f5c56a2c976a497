"""The maglev of maglev.py in the canonical form of eq. (33), derived by hand (branch i > 0, x > 0).

x1 = x, x2 = xdot, x3 = g0 - (k/m) i^2/x^2, so i^2 = m (g0 - x3) x1^2 / k and, with i > 0,
i = x1 sqrt(m (g0 - x3)/k).  Differentiating x3 along the nominal dynamics:

    x3' = (2 k i^2/(m x^3)) xdot - (2 k i/(m x^2)) (V - R i)/L
        = 2 (g0 - x3) (x2/x1 + R/L) - (2/(L x1)) sqrt(k (g0 - x3)/m) V

so f = 2 (g0 - x3)(x2/x1 + R/L) and g = -(2/(L x1)) sqrt(k (g0 - x3)/m).
"""

import math


def f(x, t, m=0.05, k=1e-4, R=10.0, L=0.05, g0=9.81):
    return 2.0 * (g0 - x[2]) * (x[1] / x[0] + R / L)


def g(x, t, m=0.05, k=1e-4, L=0.05, g0=9.81):
    return -(2.0 / (L * x[0])) * math.sqrt(k * (g0 - x[2]) / m)
