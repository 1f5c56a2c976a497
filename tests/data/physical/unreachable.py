STATES = {"p": "m", "q": "m"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def dynamics(x, u, w, t, k=1.0):
    p, q = x
    return [-k * p, u - q]


def output(x, t):
    return x[0]
