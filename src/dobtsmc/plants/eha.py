"""Electro-hydrostatic actuator (EHA) plant of the paper, Section 4.2.

Equations (42)-(47) and Table 4 of "Disturbance observer-based terminal
sliding mode control" (Section 4.2, application to an EHA system).

Layout conventions
------------------
* Physical state ``xp = [x, xdot, P1, P2]`` (m, m/s, Pa, Pa).
* Canonical (controller) state of eq. (46): ``xc = [x1, x2, x3]`` with
  ``x1 = x``, ``x2 = xdot``, ``x3 = (P1*A1 - P2*A2)/m``.
* Disturbance values ``w = [delta2, delta31, delta32]``, already evaluated
  by the caller (N, and the pressure-equation units of eq. (44)).
* Parameter arrays follow ``PARAM_NAMES`` (fixed order).

All numerical kernels are ``@njit(cache=True)`` functions over explicit
float64 arrays and do not allocate; outputs are written into ``out``.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

__all__ = [
    "PARAM_NAMES",
    "I_M",
    "I_A1",
    "I_A2",
    "I_V10",
    "I_V20",
    "I_BETA",
    "I_KDR",
    "I_D1",
    "I_CLI",
    "I_B1",
    "I_B2",
    "I_G2",
    "I_G3",
    "NOMINAL",
    "VARIANCE",
    "P_MAX",
    "P_MIN",
    "STROKE",
    "sm",
    "th",
    "friction",
    "rhs",
    "canonical",
    "canonical_dot",
    "f_nom",
    "g_nom",
    "d1_eq47",
    "d2_eq47",
    "project",
    "params_from_dict",
    "params_array",
    "PERTURB_MODES",
    "PARAM_UNITS",
    "perturbed",
]

# ---------------------------------------------------------------------------
# Parameters (Table 4)
# ---------------------------------------------------------------------------

PARAM_NAMES = (
    "m",
    "A1",
    "A2",
    "V10",
    "V20",
    "beta_e",
    "Kdr",
    "D1",
    "CLi",
    "b1",
    "b2",
    "gamma2",
    "gamma3",
)

# Indices into a parameter array (module-level ints are compile-time
# constants for numba).
I_M = 0
I_A1 = 1
I_A2 = 2
I_V10 = 3
I_V20 = 4
I_BETA = 5
I_KDR = 6
I_D1 = 7
I_CLI = 8
I_B1 = 9
I_B2 = 10
I_G2 = 11
I_G3 = 12

# Table 4, "Nominal" column.  D1 := eta_V * D (Table 4 lists the product).
NOMINAL = np.array(
    [
        9.32,  # m       [kg]
        1.9635e-3,  # A1      [m^2]
        1.2566e-3,  # A2      [m^2]
        4.375e-4,  # V10     [m^3]
        2.88e-4,  # V20     [m^3]
        5.34e8,  # beta_e  [Pa]
        10.0 * math.pi,  # Kdr     [rad/(s V)]
        5.83e-7,  # D1 = eta_V*D [m^3/rad]
        1.51e-15,  # CLi     [m^3/(s Pa)]
        258.0,  # b1      [N s/m]
        532.0,  # b2      [N]
        10.0,  # gamma2  [-]
        15.0,  # gamma3  [-]
    ],
    dtype=np.float64,
)

# Table 4, "(+ Variance)" column; 0 where Table 4 lists none
# (beta_e, Kdr, CLi, b1, b2, gamma2).
VARIANCE = np.array(
    [
        0.46,  # m
        0.0982e-3,  # A1
        0.0628e-3,  # A2
        0.219e-4,  # V10
        0.144e-4,  # V20
        0.0,  # beta_e
        0.0,  # Kdr
        0.29e-7,  # D1
        0.0,  # CLi
        0.0,  # b1
        0.0,  # b2
        0.0,  # gamma2
        0.75,  # gamma3
    ],
    dtype=np.float64,
)

NOMINAL.setflags(write=False)
VARIANCE.setflags(write=False)

# Section 4.2: relief-valve threshold 150 bar, P1, P2 in [0, 150e5] Pa;
# stroke 0.3 m, working range x1 in [-0.15, 0.15] m.
P_MAX = 150e5
P_MIN = 0.0
STROKE = 0.15


# ---------------------------------------------------------------------------
# Smooth switching functions (eqs. 43 and 45), overflow-safe
# ---------------------------------------------------------------------------


@njit(cache=True, forceinline=True)
def sm(s, gamma3) -> float:
    """Check-valve switching function of eq. (45): 1/(1 + exp(-gamma3*s)).

    Evaluated in the form that never exponentiates a positive argument, so
    it cannot overflow for large |s|.
    """
    z = gamma3 * s
    if z >= 0.0:
        return 1.0 / (1.0 + math.exp(-z))  # eq. (45), exp(-z) <= 1
    e = math.exp(z)  # z < 0 -> e in (0, 1)
    return e / (1.0 + e)  # eq. (45), same value rewritten


@njit(cache=True, forceinline=True)
def th(v, gamma2) -> float:
    """The paper's "tanh" of eq. (43): (1 - exp(-gamma2 v))/(1 + exp(-gamma2 v)).

    Note: as literally defined in eq. (43) this equals tanh(gamma2*v/2), not
    tanh(v); we implement the paper's definition.  Overflow-safe: only
    exp(-|gamma2 v|) is ever evaluated.
    """
    z = gamma2 * v
    if z >= 0.0:
        e = math.exp(-z)
        return (1.0 - e) / (1.0 + e)  # eq. (43)
    e = math.exp(z)
    return (e - 1.0) / (e + 1.0)  # eq. (43), numerator/denominator * exp(z)


@njit(cache=True, forceinline=True)
def friction(xdot, p) -> float:
    """Lumped friction force of eq. (43): fFr = -b1 xdot - b2 th(xdot)."""
    return -p[I_B1] * xdot - p[I_B2] * th(xdot, p[I_G2])  # eq. (43)


# ---------------------------------------------------------------------------
# Plant right-hand side (eqs. 42-45)
# ---------------------------------------------------------------------------


@njit(cache=True, forceinline=True)
def rhs(t, xp, u, p, w, out) -> None:
    """Physical EHA dynamics, eqs. (42)-(45).

    xp = [x, xdot, P1, P2]; p = true plant parameters (PARAM_NAMES layout);
    w = [delta2, delta31, delta32]; derivative written into out (len 4).
    """
    x = xp[0]
    xd = xp[1]
    P1 = xp[2]
    P2 = xp[3]
    m = p[I_M]
    A1 = p[I_A1]
    A2 = p[I_A2]
    beta = p[I_BETA]
    dk = p[I_D1] * p[I_KDR]  # eta_V * D * Kdr
    cli = p[I_CLI]

    fFr = friction(xd, p)  # eq. (43)
    V1t = p[I_V10] + A1 * x  # Table 3: V1t = V10 + A1 x
    V2t = p[I_V20] - A2 * x  # Table 3: V2t = V20 - A2 x
    Qcv1 = -xd * (A1 - A2) * sm(-xd, p[I_G3])  # eq. (45)
    Qcv2 = xd * (A1 - A2) * sm(xd, p[I_G3])  # eq. (45)
    leak = cli * (P1 - P2)

    acc = (P1 * A1 - P2 * A2 + fFr + w[0]) / m  # eq. (42)
    # End stops (+-STROKE, Sec. 4.2): resting against a stop and pushed into it, the stop's
    # reaction cancels the force, so the piston stays put within the step (project() clamps).
    if (x >= STROKE and xd >= 0.0 and acc > 0.0) or (x <= -STROKE and xd <= 0.0 and acc < 0.0):
        acc = 0.0
    out[0] = xd
    out[1] = acc
    out[2] = (beta * (dk * u - A1 * xd - leak - Qcv1) + w[1]) / V1t  # eq. (44)
    out[3] = (beta * (-dk * u + A2 * xd + leak + Qcv2) + w[2]) / V2t  # eq. (44)


# ---------------------------------------------------------------------------
# Canonical form (eqs. 46-47)
# ---------------------------------------------------------------------------


@njit(cache=True, forceinline=True)
def canonical(xp, pn, out) -> None:
    """Canonical state of eq. (46): [x, xdot, (P1 A1 - P2 A2)/m], nominal pn."""
    out[0] = xp[0]  # eq. (46): x1 = x
    out[1] = xp[1]  # eq. (46): x2 = xdot
    out[2] = (xp[2] * pn[I_A1] - xp[3] * pn[I_A2]) / pn[I_M]  # eq. (46): x3


@njit(cache=True, forceinline=True)
def canonical_dot(xp, dxp, pn, out) -> None:
    """Time derivative of the canonical map (eq. 46) for physical derivative dxp."""
    out[0] = dxp[0]
    out[1] = dxp[1]
    out[2] = (dxp[2] * pn[I_A1] - dxp[3] * pn[I_A2]) / pn[I_M]  # d/dt of eq. (46) x3


@njit(cache=True, forceinline=True)
def f_nom(xc, t, pn) -> float:
    """f of eq. (47) at canonical state xc with parameter array pn."""
    x1 = xc[0]
    x2 = xc[1]
    A1 = pn[I_A1]
    A2 = pn[I_A2]
    V1t = pn[I_V10] + A1 * x1  # Table 3
    V2t = pn[I_V20] - A2 * x1  # Table 3
    g3 = pn[I_G3]
    bracket = (A1 / V1t) * (-A1 + (A1 - A2) * sm(-x2, g3)) - (A2 / V2t) * (A2 + (A1 - A2) * sm(x2, g3))  # eq. (47)
    return pn[I_BETA] / pn[I_M] * bracket * x2  # eq. (47)


@njit(cache=True, forceinline=True)
def g_nom(xc, t, pn) -> float:
    """g of eq. (47) at canonical state xc with parameter array pn."""
    x1 = xc[0]
    A1 = pn[I_A1]
    A2 = pn[I_A2]
    V1t = pn[I_V10] + A1 * x1  # Table 3
    V2t = pn[I_V20] - A2 * x1  # Table 3
    return pn[I_BETA] * pn[I_D1] * pn[I_KDR] / pn[I_M] * (A1 / V1t + A2 / V2t)  # eq. (47)


@njit(cache=True)
def d1_eq47(xp, p, w) -> float:
    """Mismatched disturbance d1 = (fFr + delta2)/m of eq. (47)."""
    return (friction(xp[1], p) + w[0]) / p[I_M]  # eq. (47)


@njit(cache=True)
def d2_eq47(xp, p, w) -> float:
    """Matched disturbance d2 of eq. (47): leakage and delta31/delta32 terms."""
    x = xp[0]
    m = p[I_M]
    A1 = p[I_A1]
    A2 = p[I_A2]
    V1t = p[I_V10] + A1 * x  # Table 3
    V2t = p[I_V20] - A2 * x  # Table 3
    leak = -p[I_BETA] / m * p[I_CLI] * (xp[2] - xp[3]) * (A1 / V1t + A2 / V2t)
    return leak + A1 * w[1] / (m * V1t) - A2 * w[2] / (m * V2t)  # eq. (47)


# ---------------------------------------------------------------------------
# Physical limits (Section 4.2 text)
# ---------------------------------------------------------------------------


@njit(cache=True, forceinline=True)
def project(xp, p) -> None:
    """Apply physical limits in place after an integration step.

    Relief valve: P1, P2 clamped into [P_MIN, P_MAX] (150 bar, Section 4.2).
    End stops: x clamped into [-STROKE, STROKE]; velocity into the stop is
    zeroed (inelastic stop).  ``p`` is accepted for interface uniformity.
    """
    for i in range(2, 4):
        if xp[i] > P_MAX:
            xp[i] = P_MAX
        elif xp[i] < P_MIN:
            xp[i] = P_MIN
    if xp[0] > STROKE:
        xp[0] = STROKE
        if xp[1] > 0.0:
            xp[1] = 0.0
    elif xp[0] < -STROKE:
        xp[0] = -STROKE
        if xp[1] < 0.0:
            xp[1] = 0.0


# ---------------------------------------------------------------------------
# Plain-Python helpers
# ---------------------------------------------------------------------------


def params_from_dict(d: dict) -> np.ndarray:
    """Parameter array from a {name: value} dict, starting from NOMINAL.

    Unknown names and non-positive values raise ValueError.
    """
    for key, val in d.items():
        if key not in PARAM_NAMES:
            raise ValueError(f"unknown EHA parameter {key!r}; allowed names: {', '.join(PARAM_NAMES)}")
        if not float(val) > 0.0:  # also rejects NaN
            raise ValueError(f"EHA parameter {key!r} = {val!r} is invalid: it must be > 0")
    return params_array(d)


def params_array(d: dict) -> np.ndarray:
    """NOMINAL with the values of ``d`` ({name: value}, already checked: known names, > 0)."""
    p = np.array(NOMINAL, dtype=np.float64)
    for key, val in d.items():
        p[PARAM_NAMES.index(key)] = float(val)
    return p


PERTURB_MODES = ("nominal", "listed", "signs", "random")

# Units of PARAM_NAMES (Table 4), for the declared parameters of the EHA's PlantModel
PARAM_UNITS = ("kg", "m^2", "m^2", "m^3", "m^3", "Pa", "rad/(s V)", "m^3/rad", "m^3/(s Pa)", "N s/m", "N", "1", "1")


def perturbed(mode, signs=None, rng=None, nominal=None) -> np.ndarray:
    """Plant parameters off nominal by Table 4's variance (:func:`dobtsmc.plants.base.perturb`).

    ``nominal`` (default NOMINAL) is the parameter array the variance is added to.
    mode:
      "nominal" -> NOMINAL (copy)
      "listed"  -> NOMINAL + VARIANCE (all "+", as printed in Table 4)
      "signs"   -> NOMINAL + signs * VARIANCE, signs in {-1, 0, +1} per parameter
      "random"  -> NOMINAL + VARIANCE * rng.uniform(-1, 1, size) (numpy Generator)
    """
    from .base import perturb

    n = len(PARAM_NAMES)
    base = NOMINAL if nominal is None else np.asarray(nominal, dtype=np.float64)
    if mode == "signs":
        if signs is None:
            raise ValueError('mode "signs" requires a signs array')
        s = np.asarray(signs, dtype=np.float64)
        if s.shape != (n,):
            raise ValueError(f"signs must have length {n} (one per parameter {PARAM_NAMES}), got shape {s.shape}")
        if not np.all(np.isin(s, (-1.0, 0.0, 1.0))):
            raise ValueError(f"signs entries must be -1, 0 or +1, got {s.tolist()}")
    if mode == "random" and rng is None:
        raise ValueError('mode "random" requires a numpy Generator rng')
    if mode not in PERTURB_MODES:
        raise ValueError(f"unknown perturbation mode {mode!r}; allowed: {', '.join(PERTURB_MODES)}")
    return perturb(mode, base, VARIANCE, signs=signs, rng=rng)
