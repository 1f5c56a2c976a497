"""A linear plant of four states, relative degree 2 (two zeros), for the zero dynamics against scipy's transfer function."""

STATES = {"q1": "1", "q2": "1", "q3": "1", "q4": "1"}
INPUT = {"F": "1"}
DISTURBANCES = {}


def dynamics(x, u, w, t, a=0.5, c=0.3):
    q1, q2, q3, q4 = x
    return [
        -q1 + a * q2 + q3,
        c * q1 - 2.0 * q2 + q4,
        -q3 + q4 + u,
        q2 - 0.2 * q3 - 3.0 * q4 + 0.5 * u,
    ]


def output(x, t):
    return x[0]
