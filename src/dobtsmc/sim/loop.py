"""The sampled-data closed loop: plant -> measurement -> observer -> controller -> hold -> plant.

This file is the engine's template (:mod:`dobtsmc.sim.codegen`): the block between
``# <engine>`` and ``# </engine>`` binds one kernel module (the controller, with its
layout constants and the plant's nominal model), the true plant and the disturbance
expressions; the rest is compiled as it stands.  Here the block binds the numerical
example, so the file reads (and lints) as ordinary Python.

The loop's inputs come in groups, in the order of the signal path (all arrays float64
unless noted):

* ``plant = (p, pn, don, dc)``: the true plant's parameters, the nominal ones (the
  canonical map and the controller's model), the switch-on times and the numeric
  constants of the disturbance expressions;
* ``sensor = (noise, quant, cmd)``: the measurement noise per sample (one row of zeros for
  none), the sensor resolution and the step command per sample (a steps reference; a table reference:
  ``r..r^(n)`` of each sample, ``N_X + 1`` per sample; else one 0);
* ``pc``: the observer's and controller's parameters, ``s`` their state
  (:mod:`dobtsmc.controllers.layout`);
* ``timing = (Ts, nsteps, nsub, delay)`` and ``modes = (discrete, int_rk4)``: the
  sampling, the RK4 substeps of the hold, the computation delay and the observer mode;
* ``record = (rec, every, slots, hats)``: the record, every how many samples, and the slots of ``s``
  and ``w`` its last columns read (:func:`dobtsmc.controllers.signals.record_signals`);
* ``state`` (:func:`new_state`): everything one call of :func:`run` hands to the next.

Functions are compiled once per signature and inlined by LLVM (``forceinline``), not
copied into their callers by numba (``inline="always"``): the loop runs as fast, the
bits are the same, and a new engine compiles in seconds instead of half a minute.
"""

import math

import numpy as np
from numba import njit

from dobtsmc.sim.rawview import copy, local, rawf, rawi

# The loop's own pieces: inlined by LLVM into run(), never called from Python (so numba
# builds no Python or C wrapper for them: a fifth less compile time)
inner = njit(forceinline=True, no_cpython_wrapper=True, no_cfunc_wrapper=True)

# the block below is generated, byte for byte, when a module is built from this file: not formatted
__all__ = [
    "disturbances",
    "blocks",
    "plant_deriv",
    "measure",
    "actuator",
    "record_row",
    "beyond",
    "new_state",
    "run",
    "truth",
    "law",
    "reference",
    "first_nonfinite",
    "hold",
    "next_stage",
    "plant_sample",
    "plant_accel",
]  # the functions (the generated block's constants vary per build)

# fmt: off
# <engine>
from dobtsmc.controllers.core import *  # noqa: F403  (the kernel: constants and functions)
from dobtsmc.plants.canonical import (canonical as plant_canonical, canonical_dot as plant_canonical_dot,  # noqa: F401
                                      f_nom as plant_f, g_nom as plant_g, project as plant_project,
                                      rhs as plant_rhs)

N_P = 2
N_D = 2
HAS_REF = False
TRUE_D = False
D_TIME_ONLY = True
REF_TABLE = False
R_X = 1
R_PHYS = 3
R_U = 3
R_UN = 4
R_V = 5
R_SIGMA = 6
R_SGN = 7
R_SIGEST = 8
R_D = 9
R_EST = 11
from dobtsmc._math import sgn  # noqa: E402, F401


@inner
def disturbances(t, xp, xc, u, p, on, dc, w) -> None:
    w[0] = ((dc[0] + (dc[1] * math.cos((dc[2] * t)))) - math.sin(t)) if t >= on[0] else 0.0
    w[1] = math.sin((dc[3] * t)) if t >= on[1] else 0.0
# </engine>
# fmt: on


def blocks(*sizes) -> tuple:
    """Offsets of consecutive blocks of the given sizes, then the total: ``blocks(2, 3) == (0, 2, 5)``."""
    out, o = [], 0
    for size in sizes:
        out.append(o)
        o += size
    return (*out, o)


