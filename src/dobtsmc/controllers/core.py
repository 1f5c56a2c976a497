"""The controller kernel: one definition of the control law, as pure functions over arrays.

Every consumer runs these functions: the simulator's engine (inlined in its loop), the
step-by-step :class:`~dobtsmc.controllers.discrete.DiscreteController`, the
python-control wrapper, and the exported C (translated from this very file by
:mod:`dobtsmc.export.cgen`).  They are written in that translator's restricted Python:
scalars, 1-D float arrays indexed by the named offsets of
:mod:`dobtsmc.controllers.layout`, ``for .. in range``, ``if``, calls of functions of
the kernel, the observers and the plant's nominal model.

One full-order terminal sliding surface serves all three controllers of the paper:

    sigma = x_n' + sum_{k=2..n} c_k |psi_k|^alpha_k sgn(psi_k) + c_1 |x_1|^alpha_1 sgn(x_1) + chi   (eq. 36)
    psi_k = x_k + sum_{i<k} dhat_i^{(k-1-i)},   chi = sum_i dhat_i^{(n-i)}

* DOBTSMC (eqs. 19-23, 36, 49-51): estimates from the finite-time DOB (eqs. 15, 34).
* TSMC (eqs. 3-8): the same with every estimate zero (Remark 4: DOBTSMC with the
  observer at rest *is* TSMC, so it is the same code).
* ESOSMC (eq. 40 and the law ``u = g^-1(-f - c2 (x2 + Z2) - c1 x1 - Z2' + u_n)``): the
  same with all ``alpha_k = 1`` (a linear surface) and ESO estimates (eq. 39).
* PID (not in the paper; :mod:`dobtsmc.controllers.pid`): ``MODE_PID`` runs :func:`pid_output`, the observers at rest.

Tracking (not in the paper): with a reference ``r`` for ``x_1`` the errors ``e_1 = x_1 - r``,
``e_i = x_i - r^{(i-1)}`` obey ``e_i' = e_{i+1} + d_i``, ``e_n' = f + g u + d_n - r^{(n)}``: the
chain of eq. (33) with the same ``d_i``.  So the observers are unchanged (they estimate
``d_i`` from the states), the surface, Remark 3's ``h`` and eq. (32)'s sigma act on ``e``
and ``r^{(n)}`` enters ``u_eq``.  The caller writes ``r, r', ..., r^{(n)}`` at the sample
into ``w[W_REF:]``; zeros (regulation) give the same bits as ``x`` itself.

The control law is ``u = g^-1 (u_eq + u_n)`` with ``u_eq = -f - q`` (eqs. 4-5, 20-21,
50-51), ``q`` the sum above; ``u_n' + T u_n = v`` (eqs. 6, 22) discretised exactly for a
held ``v``; ``v = -gain sgn(sigma)`` (eqs. 7, 23), ``gain = rho2 + kT + eta``.
``sgn(sigma)`` comes either from the exact sigma (needs the true ``x_n'``) or from
Remark 3: ``sgn(h(t) - h(t - Ts))`` with ``h = x_n + int q dt`` (eqs. 30-31).

Arrays: ``pc`` the controller's parameters (``P_*``; ``p`` is the true plant's, in plants/
and the loop), ``pn`` the plant's nominal parameters, ``s`` the controller state (``S_*``: observer block, Remark-3 integral, then the filter memory),
``xm`` the measured canonical state, ``w`` scratch (``W_*``: estimates and ``q``), ``ds``
the derivative of the continuous part ``s[0:S_NC]``.

The block between ``# <layout>`` and ``# </layout>`` holds the constants of one
structure (here the numerical example: n = 2, channel 1) and the plant's nominal
model; :mod:`dobtsmc.controllers.kernel` generates a module for each structure with its
own block (a test checks this one equals what layout.py writes).
"""

import math  # noqa: F401

from numba import njit

from dobtsmc._math import sgn, spow
from dobtsmc.controllers.actuation import clamp_input, pid_memory
from dobtsmc.observers.dob import chain_deriv, dob_deriv, dob_v1
from dobtsmc.observers.eso import eso_deriv, eso_rate

