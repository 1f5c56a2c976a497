"""The sampled-data closed loop: plant -> measurement -> observer -> controller -> hold -> plant.

This file is the engine's template (:mod:`dobtsmc.sim.codegen`): the block between
``# <engine>`` and ``# </engine>`` binds one kernel module (the controller, with its
layout constants and the plant's nominal model), the true plant and the disturbance
expressions; the rest is compiled as it stands.  Here the block binds the numerical
example, so the file reads (and lints) as ordinary Python.

Arrays (all float64 unless noted): ``xp`` true physical state; ``p`` true plant
parameters; ``pn`` nominal parameters; ``don`` switch-on times and ``dc`` numeric
constants of the disturbance expressions; ``pc`` controller parameters and ``s`` its
state (:mod:`dobtsmc.controllers.layout`); ``noise`` the measurement noise per sample
(one row of zeros for none); ``rec`` the record.
"""
import math

import numpy as np
from numba import njit

from dobtsmc.sim.rawview import rawf, rawi

# <engine>
from dobtsmc.controllers.core import *  # noqa: F403  (the kernel: constants and functions)
from dobtsmc.plants.canonical import (canonical as plant_canonical, canonical_dot as plant_canonical_dot,  # noqa: F401
                                      f_nom as plant_f, g_nom as plant_g, project as plant_project,
                                      rhs as plant_rhs)

REC_PHYS = False


@njit(cache=True, inline="always")
def disturbances(t, xc, on, dc, w):
    w[0] = (dc[0] + dc[1] * math.cos(dc[2] * t) - math.sin(t)) if t >= on[0] else 0.0
    w[1] = math.sin(dc[3] * t) if t >= on[1] else 0.0
# </engine>


@njit(cache=True, inline="always")
def plant_deriv(t, xp, u, p, pn, don, dc, xc, w, dxp):
    """True plant derivative ``dxp`` at ``(t, xp)`` under the held ``u``; ``xc`` its canonical state."""
    plant_canonical(xp, pn, xc)
    disturbances(t, xc, don, dc, w)
    plant_rhs(t, xp, u, p, w, dxp)


@njit(cache=True, inline="always")
def measure(xp, noise, kn, quant, ym):
    """Measurement: the physical state plus the noise of sample ``kn`` (held over the sample).

    A sensor with a resolution ``quant[j] > 0`` reports the nearest multiple of it
    (``floor(y / q + 1/2) q``: halves round up).
    """
    for j in range(N_Y):
        ym[j] = xp[j] + noise[kn, j]
        if quant[j] > 0.0:
            ym[j] = quant[j] * math.floor(ym[j] / quant[j] + 0.5)


@njit(cache=True, inline="always")
def record(rec, row, t, xc, xp, u, s, sigma, un, v, cdot, dm, w, nhat, slots):
    """One row: t, x, physical state, u, u_n, v, sigma, sgn used, its sigma, lumped d, d_hat, controller states."""
    c = 0
    rec[row, c] = t
    c += 1
    for j in range(N_X):
        rec[row, c] = xc[j]
        c += 1
    if REC_PHYS:
        for j in range(N_Y):
            rec[row, c] = xp[j]
            c += 1
    rec[row, c] = u
    rec[row, c + 1] = un
    rec[row, c + 2] = v
    rec[row, c + 3] = sigma
    rec[row, c + 4] = s[S_SGN]
    rec[row, c + 5] = s[S_SIGEST]
    c += 6
    for j in range(N_X - 1):
        rec[row, c] = cdot[j] - xc[j + 1]  # lumped mismatched d_j as the model sees it
        c += 1
    rec[row, c] = dm  # matched d_n
    c += 1
    for ch in range(nhat):
        rec[row, c] = w[W_EST + ch * N_X]  # d_hat of the observed channel
        c += 1
    for j in range(slots.size):
        rec[row, c] = s[slots[j]]
        c += 1


