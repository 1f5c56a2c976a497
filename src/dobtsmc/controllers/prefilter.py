"""The command prefilter of a step, profile or filtered reference: a smooth ``r`` with its ``n`` derivatives.

Tracking in error coordinates (not in the paper) needs ``r, r', ..., r^(n)`` bounded; a
piecewise-constant command ``c`` (``reference.steps``) has none, a piecewise-linear profile
(``reference.profile``) has no second derivative at its points, and an expression with ``min``,
``max`` or ``clip`` (``reference.r`` with ``reference.bandwidth``) none at its corners.  The
command, sampled at each ``t_k`` (:func:`commands_at`), is shaped by a
critically damped low-pass filter of order ``N = n + 1`` and bandwidth ``w`` (rad/s):

    R(s) / C(s) = w^N / (s + w)^N

(unit DC gain, no overshoot for a step, every pole at ``-w``).  Its state in
controllable canonical form is ``z = (r, r', ..., r^(n))`` itself, so the filter
delivers the reference and every derivative the laws need:

    z_k' = z_{k+1}   (k < N),     r^(N) = w^N c - sum_{k<N} binom(N, k) w^(N-k) r^(k)

It runs inside the controller at the sampling period ``Ts`` with the command held over a
sample (zero-order hold, exact: ``z <- Ad z + Bd c``), so what is deployed is what was
simulated.  A step at a time between samples takes effect at the next sample.
"""

from __future__ import annotations

import math

import numpy as np

from .. import linalg as la
from ..errors import ConfigError

__all__ = ["check_bandwidth", "check_steps", "command_at", "continuous", "design"]


def check_bandwidth(bandwidth: object, Ts: float, key: str = "reference.bandwidth") -> float:
    """``bandwidth`` (rad/s) as a float, refused unless ``0 < w < pi / Ts`` (the Nyquist rate)."""
    nyquist = math.pi / Ts
    if isinstance(bandwidth, bool) or not isinstance(bandwidth, (int, float)) or not (0 < bandwidth < nyquist):
        raise ConfigError(
            key, bandwidth, f"must be a number in (0, {nyquist:.6g}) rad/s (pi / sim.dt, the Nyquist rate)"
        )
    return float(bandwidth)


def check_steps(steps: object, key: str = "reference.steps") -> list:
    """``[[t0, v0], [t1, v1], ...]`` with finite values and strictly increasing times >= 0."""
    ok = isinstance(steps, list) and len(steps) > 0
    rows = []
    for row in steps if ok else ():
        if not (isinstance(row, list) and len(row) == 2):
            ok = False
            break
        t, v = row
        if any(isinstance(x, bool) or not isinstance(x, (int, float)) or not math.isfinite(x) for x in row):
            ok = False
            break
        rows.append((float(t), float(v)))
    if not ok:
        raise ConfigError(key, steps, "must be a non-empty list of [time_s, value] pairs of finite numbers")
    times = [t for t, _ in rows]
    if times[0] < 0 or any(b <= a for a, b in zip(times, times[1:])):
        what = "point" if key.endswith("profile") else "step"
        raise ConfigError(key, steps, f"the {what} times must be >= 0 and strictly increasing")
    return [list(r) for r in rows]


def check_profile(points: object, key: str = "reference.profile") -> list:
    """``[[t0, r0], [t1, r1], ...]``: at least two points, finite, strictly increasing times >= 0."""
    rows = check_steps(points, key)
    if len(rows) < 2:
        raise ConfigError(key, points, "must hold at least two [time_s, value] points (a soft start is two)")
    return rows


def profile_at(points, t) -> np.ndarray:
    """The piecewise-linear profile through ``points`` at the times ``t`` (an array): linear between two
    points, the first point's value before it, the last's after it."""
    times = np.array([float(p[0]) for p in points], dtype=np.float64)
    values = np.array([float(p[1]) for p in points], dtype=np.float64)
    return np.interp(np.asarray(t, dtype=np.float64), times, values)


def steps_at(steps, t) -> np.ndarray:
    """The piecewise-constant command of ``steps`` at the times ``t`` (an array; 0 before the first step)."""
    times = np.array([float(row[0]) for row in steps], dtype=np.float64)
    values = np.array([0.0] + [float(row[1]) for row in steps])
    return values[np.searchsorted(times, np.asarray(t, dtype=np.float64), side="right")]


def commands_at(ref, t) -> np.ndarray:
    """The prefilter's command at the times ``t`` (an array) for the reference section ``ref``
    (:class:`~dobtsmc.scenario.sections.ReferenceSection` of kind ``"steps"``, ``"profile"`` or
    ``"filtered"``): the one rule the simulation, the step API and the exports' golden vectors read."""
    if ref.kind == "steps":
        return steps_at(ref.steps, t)
    if ref.kind == "profile":
        return profile_at(ref.profile, t)
    if ref.kind == "filtered":
        from ..expr import on_grid

        return np.asarray(on_grid(ref.r, np.asarray(t, dtype=np.float64)), dtype=np.float64).copy()
    raise ValueError(f"reference kind {ref.kind!r} has no prefilter command")


def response(n: int, bandwidth: float, Ts: float, commands: np.ndarray) -> np.ndarray:
    """``(len(commands), n + 2)``: ``r, r', ..., r^(n+1)`` of the prefilter at each sample, the command
    ``commands[k]`` held from ``t_k`` (``r^(n+1)`` its value just after ``t_k``); the filter at rest at 0.
    What the kernel's prefilter holds (``z <- Ad z + Bd c``), computed here for the check's bounds."""
    Ad, Bd = design(n, bandwidth, Ts)
    A, B = continuous(n, bandwidth)
    c = np.asarray(commands, dtype=np.float64)
    z = np.zeros(n + 1)
    out = np.empty((c.size, n + 2))
    for k in range(c.size):
        out[k, : n + 1] = z
        out[k, n + 1] = A[n] @ z + B[n] * c[k]
        z = Ad @ z + Bd * c[k]
    return out


def command_at(steps: list, t: float) -> float:
    """The piecewise-constant command at time ``t``: the value of the last step at or before
    ``t`` (0 before the first)."""
    value = 0.0
    for t0, v in steps:
        if t0 <= t:
            value = v
        else:
            break
    return value


def continuous(n: int, bandwidth: float) -> tuple:
    """``(A, B)`` of the order-``n + 1`` filter in the state ``(r, r', ..., r^(n))``."""
    N = n + 1
    A = np.zeros((N, N))
    for k in range(N - 1):
        A[k, k + 1] = 1.0
    A[N - 1, :] = [-math.comb(N, k) * la.ipow(bandwidth, N - k) for k in range(N)]  # (s + w)^N
    B = np.zeros(N)
    B[N - 1] = la.ipow(bandwidth, N)  # powers by multiplication, not libm's pow: the same bits everywhere
    return A, B


def design(n: int, bandwidth: float, Ts: float) -> tuple:
    """``(Ad, Bd)``: the filter sampled at ``Ts`` with the command held (exact ZOH).

    ``e^([[A, B], [0, 0]] Ts)`` by :func:`dobtsmc.linalg.expm` (fixed order of operations, no BLAS), so
    the matrices the kernel and the exported C hold are the same bits on every CPU.
    """
    A, B = continuous(n, bandwidth)
    N = n + 1
    block = np.zeros((N + 1, N + 1))
    block[:N, :N], block[:N, N] = A, B
    E = la.expm(block * Ts)
    return E[:N, :N].copy(), E[:N, N].copy()