# The loop's scratch, local to each call of run() (rawview.local: on its stack, where the optimiser keeps it in
# registers), at these offsets: the canonical state, the measured one, its derivative, a stage's measured one;
# the measurement, the plant's derivative, the RK4 stages of the plant and its stage state; the observer's
# derivative and RK4 stages.  N_P: the plant's physical states; N_W: the disturbances, then r..r^(n).
BN_XC, BN_XM, BN_CDOT, BN_XMS, BN_SIZE = blocks(N_X, N_X, N_X, N_X)
BX_YM, BX_DXP, BX_K1, BX_K2, BX_K3, BX_K4, BX_XT, BX_SIZE = blocks(N_P, N_P, N_P, N_P, N_P, N_P, N_P)
BC_DS, BC_K1, BC_K2, BC_K3, BC_K4, BC_SIZE = blocks(S_NC, S_NC, S_NC, S_NC, S_NC)
N_W = max(N_D + (N_X + 1 if HAS_REF else 0), 1)


@inner
def plant_deriv(t, xp, u, plant, xc, wd, dxp) -> None:
    """True plant derivative ``dxp`` at ``(t, xp)`` under the held ``u``; ``xc`` its canonical state.  The
    disturbance expressions may read ``t``, both states, ``u`` and the true parameters ``p``."""
    p, pn, don, dc = plant
    plant_canonical(xp, pn, xc)
    disturbances(t, xp, xc, u, p, don, dc, wd)
    plant_rhs(t, xp, u, p, wd, dxp)


@njit(cache=True, forceinline=True)
def measure(xp, sensor, kn, ym) -> None:
    """Measurement: the physical state plus the noise of sample ``kn`` (held over the sample).

    A sensor with a resolution ``quant[j] > 0`` reports the nearest multiple of it
    (``floor(y / q + 1/2) q``: halves round up).
    """
    noise, quant = sensor
    for j in range(N_Y):
        ym[j] = xp[j] + noise[kn, j]
        if quant[j] > 0.0:
            ym[j] = quant[j] * math.floor(ym[j] / quant[j] + 0.5)


@njit(cache=True, forceinline=True)
def actuator(ubuf, k, delay, u) -> float:
    """The computation delay: stores ``u_k`` in the ring buffer ``ubuf`` (``delay + 1`` long) and returns the
    control the actuator applies at sample ``k``: ``u_{k - delay}`` (0 before the first arrives)."""
    ubuf[k % (delay + 1)] = u
    return ubuf[(k - delay) % (delay + 1)] if k >= delay else 0.0


@inner
def record_row(record, row, t, xc, xp, u, ua, s, sigma, un, v, cdot, pn, ws) -> int:
    """One row of the record: the columns ``R_*`` of :func:`dobtsmc.controllers.signals.record_signals`.

    t, x, the physical state, u, u_n, v, sigma, the sgn used and its sigma, the lumped d; then the
    estimates ``w[hats[j]]`` and the controller states ``s[slots[j]]``.  ``ua`` is the control the
    actuator applies.  Every lumped disturbance is computed on the true state ``xc`` with the nominal model
    ``pn``, whatever the sensors and the estimator.  ``ws = (w, wr, bound)``: the controller's scratch, the copy of
    it the estimates are read from (at run-time slots: from a copy, so ``w`` itself stays in registers) and the
    divergence bounds.  Returns :func:`beyond` of the recorded plant state.
    """
    rec, _, slots, hats = record
    w, wr, bound = ws
    if hats.size > 0:  # what the record reads of w (controllers/signals.py): the estimates, w[:W_Q], and r, w[W_REF]
        copy(wr, w, W_Q)
        wr[W_REF] = w[W_REF]
    # the matched d_n as the nominal model sees it, at the TRUE state (never the measured or estimated one, which
    # differs with noise, a quantum or an estimator)
    dm = cdot[N_X - 1] - plant_f(xc, t, pn) - plant_g(xc, t, pn) * ua
    rec[row, 0] = t
    for j in range(N_X):
        rec[row, R_X + j] = xc[j]
    for j in range(R_U - R_PHYS):
        rec[row, R_PHYS + j] = xp[j]
    rec[row, R_U] = u
    rec[row, R_UN] = un
    rec[row, R_V] = v
    rec[row, R_SIGMA] = sigma
    rec[row, R_SGN] = s[S_SGN]
    rec[row, R_SIGEST] = s[S_SIGEST]
    for j in range(N_X - 1):
        rec[row, R_D + j] = cdot[j] - xc[j + 1]  # lumped mismatched d_j as the model sees it
    rec[row, R_D + N_X - 1] = dm  # matched d_n
    for j in range(hats.size):
        rec[row, R_EST + j] = wr[hats[j]]  # d_hat of an observed channel
    c = R_EST + hats.size
    for j in range(slots.size):
        rec[row, c + j] = s[slots[j]]
    return beyond(xp, bound)