@njit(cache=True, nogil=True)
def run(xp0, p_, pn_, don_, dc_, pc_, s0, Ts, nsteps, nsub, noise_, quant_, delay, discrete, int_rk4, rec_, every,
        slots_, nhat):
    """Sampled-data closed loop; returns ``(status, k, which)`` -- status 1 = non-finite.

    At each sample ``t_k = k Ts``: measure, control (:func:`output`), the switching term
    (:func:`switch`, with the exact sigma from the truth), record; then the observer
    (discrete: :func:`advance`; continuous: in the RK4 stages below) and the plant over
    ``[t_k, t_k + Ts)`` under the held ``u`` by classical RK4 in ``nsub`` substeps.  With a
    computation delay of ``delay`` samples the plant gets ``u_{k - delay}`` (0 before).
    """
    nx = xp0.size
    # owners (alive for the whole call) ...
    o_xp = xp0.copy()
    o_s = s0.copy()
    o_w = np.zeros(max(don_.size, 1))
    o_n = np.zeros(4 * N_X)
    o_x = np.zeros(7 * nx)
    o_c = np.zeros(6 * S_NC)
    o_cw = np.zeros(W_SIZE + S_NC)
    o_u = np.zeros(delay + 1)
    # ... and unowned views of them for the hot loop (see rawview)
    p = rawf(p_)
    pn = rawf(pn_)
    don = rawf(don_)
    dc = rawf(dc_)
    pc = rawf(pc_)
    noise = rawf(noise_)
    rec = rawf(rec_)
    slots = rawi(slots_)
    xp = rawf(o_xp)
    s = rawf(o_s)
    wd = rawf(o_w)
    bn = rawf(o_n)
    xc = bn[0:N_X]
    xm = bn[N_X:2 * N_X]
    cdot = bn[2 * N_X:3 * N_X]
    xms = bn[3 * N_X:4 * N_X]
    bx = rawf(o_x)
    ym = bx[0:nx]
    dxp = bx[nx:2 * nx]
    bc = rawf(o_c)
    dcs = bc[0:S_NC]
    bw = rawf(o_cw)
    w = bw[0:W_SIZE]
    ct = bw[W_SIZE:W_SIZE + S_NC]
    ubuf = rawf(o_u)
    quant = rawf(quant_)
    cont = not discrete
    qs = cont and not int_rk4  # the Remark-3 integral's rate held at the sample's q
    noisy = noise.shape[0] > 1
    h = Ts / nsub
    row = 0
    for k in range(nsteps + 1):
        t = k * Ts
        kn = k if noisy else 0  # a noise-free run passes one row of zeros
        # --- measurement -> controller (held over [t, t + Ts): zero-order hold)
        measure(xp, noise, kn, quant, ym)
        un = s[S_UN]
        u = output(pc, pn, s, t, ym, xm, w)
        ubuf[k % (delay + 1)] = u
        ua = ubuf[(k - delay) % (delay + 1)] if k >= delay else 0.0  # the u the actuator applies
        # --- the truth at the sample: exact sigma and lumped disturbances
        plant_deriv(t, xp, ua, p, pn, don, dc, xc, wd, dxp)
        plant_canonical_dot(xp, dxp, pn, cdot)
        sigma = cdot[N_X - 1] + w[W_Q]
        v = switch(pc, s, xm, w, sigma)
        if not math.isfinite(u):  # states are checked after each step (x0 is validated finite)
            return 1, k, -1
        if k % every == 0:
            if noisy:  # the matched d_n as the model sees it, at the true state
                dm = cdot[N_X - 1] - plant_f(xc, t, pn) - plant_g(xc, t, pn) * ua
            else:  # without noise the measured state is the true one: f and g of the control law
                dm = cdot[N_X - 1] - w[W_F] - w[W_G] * ua
            record(rec, row, t, xc, xp, u, s, sigma, un, v, cdot, dm, w, nhat, slots)
            row += 1
        if k == nsteps:
            break
        if discrete:  # observer as a discrete block at Ts (the deployed form)
            advance(pc, s, xm, w, dcs)
        # --- plant (and continuous observer) over one sample: classical RK4, nsub substeps
        hold(t, h, nsub, xp, s, ua, p, pn, don, dc, pc, noise, kn, quant, xc, wd, ym, xm, xms, w, dxp, bx, bc, ct,
             cont, qs)
        for j in range(nx):
            if not math.isfinite(xp[j]):
                return 1, k + 1, j
        for j in range(S_NC):
            if not math.isfinite(s[j]):
                return 1, k + 1, nx + j
    return 0, nsteps, 0


