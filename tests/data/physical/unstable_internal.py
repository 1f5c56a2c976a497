"""p'' = -a0 p - a1 p' + u and an internal state the input drives, q' = c q + u (c > 0): with y = p held at 0
(u = a0 p + a1 p' = 0) the zero dynamics are q' = c q, one eigenvalue c, unstable; f = -a0 p - a1 p' is of the
chain state alone, so the plant loads and the check must fail it."""

STATES = {"p": "m", "pdot": "m/s", "q": "1"}
INPUT = {"F": "N"}
DISTURBANCES = {}


def dynamics(x, u, w, t, a0=2.0, a1=3.0, c=2.0):
    p, pdot, q = x
    return [pdot, -a0 * p - a1 * pdot + u, c * q + u]


def output(x, t):
    return x[0]
