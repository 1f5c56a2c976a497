"""x1' = x2, x2' = -a0 x1 - a1 x2 + x3 + u, x3' = c x3 + x1: y = x1 has the zero s = c (c > 0: non-minimum phase)."""

STATES = {"p": "m", "pdot": "m/s", "q": "1"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def dynamics(x, u, w, t, a0=2.0, a1=3.0, c=2.0):
    p, pdot, q = x
    return [pdot, -a0 * p - a1 * pdot + q + u, c * q + p]


def output(x, t):
    return x[0]
