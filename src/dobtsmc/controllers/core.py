"""The controller family as pure functions over explicit arrays.

One full-order terminal sliding surface serves all three controllers of the paper:

    sigma = x_n' + sum_{k=2..n} c_k |psi_k|^alpha_k sgn(psi_k) + c_1 |x_1|^alpha_1 sgn(x_1) + chi   (eq. 36)
    psi_k = x_k + sum_{i<k} dhat_i^{(k-1-i)},   chi = sum_i dhat_i^{(n-i)}

* DOBTSMC (eqs. 19-23, 36, 49-51): estimates from the finite-time DOB (eqs. 15, 34).
* TSMC (eqs. 3-8): the same with every estimate zero (Remark 4: DOBTSMC with the
  observer at rest *is* TSMC, so it is the same code).
* ESOSMC (eq. 40 and the law ``u = g^-1(-f - c2 (x2 + Z2) - c1 x1 - Z2' + u_n)``): the
  same with all ``alpha_k = 1`` (a linear surface) and ESO estimates (eq. 39).

The control law is ``u = g^-1 (u_eq + u_n)`` with ``u_eq = -f - q`` (eqs. 4-5, 20-21,
50-51), ``q`` the sum above; ``u_n' + T u_n = v`` (eqs. 6, 22) discretised exactly for a
held ``v``; ``v = -gain sgn(sigma)`` (eqs. 7, 23), ``gain = rho2 + kT + eta``.
``sgn(sigma)`` comes either from the exact sigma (needs the true ``x_n'``) or from
Remark 3: ``sgn(h(t) - h(t - Ts))`` with ``h = x_n + int q dt`` (eqs. 30-31).

Array layout (built by :func:`dobtsmc.controllers.spec.ControllerSpec.arrays`):

``ci`` (int64): ``[n, mode, sign_mode, nch, N, nc]``
``cp`` (float64): ``c[0:n] | alpha[n:2n] | T, gain, Ts, fa, fb, a1, a2, b | k[N] | e[N] | mu[N]``
``chan`` (int64, nch): 0-based indices ``i`` of the observed channels ``x_i' = x_{i+1} + d_i``
continuous state ``cs`` (nc): observer states (``N`` per channel for the DOB, 2 for the
ESO), then the Remark-3 integral ``int q dt``.
memory ``mem`` (4): ``[u_n, h_prev, v, sgn_used]``.
"""
from __future__ import annotations

import math

from numba import njit

from .._math import sgn, spow
from ..observers.dob import dob_deriv
from ..observers.eso import eso_deriv

MODE_NONE, MODE_DOB, MODE_ESO = 0, 1, 2
SIGN_EXACT, SIGN_REMARK3 = 0, 1
NSCAL = 8  # T, gain, Ts, fa, fb, a1, a2, b
MEM_SIZE = 4


@njit(cache=True, inline="always")
def fill_estimates(ci, cp, chan, cs, xm, est):
    """``est[ch, j]`` = estimate of the j-th derivative of ``d_chan[ch]``."""
    n = ci[0]
    mode = ci[1]
    nch = ci[3]
    N = ci[4]
    for ch in range(nch):
        for j in range(n):
            est[ch, j] = 0.0
    if mode == MODE_DOB:
        for ch in range(nch):
            base = ch * N
            for j in range(min(n, N - 1)):
                est[ch, j] = cs[base + 1 + j]  # z_2 = dhat, z_3 = dhat', ... (eq. 34)
    elif mode == MODE_ESO:
        o = 2 * n
        a2 = cp[o + 6]
        b = cp[o + 7]
        for ch in range(nch):
            base = 2 * ch
            i = chan[ch]
            est[ch, 0] = cs[base + 1]  # Z2 = dhat (eq. 39)
            if n > 1:
                est[ch, 1] = -a2 * math.tanh(b * (cs[base] - xm[i]))  # Z2' (eq. 39)


