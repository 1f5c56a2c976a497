"""A DC-motor servo arm: the third-order worked example of docs/user_plant.md.

A motor (torque constant K, armature resistance R and inductance L) turns an arm of inertia J
against viscous friction b and gravity (m g0 l_c = mgl); the input is the armature voltage u:

    J w' = K i - b w - mgl sin(theta),      L i' = u - R i - K w.

In the canonical form of eq. (33), x1 = theta (rad), x2 = w (rad/s) and x3 = w' (rad/s^2);
with i = (J x3 + b x2 + mgl sin x1) / K from the first equation,

    x3' = f(x) + g(x) u,
    f = -(R/L) (x3 + (b x2 + mgl sin x1) / J) - K^2 / (J L) x2 - (b / J) x3 - (mgl / J) cos(x1) x2,
    g = K / (J L).

The parameters are keyword arguments with their nominal values as defaults (SI units; the
scenario's plant.param_units gives them for figures and `dobtsmc show`).
"""

import math


def f(x, t, J=0.01, b=0.02, K=0.3, R=1.5, L=0.05, mgl=0.4):
    fric = (b * x[1] + mgl * math.sin(x[0])) / J
    return -(R / L) * (x[2] + fric) - K * K / (J * L) * x[1] - (b / J) * x[2] - (mgl / J) * math.cos(x[0]) * x[1]


def g(x, t, J=0.01, K=0.3, L=0.05):
    return K / (J * L)
