STATES = {"p": "m", "pdot": "m/s"}
INPUT = {"F": "N"}
DISTURBANCES = {"gust": "N"}


def dynamics(x, u, w, t):
    p, pdot = x
    (gust,) = w
    return [pdot, -p + u + 0.1 * gust * gust]


def output(x, t):
    return x[0]
