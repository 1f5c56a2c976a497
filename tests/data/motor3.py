"""A DC motor servo in the canonical form of eq. (33), third order (a held-out plant of the export tests).

theta' = omega, J omega' = Kt i - b omega, L i' = V - R i - Ke omega; with x1 = theta, x2 = omega and
x3 = omega', i = (J x3 + b x2) / Kt, so x3' = f + g V with

    f = -(R / L + b / J) x3 - (R b + Kt Ke) / (J L) x2,    g = Kt / (J L).
"""


def f(x, t, J=0.01, b=0.1, Kt=0.05, Ke=0.05, R=1.0, L=0.05):
    return -(R / L + b / J) * x[2] - (R * b + Kt * Ke) / (J * L) * x[1]


def g(x, t, J=0.01, Kt=0.05, L=0.05):
    return Kt / (J * L)
