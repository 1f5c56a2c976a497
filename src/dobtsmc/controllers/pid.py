"""The PID baseline's default gains: a standard loop-shaping rule on the nominal model and the sampling.

Not in the paper: the baseline an engineer in the field compares with.  The law (in
:mod:`dobtsmc.controllers.core`) acts on the chain form's output, ``e_1 = x_1 - r``:

    u = -(K_p e_1 + K_i int e_1 dt + D) + u_ff,    D(s) = K_d s / (1 + s T_f) e_1,   T_f = K_d / (N K_p)

with the integral stopped while ``u`` sits at an input limit and would be pushed further (conditional
integration), the derivative's first-order filter discretised by the backward difference, and with
``controller.feedforward`` ``u_ff = (r^(n) - f(r, r', ..)) / g(r, r', ..)`` of the nominal model (else 0).

The default gains (``controller.kp = ki = kd = "auto"``) come from the rule below, on the nominal chain
linearised at the origin of the canonical state (as the Kalman design is, :mod:`dobtsmc.sensors`):
``x^(n) = a . (x_1, .., x_n) + b u``, ``P(s) = b / (s^n - a_n s^(n-1) - .. - a_1)``, sampled as deployed:
the zero-order hold's exact discretisation ``P_d(z)`` times ``z^-delay`` (``sim.delay``), in loop with the
kernel's own recursions ``C_d(z) = K_p + K_i Ts / (z - 1) + b_D (z - 1) / (z - a_D)`` (the margin holds for
the sampled loop that runs, not for a continuous approximation of it):

* the crossover ``w_c`` is a tenth of the sampling rate, ``2 pi / (10 Ts)``, the phase margin 60 degrees
  (``controller.pid_margin``).  Where the sampled loop cannot have that margin there (a chain near a double
  integrator loses 18 degrees to the hold and about as much to the derivative's filter at a tenth of the
  sampling rate: a PID of this form reaches about 45 degrees), the crossover is lowered by factors of 1.25
  until it can (the numerical example: 0.033 of the sampling rate); ``controller.pid_crossover`` (rad/s)
  sets it instead, and is refused where the margin cannot be had;
* the PID is written in its series form ``C(s) = K (1 + s T_z)^2 / (s (1 + s T_f))``: a double zero (the
  PID's two zeros together) and the derivative filter's pole at the Nyquist rate, ``T_f = Ts / pi`` (five
  times the default crossover);
* ``T_z`` gives ``arg C_d P_d = -180 deg + margin`` at ``z = e^(j w_c Ts)`` (the phase does not depend on
  ``K``: a scan of ``T_z`` in ``[T_f, 10 / w_c]``, then bisection: the double zero no lower than a decade
  below the crossover, so the integral acts), ``K`` gives ``|C_d P_d| = 1`` there;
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

__all__ = [
    "CROSSOVER_FRACTION",
    "MARGIN_DEG",
    "ZERO_SPAN",
    "plant_response",
    "pid_response",
    "loop_response",
    "design",
    "nominal_chain",
    "check_gain",
    "hand_filter",
    "filter_coefficients",
]

CROSSOVER_FRACTION = 0.1  # w_c = this x the sampling rate 2 pi / Ts
MARGIN_DEG = 60.0
ZERO_SPAN = 10.0  # the PID's double zero at w_c / 10 or above (T_z <= 10 / w_c)


def plant_response(a, b: float, w: float, Ts: float, delay: int = 0) -> complex:
    """``P_d(e^(j w Ts)) e^(-j w Ts delay)``: the chain ``x^(n) = a . x + b u`` from ``u`` to ``x_1`` through the
    zero-order hold (exact: :func:`dobtsmc.linalg.expm` of the augmented matrix, the same bits on every CPU)."""
    from .. import linalg as la

    n = len(a)
    block = np.zeros((n + 1, n + 1))
    for k in range(n - 1):
        block[k, k + 1] = 1.0
    block[n - 1, :n] = [float(x) for x in a]
    block[n - 1, n] = float(b)
    E = la.expm(block * Ts)
    Ad, Bd = E[:n, :n], E[:n, n]
    z = cmath.exp(1j * w * Ts)
    x = _solve_complex([[(z if i == j else 0.0) - Ad[i, j] for j in range(n)] for i in range(n)], list(Bd))
    return x[0] * z ** (-delay)


def _solve_complex(M: list, rhs: list) -> list:
    """``M x = rhs`` by Gaussian elimination with partial pivoting (complex, small ``n``; no LAPACK)."""
    n = len(rhs)
    M = [row[:] + [rhs[i]] for i, row in enumerate(M)]
    for c in range(n):
        p = max(range(c, n), key=lambda r: abs(M[r][c]))
        M[c], M[p] = M[p], M[c]
        for r in range(c + 1, n):
            f = M[r][c] / M[c][c]
            for k in range(c, n + 1):
                M[r][k] -= f * M[c][k]
    x = [0j] * n
    for r in reversed(range(n)):
        x[r] = (M[r][n] - sum(M[r][k] * x[k] for k in range(r + 1, n))) / M[r][r]
    return x


def pid_response(kp: float, ki: float, kd: float, tf: float, w: float, Ts: float) -> complex:
    """``C_d(e^(j w Ts))`` of the kernel's recursions: ``K_p + K_i Ts / (z - 1) + b_D (z - 1) / (z - a_D)``
    (:func:`filter_coefficients`)."""
    z = cmath.exp(1j * w * Ts)
    fa, fb = filter_coefficients(kd, tf, Ts)
    return kp + ki * Ts / (z - 1.0) + fb * (z - 1.0) / (z - fa)


def loop_response(gains: tuple, a, b: float, w: float, Ts: float, delay: int = 0) -> complex:
    """The sampled loop gain ``C_d P_d`` at ``w`` for ``gains = (K_p, K_i, K_d, T_f)``."""
    return pid_response(*gains, w, Ts) * plant_response(a, b, w, Ts, delay)


def _series(k: float, tz: float, tf: float) -> tuple:
    """The parallel gains of ``K (1 + s T_z)^2 / (s (1 + s T_f))``: ``(K_p, K_i, K_d, T_f)``."""
    return (k * (2 * tz - tf), k, k * (tz - tf) ** 2, tf)


_DESIGNS: dict = {}  # the rule's gains by its inputs: a pure function, and every load of a scenario asks for it


def design(a, b: float, Ts: float, *, delay: int = 0, crossover: float = 0.0, margin: float = MARGIN_DEG) -> tuple:
    """``(K_p, K_i, K_d, T_f)`` by the rule of the module for the nominal chain ``(a, b)`` sampled at ``Ts`` (kept
    per process by its inputs: a study loads the same plant for every run)."""
    key = (tuple(np.asarray(a, dtype=np.float64).ravel().tolist()), float(b), float(Ts), int(delay))
    key += (float(crossover), float(margin))
    if key not in _DESIGNS:
        if len(_DESIGNS) >= 256:
            _DESIGNS.clear()
        _DESIGNS[key] = _design(a, b, Ts, delay=delay, crossover=crossover, margin=margin)
    return _DESIGNS[key]


def _design(a, b: float, Ts: float, *, delay: int, crossover: float, margin: float) -> tuple:
    tf = Ts / math.pi  # the derivative filter's pole at the Nyquist rate
    if crossover > 0:
        if not crossover < math.pi / Ts:
            raise ConfigError(
                "controller.pid_crossover", crossover, f"must be below the Nyquist rate {math.pi / Ts:.6g}"
            )
        tries = [crossover]
    else:
        tries = [CROSSOVER_FRACTION * 2.0 * math.pi / Ts / 1.25**k for k in range(25)]
    for wc in tries:
        tz = _zero_time(a, abs(b), Ts, delay, wc, tf, math.radians(margin - 180.0))
        if tz is not None:
            k = 1.0 / abs(loop_response(_series(1.0, tz, tf), a, abs(b), wc, Ts, delay))
            sign = -1.0 if b < 0 else 1.0  # (a negative b: the same design, the gains' sign turned)
            return tuple(sign * g for g in _series(k, tz, tf)[:3]) + (tf,)
    raise ConfigError(
        "controller.pid_crossover",
        crossover,
        f"gives no PID of the rule's form with a {margin:g} deg margin at {tries[0]:.6g} rad/s"
        + ("" if crossover > 0 else " or below")
        + " on the sampled nominal chain: choose another crossover or give controller.kp, ki and kd",
    )


def _zero_time(a, b: float, Ts: float, delay: int, wc: float, tf: float, target: float) -> "float | None":
    """The ``T_z`` with ``arg C_d P_d = target`` at ``wc`` (the first from ``T_f`` up: a scan, then bisection),
    or ``None`` if there is none."""
    P = plant_response(a, b, wc, Ts, delay)
    if not (abs(P) > 0 and math.isfinite(abs(P))):
        return None

    def miss(tz: float) -> float:  # arg(C_d P_d) - target, wrapped to (-pi, pi]
        d = cmath.phase(pid_response(*_series(1.0, tz, tf), wc, Ts) * P) - target
        return (d + math.pi) % (2.0 * math.pi) - math.pi

    top = ZERO_SPAN / wc  # the double zero no lower than w_c / ZERO_SPAN: the integral acts up to near w_c
    count = max(2, int(100 * math.log10(top / tf)) + 1)
    grid = [tf * (top / tf) ** (k / (count - 1)) for k in range(count)]
    vals = [miss(tz) for tz in grid]
    i = next((i for i in range(count - 1) if vals[i] * vals[i + 1] <= 0 and abs(vals[i] - vals[i + 1]) < 1.0), None)
    if i is None:
        return None
    lo, hi = grid[i], grid[i + 1]
    for _ in range(100):
        mid = math.sqrt(lo * hi)
        lo, hi = (mid, hi) if (miss(mid) > 0) == (vals[i] > 0) else (lo, mid)
    return math.sqrt(lo * hi)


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