# the block below is generated, byte for byte, when a module is built from this file: not formatted
# fmt: off
# <layout>
from dobtsmc.plants.canonical import canonical as plant_canonical, f_nom as plant_f, g_nom as plant_g
N_X = 2
N_Y = 2
N_OBS = 3
NCH = 1
N_OUT = 0
OUTPUT_FB = False
PREFILTER = False
U_LIMITS = True
KALMAN = False
N_KF = 0
N_KM = 0
N_KC = 0
P_C = 0
P_ALPHA = 2
P_MODE = 4
P_SIGN = 5
P_LAG = 6
P_COMP = 7
P_ULIM = 8
P_USTEP = 11
P_T = 12
P_GAIN = 13
P_TS = 14
P_FA = 15
P_FB = 16
P_OBS_SUB = 17
P_OBS_H = 18
P_ESO_A1 = 19
P_ESO_A2 = 20
P_ESO_B = 21
P_DOB_K = 22
P_DOB_MU = 25
P_DOB2_K = 28
P_DOB2_MU = 31
P_OUT_K = 34
P_OUT_MU = 34
P_Z0_SET = 34
P_Z0 = 35
P_PRE_AD = 38
P_PRE_BD = 38
P_KF_M = 38
P_KF_DOB = 38
P_PID = 38
P_PID_FF = 42
P_SIZE = 43
S_OBS = 0
S_OBS2 = 3
S_OUT = 6
S_INT = 6
S_KF = 7
S_NC = 7
S_UN = 7
S_V = 8
S_SGN = 9
S_SIGEST = 10
S_HIDX = 11
S_PRE = 12
S_KFU = 12
S_KFN = 12
S_ULAST = 12
S_USTART = 13
S_PID = 14
S_HBUF = 17
W_EST = 0
W_Q = 2
W_F = 3
W_G = 4
W_U = 5
W_UON = 6
W_ULO = 7
W_UHI = 8
W_PIDE = 9
W_PIDD = 10
W_XR = 11
W_DZ = 13
W_REF = 13
W_CMD = 16
W_KFX = 16
W_KFK = 16
W_KFT = 16
W_KFI = 16
W_SIZE = 16
MODE_NONE = 0
MODE_DOB = 1
MODE_ESO = 2
MODE_PID = 3
N_OBS2 = 3
SIGN_EXACT = 0
SIGN_REMARK3 = 1
SIGN_OBSERVER = 2
CHAN = (0,)
KF_MEAS = (0,)
KF_CHAN = (0,)
# </layout>
# fmt: on


@njit(cache=True, forceinline=True)
def estimates(pc, s, xm, w) -> None:
    """``w[W_EST + ch N_X + j]`` = estimate of ``d_i^{(j)}`` for observed channel ``i = CHAN[ch]``."""
    mode = pc[P_MODE]
    for ch in range(NCH):
        b = S_OBS + ch * N_OBS
        e = W_EST + ch * N_X
        if channel_dob(pc) == 1.0:
            for j in range(N_X):
                w[e + j] = s[b + 1 + j]  # z_2 = dhat, z_3 = dhat', ... (eq. 34)
        else:  # (both branches end writing the same slots, which keeps the optimiser's stores at fixed offsets)
            if mode == MODE_ESO:
                w[e] = s[b + 1]  # Z2 = dhat (eq. 39)
                w[e + 1] = eso_rate(s[b], xm[CHAN[ch]], pc[P_ESO_A2], pc[P_ESO_B])  # Z2' (eq. 39)
            else:
                w[e] = 0.0
                w[e + 1] = 0.0
            for j in range(2, N_X):
                w[e + j] = 0.0
        if KALMAN and mode == MODE_DOB and pc[P_KF_DOB] == 1.0:  # the estimator's d_i, d_i' in place of the DOB's
            for c in range(N_KC):
                if KF_CHAN[c] == CHAN[ch]:
                    for j in range(N_X):
                        w[e + j] = 0.0
                    w[e] = s[S_KF + N_X + 2 * c]
                    w[e + 1] = s[S_KF + N_X + 2 * c + 1]


