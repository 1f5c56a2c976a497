"""An independent, plain-Python transcription of the second-order closed loop.

Written straight from the paper for n = 2 -- eq. (38) plant, DOB eq. (15), ESO eq. (39),
surfaces eqs. (3), (19), (40), laws (4)-(7), (20)-(23), Remark 3 (eqs. 30-31) -- with
scalar floats and no code shared with the package.  The package's nth-order code
with n = 2 must agree with it.
"""

import math


def sgn(s):
    return 1.0 if s > 0 else -1.0 if s < 0 else 0.0


def sp(s, a):
    return abs(s) ** a * sgn(s)


def simulate_reference(
    kind,
    dt=1e-3,
    t_end=2.0,
    x0=(1.0, -1.0),
    c=(5.0, 5.0),
    alpha=(3 / 7, 3 / 5),
    T=0.1,
    beta=3.0,
    L=3.0,
    lam=(6.0, 11.0, 6.0),
    mu=(18.0, 6.0, 2.0),
    eso=(20.0, 14.0, 21.0),
    d1_on=5.0,
    integral="sample",
    sign_lag=1,
):
    c1, c2 = c
    a1, a2 = alpha
    k1, k2, k3 = lam[0] * L ** (1 / 3), lam[1] * L**0.5, lam[2] * L
    ea1, ea2, eb = eso

    def d1(t):
        return 1 + 0.3 * math.cos(2 * t) - math.sin(t) if t >= d1_on else 0.0

    def estimates(x1, s):
        if kind == "dobtsmc":
            return s[3], s[4]  # z2 = d1_hat, z3 = d1_hat'
        if kind == "esosmc":
            return s[3], -ea2 * math.tanh(eb * (s[2] - x1))  # Z2, Z2'
        return 0.0, 0.0

    def q_of(x1, x2, s):
        dh, ddh = estimates(x1, s)
        if kind == "esosmc":
            return c2 * (x2 + dh) + c1 * x1 + ddh  # eq. (40)
        return c2 * sp(x2 + dh, a2) + c1 * sp(x1, a1) + ddh  # eqs. (3), (19)

    def deriv(t, s, u, q_sample):
        x1, x2 = s[0], s[1]
        ds = [x2 + d1(t), -2 * x1 - x2 + math.exp(x1) + u + math.sin(2 * t), 0.0, 0.0, 0.0, 0.0]
        if kind == "dobtsmc":  # eq. (15)
            z1, z2, z3 = s[2], s[3], s[4]
            v1 = -k1 * sp(z1 - x1, 2 / 3) - mu[0] * (z1 - x1) + z2
            v2 = -k2 * sp(z2 - v1, 0.5) - mu[1] * (z2 - v1) + z3
            ds[2], ds[3], ds[4] = v1 + x2, v2, -k3 * sgn(z3 - v2) - mu[2] * (z3 - v2)
        elif kind == "esosmc":  # eq. (39)
            Z1, Z2 = s[2], s[3]
            ds[2], ds[3] = Z2 - ea1 * (Z1 - x1) + x2, -ea2 * math.tanh(eb * (Z1 - x1))
        # d/dt of the Remark-3 integral: q at the stage (rk4) or held at the sample's value
        ds[5] = q_of(x1, x2, s) if integral == "rk4" else q_sample
        return ds

    s = [x0[0], x0[1], x0[0], 0.0, 0.0, 0.0]
    un = 0.0
    h_hist = [s[1] + s[5]] * sign_lag  # h at t_k-m .. t_k-1; before t0 as at t0
    fa = math.exp(-T * dt)
    fb = (1 - fa) / T
    out = []
    nsteps = int(round(t_end / dt))
    for k in range(nsteps + 1):
        t = k * dt
        x1, x2 = s[0], s[1]
        q = q_of(x1, x2, s)
        u = -(-2 * x1 - x2 + math.exp(x1)) - q + un  # g = 1
        h = x2 + s[5]
        v = -beta * sgn(h - h_hist[0])  # eq. (30) with tau = sign_lag * dt
        h_hist = h_hist[1:] + [h]
        out.append((t, x1, x2, u, un, v))
        if k == nsteps:
            break
        k1_ = deriv(t, s, u, q)
        k2_ = deriv(t + dt / 2, [a + dt / 2 * b for a, b in zip(s, k1_)], u, q)
        k3_ = deriv(t + dt / 2, [a + dt / 2 * b for a, b in zip(s, k2_)], u, q)
        k4_ = deriv(t + dt, [a + dt * b for a, b in zip(s, k3_)], u, q)
        s = [a + dt / 6 * (b1 + 2 * b2 + 2 * b3 + b4) for a, b1, b2, b3, b4 in zip(s, k1_, k2_, k3_, k4_)]
        un = fa * un + fb * v
    return out