def new_state(xp0: np.ndarray, s0: np.ndarray, ndist: int, delay: int) -> tuple:
    """The loop's state at ``k = 0``: ``(xp, s, ubuf)``, carried from one call of :func:`run` to the next, so
    that a run in pieces is the run in one piece, bit for bit: the true plant state, the controller state and
    the delayed controls.  ``ndist``: the expressions (at most ``N_W``, the loop's room for them)."""
    if ndist > N_W:
        raise ValueError(f"ndist = {ndist}: the engine was built for at most {N_W} expressions")
    return np.array(xp0, dtype=np.float64), np.array(s0, dtype=np.float64), np.zeros(delay + 1)


@njit(cache=True, nogil=True)
def run(state, plant_, sensor_, pc_, timing, modes, record_, k0, k1, row) -> tuple:
    """Samples ``k0 <= k < k1`` of the closed loop; ``(status, k, which, row)``: status 1 = non-finite (``which``
    -1 the control, else the state's index), 2 / 3 = plant state ``which`` beyond its bound (``record_[4]``,
    sim/divergence.py) in the row just recorded / at the call's end; ``k`` the next (or failing) sample, ``row`` the
    record's next row.  Each sample ``t_k = k Ts``: measure, control (:func:`output`), switching term (:func:`switch`,
    exact sigma from the truth), record; then the observer (discrete: :func:`advance`; else in the RK4 stages) and
    the plant over ``[t_k, t_k + Ts)`` under the held ``u`` (RK4, ``nsub`` substeps; ``delay``: ``u_{k - delay}``).
    Parameters, resolutions and scratch are local to the call (:func:`dobtsmc.sim.rawview.local`: in registers)."""
    (Ts, nsteps, nsub, delay), (discrete, int_rk4) = timing, modes
    pc, quant, bound = local(P_SIZE), local(N_Y), local(N_P)
    copy(pc, rawf(pc_), P_SIZE)
    copy(quant, rawf(sensor_[1]), N_Y)
    copy(bound, rawf(record_[4]), N_P)
    w, wr, bn, bx, bc = local(W_SIZE), local(W_SIZE), local(BN_SIZE), local(BX_SIZE), local(BC_SIZE)
    ct, wd = local(S_NC), local(N_W)
    xp, s, ubuf = rawf(state[0]), rawf(state[1]), rawf(state[2])  # unowned views (rawview), alive for the call
    plant = (rawf(plant_[0]), rawf(plant_[1]), rawf(plant_[2]), rawf(plant_[3]))
    pn, noise = plant[1], rawf(sensor_[0])
    record, sensor = (rawf(record_[0]), record_[1], rawi(record_[2]), rawi(record_[3])), (noise, quant)
    xc, xm, cdot = bn[BN_XC:BN_XM], bn[BN_XM:BN_CDOT], bn[BN_CDOT:BN_XMS]  # canonical, measured, its derivative
    ym, dxp, k1c = bx[BX_YM:BX_DXP], bx[BX_DXP:BX_K1], bc[BC_K1:BC_K2]
    work, model = (xc, wd, ym, bn[BN_XMS:BN_SIZE], w), (plant, sensor, pc)
    cont = not discrete
    # observer in the stages; Remark 3's integral's rate held; every observer at rest (TSMC): no stage measurement
    flags = (cont, cont and not int_rk4, cont and not int_rk4 and observers_move(pc) != 1.0)
    noisy, every = noise.shape[0] > 1, record[1]
    krec = (k0 + every - 1) // every * every  # the next recorded sample
    for k in range(k0, k1):
        t = k * Ts
        kn = k if noisy else 0  # a noise-free run passes one row of zeros
        # --- plant -> measurement -> observer and controller (u held over [t, t + Ts): zero-order hold)
        measure(xp, sensor, kn, ym)
        if HAS_REF or PREFILTER or REF_TABLE:
            reference(t, k, xp, plant, sensor_[2], xc, wd, w)  # (sensor's 3rd: the command, or a table's r..)
        un = s[S_UN]
        if pc[P_MODE] == MODE_ESO:  # (the same calls: with the kind known the ESO's rate is computed once for both)
            u = law(pc, pn, s, t, ym, xm, w, k1c, flags)
        else:
            u = law(pc, pn, s, t, ym, xm, w, k1c, flags)
        ua = u if delay == 0 else actuator(ubuf, k, delay, u)  # the u the actuator applies
        sigma = truth(t, xp, ua, plant, xc, wd, dxp, cdot, w)  # the exact sigma at the sample, from the true state
        v = switch(pc, s, xm, w, sigma)
        if not math.isfinite(u):  # states are checked after each step (x0 is validated finite)
            return 1, k, -1, row
        if k == krec:
            bad = record_row(record, row, t, xc, xp, u, ua, s, sigma, un, v, cdot, pn, (w, wr, bound))
            row, krec = row + 1, krec + every
            if bad >= 0:  # a finite blow-up, seen in the row just recorded
                return 2, k, bad, row
        if k == nsteps:
            return 0, k + 1, 0, row
        if discrete:  # observer as a discrete block at Ts (the deployed form)
            advance(pc, s, xm, w, bc[BC_DS:BC_K1])
        # --- hold -> plant (and continuous observer) over one sample: classical RK4, nsub substeps
        hold(t, Ts / nsub, nsub, xp, s, ua, model, kn, work, (bx, bc, ct), flags)
        bad = first_nonfinite(xp, s, pc)
        if bad >= 0:
            return 1, k + 1, bad, row
    bad = beyond(xp, bound)  # the state the next call starts from (recorded by it, unless between records)
    return (0, k1, 0, row) if bad < 0 else (3, k1, bad, row)


