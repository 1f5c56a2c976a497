"""The PID baseline's default gains: a standard loop-shaping rule on the nominal model and the sampling.

Not in the paper: the baseline an engineer in the field compares with.  The law (in
:mod:`dobtsmc.controllers.core`) acts on the chain form's output, ``e_1 = x_1 - r``:

    u = -(K_p e_1 + K_i int e_1 dt + D) + u_ff,    D(s) = K_d s / (1 + s T_f) e_1,   T_f = K_d / (N K_p)

with the integral stopped while ``u`` sits at an input limit and would be pushed further (conditional
integration), the derivative's first-order filter discretised by the backward difference, and with
``controller.feedforward`` ``u_ff = (r^(n) - f(r, r', ..)) / g(r, r', ..)`` of the nominal model (else 0).

The default gains (``controller.kp = ki = kd = "auto"``) come from the rule below, on the nominal chain
linearised at the origin of the canonical state (as the Kalman design is, :mod:`dobtsmc.sensors`):
``x^(n) = a . (x_1, .., x_n) + b u``, ``P(s) = b / (s^n - a_n s^(n-1) - .. - a_1)``, times the sampling's
lag ``e^(-s Ts (1/2 + delay))`` (the zero-order hold's half sample and ``sim.delay``):

* the crossover ``w_c`` is a tenth of the sampling rate, ``2 pi / (10 Ts)`` (``controller.pid_crossover``
  overrides it), the phase margin 60 degrees (``controller.pid_margin``);
* the PID is written in its series form ``C(s) = K (1 + s T_z)^2 / (s (1 + s T_f))``: a double zero (the
  PID's two zeros together) and the derivative filter's pole at the Nyquist rate, ``T_f = Ts / pi`` (five
  times the default crossover);
* ``T_z`` gives ``arg C(j w_c) P(j w_c) = -180 deg + margin`` (``arg C = -90 + 2 atan(w_c T_z) - atan(w_c
  T_f)``, solved in closed form), ``K`` gives ``|C(j w_c) P(j w_c)| = 1``;
* in the parallel form the kernel runs: ``K_i = K``, ``K_p = K (2 T_z - T_f)``, ``K_d = K (T_z - T_f)^2``.

Gains given by hand (``controller.kp``, ``ki``, ``kd`` numbers) use ``T_f = K_d / (N K_p)`` with ``N`` =
``controller.pid_filter``.  A phase the PID cannot supply at ``w_c`` (more than its lead, or a plant with its own lead) is refused
with one line naming ``controller.pid_crossover``.  For a plant with a fast inner state (a current loop
under a voltage loop, a motor's current under its speed) a cascade of two such loops is the usual field
design; it is not built here (docs/pid.md says how to compare with one).
"""

from __future__ import annotations

import cmath
import math

import numpy as np

from ..errors import ConfigError

CROSSOVER_FRACTION = 0.1  # w_c = this x the sampling rate 2 pi / Ts
MARGIN_DEG = 60.0


def plant_response(a, b: float, w: float, Ts: float, delay: int = 0) -> complex:
    """``P(j w)`` of the chain ``x^(n) = a . x + b u`` with the sampling's lag ``e^(-j w Ts (1/2 + delay))``."""
    s = 1j * w
    n = len(a)
    den = s**n - sum(float(a[k]) * s**k for k in range(n))
    return b / den * cmath.exp(-s * Ts * (0.5 + delay))


def pid_response(kp: float, ki: float, kd: float, tf: float, w: float) -> complex:
    """``C(j w) = K_p + K_i / (j w) + K_d j w / (1 + j w T_f)``."""
    s = 1j * w
    return kp + ki / s + kd * s / (1.0 + s * tf)


def design(a, b: float, Ts: float, *, delay: int = 0, crossover: float = 0.0, margin: float = MARGIN_DEG) -> tuple:
    """``(K_p, K_i, K_d, T_f)`` by the rule of the module for the nominal chain ``(a, b)`` sampled at ``Ts``."""
    wc = crossover if crossover > 0 else CROSSOVER_FRACTION * 2.0 * math.pi / Ts
    tf = Ts / math.pi  # the derivative filter's pole at the Nyquist rate
    P = plant_response(a, abs(b), wc, Ts, delay)  # (a negative b: the same design, the gains' sign turned)
    if not (abs(P) > 0 and math.isfinite(abs(P))):
        raise ConfigError("controller.pid_crossover", crossover, "gives no finite plant response there")
    want = -math.pi + math.radians(margin) - cmath.phase(P)  # the phase the PID must give at w_c
    want = (want + math.pi) % (2.0 * math.pi) - math.pi
    zeros = want + math.pi / 2 + math.atan(wc * tf)  # what the double zero must give: 2 atan(w_c T_z)
    if not 0.0 < zeros < math.pi:
        most = 90.0 - math.degrees(math.atan(wc * tf))
        raise ConfigError(
            "controller.pid_crossover",
            crossover,
            f"needs {math.degrees(want):.1f} deg of PID phase at {wc:.6g} rad/s for a {margin:g} deg margin; the "
            f"PID's series form gives -90 to {most:.1f} there: choose another crossover or give controller.kp, "
            "ki and kd",
        )
    tz = math.tan(zeros / 2.0) / wc
    k = 1.0 / abs(pid_response(2 * tz - tf, 1.0, (tz - tf) ** 2, tf, wc) * P)
    sign = -1.0 if b < 0 else 1.0
    return sign * k * (2 * tz - tf), sign * k, sign * k * (tz - tf) ** 2, tf


def nominal_chain(model, n: int, pn) -> tuple:
    """``(a, b)``: the nominal ``f`` linearised at the origin of the canonical state and ``g`` there
    (``model``: the kernel module with the plant's ``plant_f``, ``plant_g``)."""
    from ..sensors import jacobian

    zero = np.zeros(n)
    a = jacobian(model.plant_f, zero, 1, pn, t=0.0)[0]
    return tuple(float(x) for x in a), float(model.plant_g(zero, 0.0, pn))


def check_gain(key: str, x: object, n: int) -> "float | str":
    """``controller.kp`` / ``ki`` / ``kd``: ``"auto"`` (the rule of the module) or a finite number >= 0."""
    if x == "auto":
        return "auto"
    if isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) or x < 0:
        raise ConfigError(key, x, "must be 'auto' (the default design rule, docs/pid.md) or a number >= 0")
    return float(x)


def hand_filter(kp: float, kd: float, N: float) -> float:
    """``T_f = K_d / (N K_p)`` of gains given by hand (0 without a proportional gain)."""
    return kd / (N * abs(kp)) if kp != 0 and kd != 0 else 0.0


def filter_coefficients(kd: float, tf: float, Ts: float) -> tuple:
    """``(a, b)`` of the derivative's backward difference ``D_k = a D_(k-1) + b (e_k - e_(k-1))`` of
    ``K_d s / (1 + s T_f)``: ``a = T_f / (T_f + Ts)``, ``b = K_d / (T_f + Ts)``."""
    return tf / (tf + Ts), kd / (tf + Ts)
