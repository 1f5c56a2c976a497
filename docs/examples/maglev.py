"""A magnetic levitation: a steel ball of mass m under an electromagnet, written as physics.

    x'' = g0 - (k/m) i^2 / x^2 + f_ext/m       (x: the air gap, positive downwards)
    L i' = V - R i + v_off                      (coil)

The output is the gap.  The chain form (r = 3) has a nonlinear map:
x1 = x, x2 = xdot, x3 = g0 - (k/m) i^2/x^2, and g = -2 k i/(m L x^2) is zero at zero current
(the chain form is singular there).  maglev_canonical.py is the hand derivation on the branch
i > 0, x > 0.
"""

STATES = {"x": "m", "xdot": "m/s", "i": "A"}
INPUT = {"V": "V"}
DISTURBANCES = {"f_ext": "N", "v_off": "V"}
LIMITS = {"x": (0.002, 0.03)}  # the magnet's face and the floor


def dynamics(x, u, w, t, m=0.05, k=1e-4, R=10.0, L=0.05, g0=9.81):
    x, xdot, i = x
    f_ext, v_off = w
    return [xdot, g0 - (k / m) * i**2 / x**2 + f_ext / m, (u - R * i + v_off) / L]


def output(x, t):
    return x[0]
