"""Time in the output and the dynamics, and a product of the input and a disturbance input."""

import math

STATES = {"p": "m", "pdot": "m/s"}
INPUT = {"F": "N"}
DISTURBANCES = {"gain_err": "1"}


def dynamics(x, u, w, t, k=2.0):
    p, pdot = x
    (gain_err,) = w
    return [pdot, -k * p + (1.0 + gain_err) * u + 0.5 * math.sin(3.0 * t)]


def output(x, t):
    return x[0] - 0.1 * t
