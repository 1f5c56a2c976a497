"""Every smooth form the printer writes: abs (its derivative is a sign), atan2, tanh, sqrt, exp, log, a half power,
log1p/expm1 and integer powers, in the map (so the chain differentiates them) and in f and g."""

import math

STATES = {"p": "m", "q": "m/s", "s": "1"}
INPUT = {"F": "N"}
DISTURBANCES = {"dist": "N"}


def dynamics(x, u, w, t, k=1.5, c=0.2, eps=0.01):
    p, q, s = x
    (dist,) = w
    spring = -k * p**3 - c * math.tanh(5.0 * q) - 0.1 * abs(p) * q
    return [
        q + 0.05 * math.atan2(p, 1.0 + s * s) + 0.02 * abs(p),
        spring + s + dist * math.sqrt(1.0 + p * p),
        -s / (1.0 + q**2) + math.exp(-p * p) * (1.0 + 0.2 * math.log1p(q * q)) * u + math.expm1(0.1 * p),
    ]


def output(x, t):
    return x[0] + 0.01 * (x[0] * x[0] + eps_out()) ** 1.5


def eps_out():
    return 0.04
