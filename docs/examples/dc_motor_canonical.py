"""The DC motor of dc_motor.py in the canonical form of eq. (33), derived by hand.

With x1 = theta, x2 = omega, x3 = (Kt i - b omega)/J (so i = (J x3 + b x2)/Kt):

    x3' = (Kt/J) i' - (b/J) omega'
        = (Kt/(J L)) (V - R i - Ke omega) - (b/J) x3      (nominal, no disturbance)

so f = -(b/J) x3 - (Kt/(J L)) (R i + Ke x2) and g = Kt/(J L).
"""


def f(x, t, J=2e-4, b=1e-4, Kt=0.05, Ke=0.05, R=1.2, L=1e-3):
    i = (J * x[2] + b * x[1]) / Kt
    return -(b / J) * x[2] - Kt / (J * L) * (R * i + Ke * x[1])


def g(x, t, J=2e-4, Kt=0.05, L=1e-3):
    return Kt / (J * L)
