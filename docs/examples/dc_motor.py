"""A DC motor position servo written as physics: angle, rate and armature current.

    J theta'' = Kt i - b omega - tau_load            (torque balance)
    L i'      = V - R i - Ke omega + v_off            (armature circuit)

The output is the angle.  dobtsmc derives the chain form of eq. (33) from this file
(r = 3): x1 = theta, x2 = omega, x3 = (Kt i - b omega)/J, and how the load torque and the
supply offset enter each channel (d2 = -tau_load/J, d3 = b tau_load/J^2 + Kt v_off/(J L));
dc_motor_canonical.py is the same plant derived by hand.
"""

STATES = {"theta": "rad", "omega": "rad/s", "i": "A"}
INPUT = {"V": "V"}
DISTURBANCES = {"tau_load": "N m", "v_off": "V"}


def dynamics(x, u, w, t, J=2e-4, b=1e-4, Kt=0.05, Ke=0.05, R=1.2, L=1e-3):
    theta, omega, i = x
    tau_load, v_off = w
    return [omega, (Kt * i - b * omega - tau_load) / J, (u - R * i - Ke * omega + v_off) / L]


def output(x, t):
    return x[0]
