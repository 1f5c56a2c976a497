"""Step and disturbance responses: rise time, overshoot, IAE / ISE / ITAE, control energy, and the events
(reference steps, disturbance switch-ons) a run's per-step metrics end at.

The primitives take sampled arrays (``t`` increasing) and are checked against closed forms in
tests/analysis/test_response.py (a second-order step's overshoot and rise time, an exponential's integrals).
The integrals of a state error use the trapezoidal rule (the state is continuous); the control energy
sums ``u_k^2 (t_(k+1) - t_k)``, exact for the input held over each sample.
"""

from __future__ import annotations

import numpy as np

__all__ = [
    "RISE_FROM",
    "RISE_TO",
    "iae",
    "ise",
    "itae",
    "control_energy",
    "first_crossing",
    "rise_time",
    "overshoot",
    "switch_ons",
    "event_times",
    "next_event",
]

RISE_FROM, RISE_TO = 0.1, 0.9  # the rise time runs from 10 % to 90 % of the way


def _trapezoid(y: np.ndarray, t: np.ndarray) -> float:
    if t.size < 2:
        return 0.0
    return float(np.sum(0.5 * (y[1:] + y[:-1]) * np.diff(t)))


def iae(t, e) -> float:
    """``int |e| dt`` (trapezoidal rule)."""
    t, e = np.asarray(t, dtype=np.float64), np.asarray(e, dtype=np.float64)
    return _trapezoid(np.abs(e), t)


def ise(t, e) -> float:
    """``int e^2 dt`` (trapezoidal rule)."""
    t, e = np.asarray(t, dtype=np.float64), np.asarray(e, dtype=np.float64)
    return _trapezoid(e * e, t)


def itae(t, e, t0: "float | None" = None) -> float:
    """``int (t - t0) |e| dt`` (trapezoidal rule; ``t0`` default ``t[0]``)."""
    t, e = np.asarray(t, dtype=np.float64), np.asarray(e, dtype=np.float64)
    if t.size == 0:
        return 0.0
    return _trapezoid((t - (t[0] if t0 is None else t0)) * np.abs(e), t)


def control_energy(t, u, t_end: "float | None" = None) -> float:
    """``int u^2 dt`` of the input held over each sample: ``sum u_k^2 (t_(k+1) - t_k)``, the last sample held
    up to ``t_end`` (default: not counted, the run ends there)."""
    t, u = np.asarray(t, dtype=np.float64), np.asarray(u, dtype=np.float64)
    if t.size == 0:
        return 0.0
    dt = np.diff(np.r_[t, t[-1] if t_end is None else t_end])
    return float(np.sum(u * u * dt))


def first_crossing(t, y, level: float) -> float:
    """The first time ``y`` reaches ``level`` from below (``t[0]`` if it starts there or above), linearly
    interpolated between the two samples around it; ``nan`` if it never does."""
    t, y = np.asarray(t, dtype=np.float64), np.asarray(y, dtype=np.float64)
    above = y >= level
    if not above.any():
        return float("nan")
    k = int(np.argmax(above))
    if k == 0:
        return float(t[0])
    y0, y1 = y[k - 1], y[k]
    return float(t[k - 1] + (t[k] - t[k - 1]) * (level - y0) / (y1 - y0))


def rise_time(t, y, start: float, target: float) -> float:
    """The 10-90 % rise time of ``y`` going from ``start`` to ``target``: from the first time it is 10 % of
    the way there to the first time it is 90 % of the way (``nan`` if it does not get there, or no step)."""
    size = float(target) - float(start)
    if size == 0.0 or not np.isfinite(size):
        return float("nan")
    progress = (np.asarray(y, dtype=np.float64) - float(start)) / size  # 0 at the start, 1 at the target
    t10 = first_crossing(t, progress, RISE_FROM)
    t90 = first_crossing(t, progress, RISE_TO)
    return float(t90 - t10) if t90 == t90 and t10 == t10 else float("nan")


def overshoot(y, target: float, size: float) -> float:
    """How far ``y`` goes past ``target`` in the direction of the step (``size``'s sign), ``>= 0``."""
    direction = 1.0 if size >= 0 else -1.0
    past = (np.asarray(y, dtype=np.float64) - float(target)) * direction
    return max(0.0, float(np.nanmax(past))) if past.size else 0.0


# ----------------------------------------------------------------------------- events
def switch_ons(sec, t_end: float) -> list:
    """``[(t_on, input)]`` of the disturbances that switch on during the run (``disturbance.<input>_on`` in
    ``(0, t_end)``; one on from ``t = 0`` is no event, nor one whose expression is the number 0), in time
    order; ``sec``: the scenario's sections (:class:`~dobtsmc.scenario.Sections`)."""
    dist = sec.disturbance
    out = []
    for name, v in dist.on.items():
        if 0.0 < float(v) < t_end and not _is_zero(dist.expressions[name]):
            out.append((float(v), name))
    return sorted(out)


def _is_zero(expr) -> bool:
    try:
        return float(expr) == 0.0
    except (TypeError, ValueError):
        return False


def event_times(sec, t_end: float) -> list:
    """Every time a response starts: the steps of a steps reference, the points of a profile and the
    disturbance switch-ons."""
    points = tuple(sec.reference.steps) + tuple(sec.reference.profile)
    return sorted({float(s[0]) for s in points} | {t for t, _ in switch_ons(sec, t_end)})


def next_event(times: list, t0: float) -> float:
    """The first event after ``t0`` (``inf`` if none): where the response that starts at ``t0`` ends."""
    later = [t for t in times if t > t0]
    return min(later) if later else float("inf")