@inner
def beyond(xp, bound) -> int:
    """Index of the first plant state ``|xp[j]| > bound[j]`` (its divergence bound), or -1 (a NaN is no breach:
    :func:`first_nonfinite` stops the loop at it)."""
    for j in range(N_P):
        if abs(xp[j]) > bound[j]:
            return j
    return -1


@inner
def truth(t, xp, ua, plant, xc, wd, dxp, cdot, w) -> float:
    """The truth at the sample: the plant's rate under ``ua`` (``dxp``), the canonical state's derivative
    (``cdot``, the lumped disturbances' source) and the exact ``sigma = e_n' + q`` (eq. 36 in error coordinates)."""
    plant_deriv(t, xp, ua, plant, xc, wd, dxp)
    plant_canonical_dot(xp, dxp, plant[1], cdot)
    return cdot[N_X - 1] - w[W_REF + N_X] + w[W_Q]


@inner
def law(pc, pn, s, t, ym, xm, w, k1c, flags) -> float:
    """The control at the sample (:func:`output`) and, in continuous mode (``flags``: :func:`run`'s), the observers'
    rate there (the first RK4 stage) into ``k1c``, before anything writes ``s``."""
    u = output(pc, pn, s, t, ym, xm, w)
    if flags[0]:
        if not flags[2]:  # (else their rates are zeros nobody reads)
            observers_deriv(pc, s, xm, w, k1c)
        k1c[S_INT] = w[W_Q]  # q of the control law is the integral's rate
    return u


@inner
def reference(t, k, xp, plant, cmd, xc, wd, w) -> None:
    """The reference at sample ``k``, for the law in error coordinates: an expression's ``r..r^(n)`` into
    ``w[W_REF:]`` (the expressions after the ``N_D`` disturbances, evaluated at the true state as
    :func:`plant_deriv` does), a table's (``cmd``: ``N_X + 1`` per sample), or a steps reference's command
    ``cmd[k]`` into ``w[W_CMD]`` (the controller's prefilter makes ``r..r^(n)`` of it).  The disturbances written here are not read (:func:`plant_deriv`
    computes them again under the held ``u``, unknown yet: NaN here, so that nothing raises)."""
    if HAS_REF:
        plant_canonical(xp, plant[1], xc)
        disturbances(t, xp, xc, math.nan, plant[0], plant[2], plant[3], wd)
        for j in range(N_X + 1):
            w[W_REF + j] = wd[N_D + j]
    if REF_TABLE:
        for j in range(N_X + 1):
            w[W_REF + j] = cmd[k * (N_X + 1) + j]
    if PREFILTER:
        w[W_CMD] = cmd[k]


