"""A third-order user plant in the canonical form of eq. (33) (for the design-check tests)."""

import math


def f(x, t):
    return -x[0] - 0.5 * x[1] + 0.1 * math.sin(x[2])


def g(x, t):
    return 1.0