@njit(cache=True, forceinline=True)
def surface_q(pc, xm, w) -> float:
    """``q``: everything in sigma except ``e_n'`` (eqs. 3, 19, 36, 40, 49), in error coordinates.

    ``e_k = x_k - r^{(k-1)}`` with the reference in ``w[W_REF:]`` (zeros: ``e = x``, regulation):
    the errors obey the chain of eq. (33) with the same ``d_i``, so the surface acts on ``e``.
    """
    q = pc[P_C] * spow(xm[0] - w[W_REF], pc[P_ALPHA])  # c_1 |e_1|^alpha_1 sgn(e_1)
    for k in range(1, N_X):
        psi = xm[k] - w[W_REF + k]  # psi_k = e_k + sum_{i<k} dhat_i^{(k-1-i)}  (eq. 36)
        for ch in range(NCH):
            i = CHAN[ch]
            if i < k:
                psi += w[W_EST + ch * N_X + k - 1 - i]
        q += pc[P_C + k] * spow(psi, pc[P_ALPHA + k])
    for ch in range(NCH):
        q += w[W_EST + ch * N_X + N_X - 1 - CHAN[ch]]  # chi_z (eq. 36); z_3 in eq. 19
    return q


@njit(cache=True, forceinline=True)
def held_rate(w) -> float:
    """``f + g u`` at the sample, held over it: the known input of eq. (32)'s and the output chain's observers."""
    return w[W_F] + w[W_G] * w[W_U]


@njit(cache=True, forceinline=True)
def measured_state(pn, s, y, xm) -> None:
    """The canonical state the law works on, into ``xm``: measured, or estimated.

    State feedback: the canonical form of the measured physical ``y``.  Output feedback
    (the structure's ``OUTPUT_FB``): only ``x_1`` is taken from the measurement; ``xm[k]`` for ``k >= 1``
    is the output-chain observer's ``z_{k+1}``, the estimate of ``y^{(k)}``.  On the output
    chain the mismatched disturbances are part of the state (``y^{(k)} = psi_{k+1}`` of
    eq. 36), so the law needs no channel estimates there.  The Kalman estimator (``KALMAN``):
    every state is its filtered estimate ``s[S_KF:]`` (:func:`kf_update`; measured ones
    filtered too), held over the sample.
    """
    plant_canonical(y, pn, xm)
    if OUTPUT_FB:
        for k in range(1, N_X):
            xm[k] = s[S_OUT + k]
    if KALMAN:
        for k in range(N_X):
            xm[k] = s[S_KF + k]


@njit(cache=True, forceinline=True)
def kf_rate(pn, t, x, b, u, xm, dx, o) -> None:
    """The Kalman estimator's model (:mod:`dobtsmc.observers.kalman`): eq. (33) under the held ``u`` with each
    modelled ``d_i`` an integrated random walk.  The derivative of the estimate ``x[b:b + N_KF]`` at ``t`` into
    ``dx[o:]``; ``xm`` is scratch (the argument of the nominal ``f``, ``g``)."""
    for k in range(N_X):
        xm[k] = x[b + k]
    for k in range(N_X - 1):
        dx[o + k] = x[b + k + 1]  # x_i' = x_{i+1} + d_i (eq. 33)
    dx[o + N_X - 1] = plant_f(xm, t, pn) + plant_g(xm, t, pn) * u  # x_n' = f + g u + d_n (eq. 33)
    for c in range(N_KC):
        d = N_X + 2 * c
        dx[o + KF_CHAN[c]] += x[b + d]  # + d_i
        dx[o + d] = x[b + d + 1]  # d_i' = r_i
        dx[o + d + 1] = 0.0  # r_i' = white noise (the design's process noise), 0 in the prediction


