"""Two internal pressures whose difference is the chain's x3: f depends on a1 - a2 only (given by z), not on each."""

STATES = {"p": "m", "pdot": "m/s", "a1": "m/s^2", "a2": "m/s^2"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def dynamics(x, u, w, t):
    p, pdot, a1, a2 = x
    return [pdot, a1 - a2, -(a1 - a2) + u, (a1 - a2) - u]


def output(x, t):
    return x[0]