@njit(cache=True, inline="always")
def hold(t, h, nsub, xp, s, u, p, pn, don, dc, pc, noise, kn, quant, xc, wd, ym, xm, xms, w, dxp, bx, bc, ct,
         cont, qs):
    """Hold: the plant (and, if ``cont``, the observer) over ``[t, t + nsub h)`` under the held ``u``.

    ``xm`` is the sample's measured canonical state (the observer's first stage).  Classical
    RK4 in ``nsub`` substeps of ``h``; the first stage is ``dxp``, the truth already
    evaluated at ``(t, xp)``; :func:`plant_project` after each substep.  ``bx``
    (7 nx) and ``bc`` (5 S_NC) are scratch, ``ct`` the stage controller state.
    """
    nx = xp.size
    k1x = bx[2 * nx:3 * nx]
    k2x = bx[3 * nx:4 * nx]
    k3x = bx[4 * nx:5 * nx]
    k4x = bx[5 * nx:6 * nx]
    xt = bx[6 * nx:7 * nx]
    k1c = bc[S_NC:2 * S_NC]
    k2c = bc[2 * S_NC:3 * S_NC]
    k3c = bc[3 * S_NC:4 * S_NC]
    k4c = bc[4 * S_NC:5 * S_NC]
    for sub in range(nsub):
        ts = t + sub * h
        if sub == 0:  # first stage = the truth already evaluated at the sample
            for j in range(nx):
                k1x[j] = dxp[j]
            if cont:  # the observer at the sample; q of the control law is the integral's rate
                observers_deriv(pc, s, xm, w, k1c)
                k1c[S_INT] = w[W_Q]
        else:
            _stage(ts, xp, s, u, p, pn, don, dc, pc, noise, kn, quant, xc, wd, ym, xms, w, k1x, k1c, cont, qs)
        for st in range(3):  # stages 2-4 from stages 1-3: one loop, so the stage is compiled once
            a = h if st == 2 else 0.5 * h
            kx = bx[(2 + st) * nx:(3 + st) * nx]
            kc = bc[(1 + st) * S_NC:(2 + st) * S_NC]
            for j in range(nx):
                xt[j] = xp[j] + a * kx[j]
            for j in range(S_NC):
                ct[j] = s[j] + a * kc[j]
            _stage(ts + a, xt, ct, u, p, pn, don, dc, pc, noise, kn, quant, xc, wd, ym, xms, w,
                   bx[(3 + st) * nx:(4 + st) * nx], bc[(2 + st) * S_NC:(3 + st) * S_NC], cont, qs)
        for j in range(nx):
            xp[j] += h / 6.0 * (k1x[j] + 2.0 * k2x[j] + 2.0 * k3x[j] + k4x[j])
        if cont:
            for j in range(S_NC):
                s[j] += h / 6.0 * (k1c[j] + 2.0 * k2c[j] + 2.0 * k3c[j] + k4c[j])
        plant_project(xp, p)


@njit(cache=True, inline="always")
def _stage(t, xp, s, u, p, pn, don, dc, pc, noise, kn, quant, xc, wd, ym, xms, w, dxp, ds, with_ctrl, q_held):
    """One RK4 stage: the plant, and (continuous mode) the observer fed the held-noise measurement.

    With ``q_held`` the Remark-3 integral's rate is the sample's ``q`` (``w[W_Q]``), as the
    deployed block integrates it; otherwise ``q`` at the stage (a continuous integrator).
    """
    plant_deriv(t, xp, u, p, pn, don, dc, xc, wd, dxp)
    if with_ctrl:
        measure(xp, noise, kn, quant, ym)
        measured_state(pc, pn, s, ym, xms)
        observers_deriv(pc, s, xms, w, ds)
        ds[S_INT] = w[W_Q] if q_held else integral_rate(pc, s, xms, w)  # the terms of deriv()


# ----------------------------------------------------------------------------- the plant alone
# Entry points for co-simulation (dobtsmc.interop.control): the true plant over one sample,
# called from Python once per sample, through the same hold() as run().


@njit(cache=True)
def plant_sample(t, xp, u, p, pn, don, dc, Ts, nsub):
    """The true plant over ``[t, t + Ts)`` under the held ``u``, in place on ``xp`` (:func:`hold`)."""
    nx = xp.size
    xc = np.zeros(N_X)
    wd = np.zeros(max(don.size, 1))
    bx = np.zeros(7 * nx)
    dxp = bx[nx:2 * nx]
    plant_deriv(t, xp, u, p, pn, don, dc, xc, wd, dxp)
    none = np.zeros(max(S_NC, W_SIZE, P_SIZE))  # the controller's arrays, unused (no observer)
    bc = np.zeros(6 * S_NC)
    noise = np.zeros((1, nx))
    quant = np.zeros(nx)
    hold(t, Ts / nsub, nsub, xp, none, u, p, pn, don, dc, none, noise, 0, quant, xc, wd, bx[0:nx], none, none, none,
         dxp, bx, bc, none, False, False)


@njit(cache=True)
def plant_accel(t, xp, u, p, pn, don, dc):
    """True canonical ``x_n'`` at ``(t, xp)`` under ``u``: the ``accel`` of :func:`run`'s exact sigma."""
    xc = np.zeros(N_X)
    wd = np.zeros(max(don.size, 1))
    dxp = np.zeros(xp.size)
    cdot = np.zeros(N_X)
    plant_deriv(t, xp, u, p, pn, don, dc, xc, wd, dxp)
    plant_canonical_dot(xp, dxp, pn, cdot)
    return cdot[N_X - 1]