@njit(cache=True, forceinline=True)
def kf_predict(pc, pn, s, t, xm, w) -> None:
    """``xhat_k|k-1`` into ``w[W_KFX:]``: the nominal model over ``[t - Ts, t)`` from ``xhat_k-1|k-1``
    (``s[S_KF:]``) under the ``u`` then applied (``s[S_KFU]``), one classical RK4 step."""
    h = pc[P_TS]
    t0 = t - h
    u = s[S_KFU]
    kf_rate(pn, t0, s, S_KF, u, xm, w, W_KFK)
    for st in range(3):  # stages 2-4 from stages 1-3
        a = h if st == 2 else 0.5 * h
        for j in range(N_KF):
            w[W_KFT + j] = s[S_KF + j] + a * w[W_KFK + st * N_KF + j]
        kf_rate(pn, t0 + a, w, W_KFT, u, xm, w, W_KFK + (st + 1) * N_KF)
    for j in range(N_KF):
        k1 = w[W_KFK + j]
        k2 = w[W_KFK + N_KF + j]
        k3 = w[W_KFK + 2 * N_KF + j]
        k4 = w[W_KFK + 3 * N_KF + j]
        w[W_KFX + j] = s[S_KF + j] + h / 6.0 * (k1 + 2.0 * k2 + 2.0 * k3 + k4)


@njit(cache=True, forceinline=True)
def kf_update(pc, pn, s, t, y, xm, w) -> None:
    """The Kalman estimator at a sample: predict (from the second sample on; into ``w[W_KFX:]``), then the
    measurement update ``xhat_k|k = xhat_k|k-1 + M (z_k - C xhat_k|k-1)`` with the constant gain ``M``
    (``P_KF_M``) and ``z_k`` the measured canonical states ``KF_MEAS`` of ``y``, into ``s[S_KF:]``."""
    if s[S_KFN] == 1.0:
        kf_predict(pc, pn, s, t, xm, w)
    else:  # the first sample: the prediction is the initial estimate (init)
        for j in range(N_KF):
            w[W_KFX + j] = s[S_KF + j]
    plant_canonical(y, pn, xm)
    for r in range(N_KM):
        w[W_KFI + r] = xm[KF_MEAS[r]] - w[W_KFX + KF_MEAS[r]]  # the innovation z - C xhat_k|k-1
    for i in range(N_KF):
        acc = w[W_KFX + i]
        for r in range(N_KM):
            acc += pc[P_KF_M + i * N_KM + r] * w[W_KFI + r]
        s[S_KF + i] = acc
    s[S_KFN] = 1.0


@njit(cache=True, forceinline=True)
def output_deriv(pc, s, xm, w, ds) -> None:
    """The output-chain observer (the family of eqs. 15, 34-35) fed ``y = x_1`` (output feedback only).

    Output feedback rewrites the plant on ``y = x_1``: ``y^{(n)} = f + g u + D`` with the
    lumped ``D`` (the matched ``d_n``, the derivatives of the mismatched ``d_i`` and what
    evaluating the nominal ``f``, ``g`` on the output chain leaves out).  ``f + g u`` enters
    its nth line, held over the sample as eq. (32)'s input is, so ``z_1..z_n -> y..y^{(n-1)}``,
    ``z_{n+1} -> D`` and ``z_{n+2} -> D'``.
    """
    chain_deriv(s, S_OUT, N_OUT, xm[0], N_X - 1, held_rate(w), pc, P_OUT_K, P_OUT_MU, ds, S_OUT)


@njit(cache=True, forceinline=True)
def channel_dob(pc) -> float:
    """1.0 if the channel DOBs run (eqs. 15, 34): DOBTSMC on state feedback (with output feedback the output
    chain's observer estimates instead); else 0.0."""
    if OUTPUT_FB:
        return 0.0
    return 1.0 if pc[P_MODE] == MODE_DOB else 0.0


@njit(cache=True, forceinline=True)
def channel_rates(pc) -> int:
    """How many states of each channel observer block ``s[S_OBS:S_OBS2]`` have a rate (:func:`observer_deriv`):
    all ``N_OBS`` for the channel DOBs, the first 2 for the ESO (eq. 39), none at rest (TSMC, Remark 4).  The
    others keep their initial value and are read by nothing."""
    if channel_dob(pc) == 1.0:
        return N_OBS
    return 2 if pc[P_MODE] == MODE_ESO else 0


