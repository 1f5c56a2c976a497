STATES = {"p": "m", "q": "m"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def dynamics(x, u, w, t):
    p, q = x
    return [-p + u, p]


def output(x, t):
    return x[0]
