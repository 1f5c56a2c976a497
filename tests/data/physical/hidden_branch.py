STATES = {"p": "m", "pdot": "m/s"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def dynamics(x, u, w, t):
    p, pdot = x
    if isinstance(pdot, float):  # a branch the symbolic trace takes the other way
        return [pdot, -p + u]
    return [pdot, p + u]


def output(x, t):
    return x[0]