@njit(cache=True, forceinline=True)
def observers_move(pc) -> float:
    """1.0 if an observer of the state has a rate (:func:`observers_deriv`): the channel block
    (:func:`channel_rates`), eq. (32)'s (:func:`matched_observer`) or the output chain; else 0.0 (TSMC on state
    feedback: every observer at rest, and the Kalman estimate held)."""
    if OUTPUT_FB:
        return 1.0
    if channel_rates(pc) > 0:
        return 1.0
    return matched_observer(pc)


@njit(cache=True, forceinline=True)
def matched_observer(pc) -> float:
    """1.0 if eq. (32)'s observer runs: it gives ``dhat_n`` (``COMP``) or the sign (``SIGN = observer``, state
    feedback); else 0.0, its block ``s[S_OBS2:S_OUT]`` at rest and read by nothing (always in the PID, whose
    parameters have neither: ``controllers/params.py``'s ``COMP`` and ``SIGN`` rows, no mode test on this path)."""
    if pc[P_COMP] == 1.0:
        return 1.0
    if OUTPUT_FB:
        return 0.0
    return 1.0 if pc[P_SIGN] == SIGN_OBSERVER else 0.0


@njit(cache=True, forceinline=True)
def observer_deriv(pc, s, xm, ds) -> None:
    """Derivative of the observer block ``s[S_OBS:S_INT]`` into ``ds`` (eqs. 15, 34-35, 39)."""
    for ch in range(NCH):
        i = CHAN[ch]
        b = S_OBS + ch * N_OBS
        if channel_dob(pc) == 1.0:
            dob_deriv(s, b, N_OBS, xm[i], xm[i + 1], pc, P_DOB_K, P_DOB_MU, ds)  # eqs. (15), (34)-(35)
        else:  # (both branches end writing the same slots, which keeps the optimiser's stores at fixed offsets)
            if pc[P_MODE] == MODE_ESO:
                eso_deriv(s, b, xm[i], xm[i + 1], pc[P_ESO_A1], pc[P_ESO_A2], pc[P_ESO_B], ds)  # eq. (39)
            else:
                ds[b] = 0.0  # TSMC: the observer at rest (Remark 4)
                ds[b + 1] = 0.0
            for j in range(2, N_OBS):
                ds[b + j] = 0.0  # (the ESO has two states)


@njit(cache=True, forceinline=True)
def matched_deriv(pc, s, xm, w, ds) -> None:
    """Eq. (32)'s observer on the matched channel ``x_n' = f + g u + d_n`` (or at rest).

    Fed the measured ``x_n`` and ``f + g u`` held over the sample (as ``u`` is), so
    ``z4 -> x_n``, ``z5 -> d_n``, ``z6 -> d_n'``.
    """
    if matched_observer(pc) == 1.0:
        dob_deriv(s, S_OBS2, N_OBS2, xm[N_X - 1], held_rate(w), pc, P_DOB2_K, P_DOB2_MU, ds)  # eq. (32)
    else:
        for j in range(N_OBS2):
            ds[S_OBS2 + j] = 0.0


@njit(cache=True, forceinline=True)
def observers_deriv(pc, s, xm, w, ds) -> None:
    """Derivative of every observer in the state: the channel DOBs or ESO, eq. (32)'s, the output chain's (and
    the Kalman estimate's, zero)."""
    observer_deriv(pc, s, xm, ds)
    matched_deriv(pc, s, xm, w, ds)
    if OUTPUT_FB:
        output_deriv(pc, s, xm, w, ds)
    if KALMAN:  # the estimator is a discrete filter: its estimate is held over the sample
        for j in range(N_KF):
            ds[S_KF + j] = 0.0


@njit(cache=True, forceinline=True)
def integral_rate(pc, s, xm, w) -> float:
    """``q`` at the state ``s`` and measurement ``xm``: the rate of Remark 3's ``int q dt`` (eq. 31)."""
    if pc[P_MODE] == MODE_PID:  # no surface: Remark 3's integral at rest
        return 0.0
    estimates(pc, s, xm, w)
    return surface_q(pc, xm, w)