@njit(cache=True, inline="always")
def surface_q(ci, cp, chan, xm, est):
    """``q``: everything in sigma except ``x_n'`` (eqs. 3, 19, 36, 40, 49)."""
    n = ci[0]
    nch = ci[3]
    q = cp[0] * spow(xm[0], cp[n])  # c_1 |x_1|^alpha_1 sgn(x_1)
    for kk in range(1, n):
        psi = xm[kk]  # psi_k = x_k + sum_{i<k} dhat_i^{(k-1-i)}  (eq. 36)
        for ch in range(nch):
            i = chan[ch]
            if i < kk:
                psi += est[ch, kk - 1 - i]
        q += cp[kk] * spow(psi, cp[n + kk])
    for ch in range(nch):
        q += est[ch, n - 1 - chan[ch]]  # chi_z (eq. 36); z_3 in eq. 19
    return q


@njit(cache=True, inline="always")
def ctrl_deriv(ci, cp, chan, cs, xm, est, dcs):
    """Derivative of the controller's continuous states (observers, Remark-3 integral)."""
    n = ci[0]
    mode = ci[1]
    nch = ci[3]
    N = ci[4]
    nc = ci[5]
    if mode == MODE_DOB:
        kofs = 2 * n + 8
        for ch in range(nch):
            i = chan[ch]
            dob_deriv(cs, ch * N, N, xm[i], xm[i + 1], cp, kofs, dcs)
    elif mode == MODE_ESO:
        o = 2 * n
        for ch in range(nch):
            i = chan[ch]
            eso_deriv(cs, 2 * ch, xm[i], xm[i + 1], cp[o + 5], cp[o + 6], cp[o + 7], dcs)
    fill_estimates(ci, cp, chan, cs, xm, est)
    dcs[nc - 1] = surface_q(ci, cp, chan, xm, est)  # d/dt int q dt  (eq. 31)


@njit(cache=True, inline="always")
def ctrl_output(ci, cp, chan, cs, mem, xm, fval, gval, est):
    """Control at a sample: ``u = g^-1(-f - q + u_n)`` (eqs. 4-5, 20-21, 50-51).

    Returns ``(u, q)``.
    """
    fill_estimates(ci, cp, chan, cs, xm, est)
    q = surface_q(ci, cp, chan, xm, est)
    return (-fval - q + mem[0]) / gval, q


@njit(cache=True, inline="always")
def ctrl_switch(ci, cp, cs, mem, xm, sigma_exact):
    """Switching term at a sample, then the exact filter update (eqs. 6-7, 22-23, 30-31).

    ``sigma_exact`` is used only with ``sign_mode = exact``.  Updates ``mem`` in
    place: ``u_n(k+1) = e^{-T Ts} u_n(k) + (1 - e^{-T Ts})/T v(k)``.
    """
    n = ci[0]
    nc = ci[5]
    o = 2 * n
    if ci[2] == SIGN_EXACT:
        s = sgn(sigma_exact)
    else:
        h = xm[n - 1] + cs[nc - 1]  # h = x_n + int q dt  (eq. 31)
        s = sgn(h - mem[1])  # eq. (30), tau = Ts
        mem[1] = h
    v = -cp[o + 1] * s  # eq. (7) / (23)
    mem[0] = cp[o + 3] * mem[0] + cp[o + 4] * v  # eq. (6) / (22), exact ZOH discretisation
    mem[2] = v
    mem[3] = s
    return v


@njit(cache=True, inline="always")
def ctrl_advance(ci, cp, chan, cs, xm, est, dcs):
    """Discrete-block update of the observer and integral states: forward Euler over Ts."""
    ctrl_deriv(ci, cp, chan, cs, xm, est, dcs)
    Ts = cp[2 * ci[0] + 2]
    for j in range(ci[5]):
        cs[j] += Ts * dcs[j]


@njit(cache=True)
def controller_step(ci, cp, chan, cs, mem, xm, fval, gval, accel, est, dcs):
    """One sample of the controller as a discrete block (the embedded form).

    Output (``u = g^-1(-f - q + u_n)``), switching term and filter, then the
    forward-Euler update of the observer and integral states (:func:`ctrl_advance`).
    ``accel`` is the measured ``x_n'`` and is used only with ``sign = exact``
    (``sigma = accel + q``); with Remark 3 pass anything, e.g. ``nan``.
    The engine with ``sim.observer = "discrete"`` runs the same three calls.
    Returns ``u``.
    """
    u, q = ctrl_output(ci, cp, chan, cs, mem, xm, fval, gval, est)
    ctrl_switch(ci, cp, cs, mem, xm, accel + q)
    ctrl_advance(ci, cp, chan, cs, xm, est, dcs)
    return u
