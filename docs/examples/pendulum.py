"""A damped pendulum in the canonical form of eq. (33), for docs/design.md.

x1 = angle (rad), x2 = angular rate (rad/s); m = 0.5 kg, l = 0.5 m, b = 0.1 N m s:
x2' = -(g/l) sin x1 - b/(m l^2) x2 + u/(m l^2) + d2, and x1' = x2 + d1.
"""

import math


def f(x, t):
    return -19.62 * math.sin(x[0]) - 0.8 * x[1]


def g(x, t):
    return 8.0