@njit(cache=True, forceinline=True)
def deriv(pc, s, xm, w, ds) -> None:
    """Derivative of the continuous states ``s[0:S_NC]`` into ``ds`` (observers, Remark-3 integral)."""
    observers_deriv(pc, s, xm, w, ds)
    ds[S_INT] = integral_rate(pc, s, xm, w)  # d/dt int q dt  (eq. 31)


@njit(cache=True, forceinline=True)
def output(pc, pn, s, t, y, xm, w) -> float:
    """Control at a sample from the measured physical ``y``: ``u = g^-1(-f - q + u_n)``.

    Eqs. (4)-(5), (20)-(21), (50)-(51); with ``COMP`` eq. (32)'s ``z5 = dhat_n`` is also
    subtracted (Remark 3's "reducing the switching gain"); :func:`~dobtsmc.controllers.actuation.clamp_input`
    clamps the output to the actuator's range and slew.  With output feedback ``chi`` of eq. (36) and the
    matched ``d_n`` are both in the output chain's lumped ``D``: its estimate ``z_{n+1}``
    is subtracted instead.  Leaves the canonical state the law used in ``xm``, the
    estimates, ``q``, ``f``, ``g`` and the applied ``u`` in ``w``.
    """
    if KALMAN:  # the estimate of every state at the sample, from the measured ones
        kf_update(pc, pn, s, t, y, xm, w)
    measured_state(pn, s, y, xm)
    if PREFILTER:  # a steps reference: r..r^(n) is the prefilter's state at the sample
        for j in range(N_X + 1):
            w[W_REF + j] = s[S_PRE + j]
    if pc[P_MODE] == MODE_PID:
        return pid_output(pc, pn, s, t, xm, w)
    estimates(pc, s, xm, w)
    q = surface_q(pc, xm, w)
    w[W_Q] = q
    w[W_F] = plant_f(xm, t, pn)
    w[W_G] = plant_g(xm, t, pn)
    ueq = -w[W_F] - q + w[W_REF + N_X]  # + r^(n): e_n' = f + g u + d_n - r^(n)
    if pc[P_COMP] == 1.0:
        ueq -= s[S_OBS2 + 1]  # - dhat_n (eq. 32, z5)
    if OUTPUT_FB and pc[P_MODE] == MODE_DOB:
        ueq -= s[S_OUT + N_X]  # - Dhat: the output chain's lumped disturbance (z_{n+1})
    u = clamp_input(pc, P_ULIM, s, S_ULAST, w, W_UON, (ueq + s[S_UN]) / w[W_G], U_LIMITS)
    w[W_U] = u
    if KALMAN:
        s[S_KFU] = u  # the estimator's predictor runs under the u applied
    return u


@njit(cache=True, forceinline=True)
def pid_output(pc, pn, s, t, xm, w) -> float:
    """The PID's control (docs/pid.md): ``u = -(K_p e_1 + I + D) + u_ff``, ``I`` of ``actuation.pid_memory``,
    ``D_k = a D_(k-1) + b (e_k - e_(k-1))``, ``u_ff`` the nominal model's; ``q`` is 0, ``f``, ``g`` go to ``w``."""
    e = xm[0] - w[W_REF]
    d = pc[P_PID + 2] * s[S_PID + 1] + pc[P_PID + 3] * (e - s[S_PID + 2])
    w[W_PIDE] = e
    w[W_PIDD] = d
    w[W_Q] = 0.0
    w[W_F] = plant_f(xm, t, pn)
    w[W_G] = plant_g(xm, t, pn)
    u = -(pc[P_PID] * e + s[S_PID] + d)
    if pc[P_PID_FF] == 1.0:  # the nominal model at the reference: xm holds r, r', .. for the call
        for j in range(N_X):
            w[W_XR + j] = xm[j]
            xm[j] = w[W_REF + j]
        u += (w[W_REF + N_X] - plant_f(xm, t, pn)) / plant_g(xm, t, pn)
        for j in range(N_X):
            xm[j] = w[W_XR + j]
    u = clamp_input(pc, P_ULIM, s, S_ULAST, w, W_UON, u, U_LIMITS)
    w[W_U] = u
    if KALMAN:
        s[S_KFU] = u
    return u