@inner
def first_nonfinite(xp, s, pc) -> int:
    """Index of the first non-finite plant state ``xp[j]`` (``j``) or controller state ``s[j]`` (``N_P + j``), or -1.

    An observer block at rest (:func:`hold`) keeps its finite initial value: it is not checked."""
    for j in range(N_P):
        if not math.isfinite(xp[j]):
            return j
    nmov = channel_rates(pc)
    for j in range(S_OBS, S_OBS2):
        if (j - S_OBS) % N_OBS < nmov and not math.isfinite(s[j]):
            return N_P + j
    if matched_observer(pc) == 1.0:
        for j in range(S_OBS2, S_OUT):
            if not math.isfinite(s[j]):
                return N_P + j
    for j in range(S_OUT, S_NC):
        if not math.isfinite(s[j]):
            return N_P + j
    return -1


@inner
def hold(t, h, nsub, xp, s, u, model, kn, work, bufs, flags) -> None:
    """Hold: the plant (and, if ``flags[0]``, the observer) over ``[t, t + nsub h)`` under the held ``u``.

    ``model = (plant, sensor, pc)``, ``kn`` the sample's row of the noise, ``work`` the stage's
    arrays (:func:`_stage`), ``bufs = (bx, bc, ct)``: the RK4 stages of the plant (``BX_*``, the
    first of them ``dxp``, the truth already evaluated at ``(t, xp)``) and of the observer
    (``BC_*``, the first of them, if ``flags[0]``, already evaluated at the sample by
    :func:`run`) and the stage controller state.  Classical RK4 in ``nsub`` substeps of
    ``h``; :func:`plant_project` after each substep.
    """
    bx, bc, ct = bufs
    pc = model[2]
    dxp, xt = bx[BX_DXP:BX_K1], bx[BX_XT:BX_SIZE]
    k1x, k2x, k3x, k4x = bx[BX_K1:BX_K2], bx[BX_K2:BX_K3], bx[BX_K3:BX_K4], bx[BX_K4:BX_XT]
    k1c, k2c, k3c, k4c = bc[BC_K1:BC_K2], bc[BC_K2:BC_K3], bc[BC_K3:BC_K4], bc[BC_K4:BC_SIZE]
    # the continuous controller states that move: a block at rest (its rate 0, read by nothing) is left alone
    moving = (channel_rates(pc), matched_observer(pc) == 1.0)
    stage = (xp, s, u, kn, moving, xt)
    tw = t  # the time of the disturbances in work (the truth at the sample)
    for sub in range(nsub):
        ts = t + sub * h
        if sub == 0:  # first stage = the truth already evaluated at the sample (and the observer's rate, k1c)
            for j in range(N_P):
                k1x[j] = dxp[j]
        else:
            _stage(ts, xp, s, u, model, kn, work, k1x, k1c, flags, ts == tw)
        # stages 2-4 from stages 1-3, written out (constant offsets: the stages' scratch stays in registers)
        tb = ts + 0.5 * h
        next_stage(ts, 0.5 * h, ts, (k1x, k1c), (k2x, k2c), stage, model, work, ct, flags)
        next_stage(ts, 0.5 * h, tb, (k2x, k2c), (k3x, k3c), stage, model, work, ct, flags)
        next_stage(ts, h, tb, (k3x, k3c), (k4x, k4c), stage, model, work, ct, flags)
        tw = ts + h
        for j in range(N_P):
            xp[j] += h / 6.0 * (k1x[j] + 2.0 * k2x[j] + 2.0 * k3x[j] + k4x[j])
        if flags[0]:  # block by block: the optimiser keeps each at constant offsets
            for j in range(S_OBS, S_OBS2):
                if (j - S_OBS) % N_OBS < moving[0]:
                    s[j] += h / 6.0 * (k1c[j] + 2.0 * k2c[j] + 2.0 * k3c[j] + k4c[j])
            if moving[1]:
                for j in range(S_OBS2, S_OUT):
                    s[j] += h / 6.0 * (k1c[j] + 2.0 * k2c[j] + 2.0 * k3c[j] + k4c[j])
            for j in range(S_OUT, S_NC):
                s[j] += h / 6.0 * (k1c[j] + 2.0 * k2c[j] + 2.0 * k3c[j] + k4c[j])
        plant_project(xp, model[0][0])


