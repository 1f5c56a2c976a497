STATES = {"p": "m", "pdot": "m/s"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def coulomb(pdot, fc):
    if pdot > 0.0:
        return -fc
    return fc


def dynamics(x, u, w, t, fc=0.3):
    p, pdot = x
    return [pdot, -p + coulomb(pdot, fc) + u]


def output(x, t):
    return x[0]