@njit(cache=True, forceinline=True)
def sign_estimate(pc, s, xm, w, sigma_exact) -> float:
    """``sgn(sigma)`` from the configured source; stores the sigma estimate behind it in ``s``.

    Exact: the true sigma.  Remark 3 (eqs. 30-31): ``h = x_n + int q dt`` and
    ``sgn(h(t_k) - h(t_k - LAG Ts))`` from a ring buffer of the last ``LAG`` values of h
    (``tau = LAG Ts``; the paper's choice is ``LAG = 1``).  Observer (eq. 32):
    ``xhat_n' = z4' = v4 + f + g u``, sigma = ``xhat_n' + q``; with output feedback the
    output chain's ``z_n'`` instead.
    """
    sign = pc[P_SIGN]
    if sign == SIGN_EXACT:
        est = sigma_exact
    elif sign == SIGN_REMARK3:
        h = xm[N_X - 1] - w[W_REF + N_X - 1] + s[S_INT]  # h = e_n + int q dt  (eq. 31)
        k = int(s[S_HIDX])
        est = (h - s[S_HBUF + k]) / (pc[P_LAG] * pc[P_TS])  # eq. (30), tau = LAG Ts
        s[S_HBUF + k] = h
        k += 1
        if k >= int(pc[P_LAG]):
            k = 0
        s[S_HIDX] = k
    elif OUTPUT_FB:  # the output chain's estimate of y^(n): z_n' = v_n + f + g u
        chain_deriv(s, S_OUT, N_OUT, xm[0], N_X - 1, held_rate(w), pc, P_OUT_K, P_OUT_MU, w, W_DZ)
        est = w[W_DZ + N_X - 1] - w[W_REF + N_X] + w[W_Q]  # e_n' = y^(n) - r^(n)
    else:
        v4 = dob_v1(s, S_OBS2, N_OBS2, xm[N_X - 1], pc, P_DOB2_K, P_DOB2_MU)  # eq. (32)
        est = v4 + w[W_F] + w[W_G] * w[W_U] - w[W_REF + N_X] + w[W_Q]  # (this order: the bits of earlier results)
    s[S_SIGEST] = est
    return sgn(est)


@njit(cache=True, forceinline=True)
def switch(pc, s, xm, w, sigma_exact) -> float:
    """Switching term at a sample, then the exact filter update (eqs. 6-7, 22-23, 30-32).

    ``sigma_exact`` is used only with ``SIGN = exact``.  Updates ``s`` in place:
    ``u_n(k+1) = e^{-T Ts} u_n(k) + (1 - e^{-T Ts})/T v(k)``, except that at the
    actuator limit the filter holds where ``v`` would push further into it (no wind-up).
    Returns ``v``.
    """
    v = 0.0
    if pc[P_MODE] == MODE_PID:
        pid_memory(pc, P_PID, s, S_PID, w, W_UON, W_U, W_PIDE, W_PIDD)
    else:
        sg = sign_estimate(pc, s, xm, w, sigma_exact)
        v = -pc[P_GAIN] * sg  # eq. (7) / (23)
        drive = v * w[W_G]  # the direction v moves u in
        if not (w[W_UON] == 1.0 and ((w[W_U] >= w[W_UHI] and drive > 0.0) or (w[W_U] <= w[W_ULO] and drive < 0.0))):
            s[S_UN] = pc[P_FA] * s[S_UN] + pc[P_FB] * v  # eq. (6) / (22), exact ZOH discretisation
        s[S_V] = v
        s[S_SGN] = sg
    if U_LIMITS:  # the slew limit's last u (the one applied); without a limit nothing reads it
        s[S_ULAST] = w[W_U]
        s[S_USTART] = 1.0
    if PREFILTER:
        prefilter_update(pc, s, w)
    return v


