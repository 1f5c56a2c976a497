"""The numerical example of Section 4.1, eq. (38), as a canonical-form plant.

    x1' = x2 + d1(t)
    x2' = -2 x1 - x2 + exp(x1) + u + d2(t)

It is written exactly as a user plant would be: two functions ``f(x, t)`` and
``g(x, t)`` of the canonical form (eq. 1 / eq. 33).
"""

import math

__all__ = ["f", "g"]


def f(x, t) -> float:
    return -2.0 * x[0] - x[1] + math.exp(x[0])  # eq. (38)


def g(x, t) -> float:
    return 1.0  # eq. (38)