@inner
def next_stage(ts, a, tw, kin, kout, stage, model, work, ct, flags) -> None:
    """The RK4 stage at ``ts + a`` from the stage ``kin`` before it, into ``kout`` (plant, controller).

    ``tw``: the time of the disturbances in ``work`` (the stage before's).  ``stage = (xp, s,
    u, kn, moving, xt)``: only the controller states that move (:func:`hold`) get a stage state.
    """
    xp, s, u, kn, moving, xt = stage
    for j in range(N_P):
        xt[j] = xp[j] + a * kin[0][j]
    kc = kin[1]
    if flags[0]:  # block by block (as in hold)
        for j in range(S_OBS, S_OBS2):
            if (j - S_OBS) % N_OBS < moving[0]:
                ct[j] = s[j] + a * kc[j]
        if moving[1]:
            for j in range(S_OBS2, S_OUT):
                ct[j] = s[j] + a * kc[j]
        for j in range(S_OUT, S_NC):
            ct[j] = s[j] + a * kc[j]
    _stage(ts + a, xt, ct, u, model, kn, work, kout[0], kout[1], flags, ts + a == tw)


@inner
def _stage(t, xp, s, u, model, kn, work, dxp, ds, flags, again):
    """One RK4 stage: the plant, and (``flags[0]``: continuous mode) the observer fed the held-noise measurement.

    ``work = (xc, wd, ym, xms, w)``: the stage's canonical state, disturbances,
    measurement, measured canonical state and the controller's scratch.  ``again``: the
    stage is at the time of the disturbances ``wd`` still holds (RK4's third stage is at the second's).  With
    ``flags[1]`` the Remark-3 integral's rate is the sample's ``q`` (``w[W_Q]``), as the
    deployed block integrates it; otherwise ``q`` at the stage (a continuous integrator).
    """
    plant, sensor, pc = model
    xc, wd, ym, xms, w = work
    if again and D_TIME_ONLY:  # the disturbances at this time: they read no state, and u is held
        plant_rhs(t, xp, u, plant[0], wd, dxp)
    else:
        plant_deriv(t, xp, u, plant, xc, wd, dxp)
    if flags[2]:  # every observer at rest, the integral's rate held: no measurement needed
        ds[S_INT] = w[W_Q]
    elif flags[0]:
        if HAS_REF and not flags[1]:  # a continuous integrator of q: the reference at the stage
            for j in range(N_X + 1):
                w[W_REF + j] = wd[N_D + j]
        measure(xp, sensor, kn, ym)
        measured_state(plant[1], s, ym, xms)
        observers_deriv(pc, s, xms, w, ds)
        ds[S_INT] = w[W_Q] if flags[1] else integral_rate(pc, s, xms, w)  # the terms of deriv()


# ----------------------------------------------------------------------------- the plant alone
# Entry points for co-simulation (dobtsmc.interop.control): the true plant over one sample,
# called from Python once per sample, through the same hold() as run().


@njit(cache=True)
def plant_sample(t, xp, u, p, pn, don, dc, Ts, nsub) -> None:
    """The true plant over ``[t, t + Ts)`` under the held ``u``, in place on ``xp`` (:func:`hold`)."""
    plant = (p, pn, don, dc)
    bx = np.zeros(BX_SIZE)
    none = np.zeros(max(S_NC, W_SIZE, P_SIZE))  # the controller's arrays, unused (no observer)
    work = (np.zeros(N_X), np.zeros(max(don.size, 1)), bx[BX_YM:BX_DXP], none, none)
    plant_deriv(t, xp, u, plant, work[0], work[1], bx[BX_DXP:BX_K1])
    sensor = (np.zeros((1, N_P)), np.zeros(N_P))
    bufs = (bx, np.zeros(BC_SIZE), none)
    hold(t, Ts / nsub, nsub, xp, none, u, (plant, sensor, none), 0, work, bufs, (False, False, False))


@njit(cache=True)
def plant_accel(t, xp, u, p, pn, don, dc) -> float:
    """True canonical ``x_n'`` at ``(t, xp)`` under ``u``: the ``accel`` of :func:`run`'s exact sigma."""
    xc = np.zeros(N_X)
    wd = np.zeros(max(don.size, 1))
    dxp = np.zeros(xp.size)
    cdot = np.zeros(N_X)
    plant_deriv(t, xp, u, (p, pn, don, dc), xc, wd, dxp)
    plant_canonical_dot(xp, dxp, pn, cdot)
    return cdot[N_X - 1]