@njit(cache=True, forceinline=True)
def prefilter_update(pc, s, w) -> None:
    """The command prefilter over one sample: ``z <- Ad z + Bd c`` with ``c = w[W_CMD]`` held (exact ZOH of
    ``w^(n+1) / (s + w)^(n+1)``, :mod:`dobtsmc.controllers.prefilter`); ``w[W_REF:]`` holds the old ``z``."""
    for i in range(N_X + 1):
        acc = pc[P_PRE_BD + i] * w[W_CMD]
        for j in range(N_X + 1):
            acc += pc[P_PRE_AD + i * (N_X + 1) + j] * w[W_REF + j]
        s[S_PRE + i] = acc


@njit(cache=True, forceinline=True)
def advance(pc, s, xm, w, ds) -> None:
    """Discrete-block update of the observer and integral states over one sample.

    Forward Euler in ``OBS_SUB`` substeps of ``Ts / OBS_SUB`` over the held measurement.
    """
    h = pc[P_OBS_H]
    for _ in range(int(pc[P_OBS_SUB])):
        deriv(pc, s, xm, w, ds)
        for j in range(S_NC):
            s[j] += h * ds[j]


@njit(cache=True, forceinline=True)
def step(pc, pn, s, t, y, accel, xm, w, ds) -> float:
    """One sample of the controller as a discrete block (the deployed form): ``y(t_k) -> u_k``.

    Output, switching term and filter, then the observer update (:func:`advance`), so
    ``s`` moves to ``t_{k+1}``.  ``accel`` is the measured ``x_n'``, used only with
    ``SIGN = exact`` (``sigma = accel + q``).  The engine with ``sim.observer =
    "discrete"`` runs the same three calls.  Returns ``u``.
    """
    u = output(pc, pn, s, t, y, xm, w)
    switch(pc, s, xm, w, accel - w[W_REF + N_X] + w[W_Q])
    advance(pc, s, xm, w, ds)
    return u


@njit(cache=True, forceinline=True)
def init(pc, pn, s, y0, xm, w) -> None:
    """State at the first measurement ``y0``: observers from Remark 4 (or ``Z0``), filter at rest.

    Remark 4: ``z_1(t0) = x_i(t0)``, the other observer states 0 (the ESO likewise).  ``w``
    carries the reference at ``t0`` (``w[W_REF:]``, zeros for none): Remark 3's ``h`` is in error
    coordinates.
    """
    for j in range(S_HBUF + int(pc[P_LAG])):
        s[j] = 0.0
    if KALMAN:  # the initial estimate: the measured states as measured, the others and every d_i 0
        plant_canonical(y0, pn, xm)
        for r in range(N_KM):
            s[S_KF + KF_MEAS[r]] = xm[KF_MEAS[r]]
    measured_state(pn, s, y0, xm)
    for ch in range(NCH):
        b = S_OBS + ch * N_OBS
        if pc[P_Z0_SET] == 1.0:
            for j in range(N_OBS):
                s[b + j] = pc[P_Z0 + ch * N_OBS + j]
        elif pc[P_MODE] != MODE_NONE:
            s[b] = xm[CHAN[ch]]
    s[S_OBS2] = xm[N_X - 1]  # eq. (32)'s observer from Remark 4 as well: z4(t0) = x_n(t0)
    if OUTPUT_FB:
        s[S_OUT] = xm[0]  # the output chain's likewise: z_1(t0) = y(t0), the rest 0
    s[S_PID + 2] = xm[0] - w[W_REF]  # the PID's last error: the first sample's, so no derivative kick
    for j in range(int(pc[P_LAG])):
        s[S_HBUF + j] = xm[N_X - 1] - w[W_REF + N_X - 1] + s[S_INT]  # h before t0: as at t0 (the first sign is 0)


# every public name, the layout's constants included (each compiled engine star-imports its kernel, built per build)
__all__ = [name for name in list(globals()) if not name.startswith("_")]
