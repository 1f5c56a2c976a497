"""A third-order plant held out of the tests (benchmarks/bench_sweep.py's short-run plant): a load driven
through a hardening spring by an actuator with first-order lag, written in the canonical form of eq. (33),

    x3' = f(x) + g(x) u,
    f = -a0 x1 - a1 x2 - a2 x3 - k3 x1^3 - c tanh(x2 / v0),
    g = b (1 + 0.2 cos(x1)),

x1 the load's position, x2 its velocity, x3 its acceleration; the parameters are keyword arguments with
their nominal values as defaults (a study varies them by plant.variance).
"""

import math


def f(x, t, a0=4.0, a1=6.0, a2=3.0, k3=2.0, c=0.8, v0=0.05):
    return -a0 * x[0] - a1 * x[1] - a2 * x[2] - k3 * x[0] ** 3 - c * math.tanh(x[1] / v0)


def g(x, t, b=8.0):
    return b * (1.0 + 0.2 * math.cos(x[0]))
