import math

STATES = {"p": "m", "pdot": "m/s"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def dynamics(x, u, w, t):
    p, pdot = x
    return [pdot, -p + math.tanh(u)]


def output(x, t):
    return x[0]
