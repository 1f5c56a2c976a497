"""The electro-hydrostatic actuator of the paper (Section 4.2) written as physics: eqs. (42)-(45).

    m x''     = P1 A1 - P2 A2 + f_fr + delta2                                   (42)
    V1t P1'   = beta_e (D1 Kdr u - A1 x' - q_leak - Qcv1) + delta31             (44)
    V2t P2'   = beta_e (-D1 Kdr u + A2 x' + q_leak + Qcv2) + delta32            (44)
    Qcv1 = -x' (A1 - A2) sm(-x'),  Qcv2 = x' (A1 - A2) sm(x'),  sm(s) = 1/(1 + exp(-gamma3 s))   (45)

with V1t = V10 + A1 x, V2t = V20 - A2 x (Table 3), D1 = eta_V D (Table 4 lists the product).
The paper's partition: the friction f_fr of eq. (43) (-b1 x' - b2 tanh(x')), the leakage flow
q_leak = CLi (P1 - P2) and the deltas are disturbance inputs (their expressions name the states
and parameters), so the derived f and g are eq. (47)'s and the leakage lands in the matched
channel d2.  Parameters in the order of dobtsmc.plants.eha.PARAM_NAMES, nominal values of
Table 4; CLi, b1, b2 and gamma2 are used only by the disturbance expressions.
"""

import math

STATES = {"x": "m", "xdot": "m/s", "P1": "Pa", "P2": "Pa"}
INPUT = {"u": "V"}
DISTURBANCES = {"f_fr": "N", "delta2": "N", "q_leak": "m^3/s", "delta31": "Pa m^3/s", "delta32": "Pa m^3/s"}
LABELS = ("d_x1", "d1", "d2")
STATE_SCALE = [0.15, 1.0, 150e5, 150e5]
# Section 4.2: the stroke's end stops and the relief valve (P1, P2 in [0, 150 bar])
LIMITS = {"x": (-0.15, 0.15), "P1": (0.0, 150e5), "P2": (0.0, 150e5)}


def sm(s, gamma3):
    return 1.0 / (1.0 + math.exp(-gamma3 * s))  # eq. (45)


def dynamics(
    x,
    u,
    w,
    t,
    m=9.32,
    A1=1.9635e-3,
    A2=1.2566e-3,
    V10=4.375e-4,
    V20=2.88e-4,
    beta_e=5.34e8,
    Kdr=10.0 * math.pi,
    D1=5.83e-7,
    CLi=1.51e-15,
    b1=258.0,
    b2=532.0,
    gamma2=10.0,
    gamma3=15.0,
):
    x, xdot, P1, P2 = x
    f_fr, delta2, q_leak, delta31, delta32 = w
    V1t = V10 + A1 * x  # Table 3
    V2t = V20 - A2 * x
    Qcv1 = -xdot * (A1 - A2) * sm(-xdot, gamma3)  # eq. (45)
    Qcv2 = xdot * (A1 - A2) * sm(xdot, gamma3)
    return [
        xdot,
        (P1 * A1 - P2 * A2 + f_fr + delta2) / m,  # eq. (42)
        (beta_e * (D1 * Kdr * u - A1 * xdot - q_leak - Qcv1) + delta31) / V1t,  # eq. (44)
        (beta_e * (-D1 * Kdr * u + A2 * xdot + q_leak + Qcv2) + delta32) / V2t,  # eq. (44)
    ]


def output(x, t):
    return x[0]
