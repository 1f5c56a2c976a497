"""A damped arm (pendulum) with named physical parameters: m (kg), l (m), b (N m s).

x1 = angle (rad), x2 = rate (rad/s): m l^2 x2' = -m g0 l sin x1 - b x2 + u.  At the
defaults it is docs/examples/pendulum.py (-19.62 sin x1 - 0.8 x2 + 8 u) to the last bit.
"""

import math


def f(x, t, m=0.5, l=0.5, b=0.1):  # noqa: E741 (l: the arm length)
    return -(9.81 / l) * math.sin(x[0]) - b / (m * l * l) * x[1]


def g(x, t, m=0.5, l=0.5):  # noqa: E741
    return 1.0 / (m * l * l)
