"""Bounds measured on one simulated run: ``phi = sup|d|``, ``rho = sup|d'|`` of the recorded true lumped
disturbances (by finite differences), and a reference's exact derivatives (not in the paper: what the
held ``u_eq`` leaves in the matched channel while tracking).  Measured, not proven."""

from __future__ import annotations

import math

import numpy as np

from ...expr import on_grid

__all__ = [
    "REF_HELD",
    "expression_on_grid",
    "fd_derivative",
    "measured_bounds",
    "prefilter_derivative",
    "reference_bounds",
    "reference_derivative",
    "sup",
]


def fd_derivative(t: np.ndarray, x: np.ndarray, order: int, jumps=()) -> np.ndarray:
    """``order``-th derivative by forward differences ``Delta^k x / h^k`` on the uniform grid ``t``.

    Each value is that of the stencil ``t_i .. t_{i+k}`` (the derivative near its middle,
    first-order accurate).  Stencils that straddle a time in ``jumps`` (a disturbance
    switch-on: the signal jumps there) are dropped, so a switch-on is not read as a huge
    derivative.  Returns the kept values (possibly empty).
    """
    t = np.asarray(t, dtype=np.float64)
    x = np.asarray(x, dtype=np.float64)
    if order < 1 or t.size <= order:
        return np.empty(0)
    h = (t[-1] - t[0]) / (t.size - 1)
    d = np.diff(x, n=order) / h**order
    keep = np.ones(d.size, bool)
    t0, t1 = t[:-order], t[order:]
    for tj in jumps:
        keep &= ~((t0 < tj) & (t1 >= tj))  # the signal is on from the first sample t >= t_on
    return d[keep]


def sup(v) -> float:
    """``max |v|`` (NaN for no values)."""
    return float(np.max(np.abs(v))) if np.size(v) else float("nan")


def measured_bounds(result, scenario) -> dict:
    """``{label: {"phi": sup|d|, "rho": sup|d'|}}`` over the run (Assumption 1, eq. 2)."""
    jumps = [float(t) for t in scenario.switch_on if t > 0]
    out = {}
    for lab in scenario.plant.disturbance_labels():
        x = result[lab]
        out[lab] = {"phi": sup(x), "rho": sup(fd_derivative(result.t, x, 1, jumps))}
    if "r" in result.names:  # tracking: the part of r^(n) the law's held u_eq leaves in the matched channel
        out[REF_HELD] = reference_bounds(result, scenario)
    return out


REF_HELD = "r_held"  # the bounds entry of a reference's held r^(n)


def expression_on_grid(text: str, t: np.ndarray) -> np.ndarray:
    """A reference (or one of its derivatives) at every ``t`` at once (:func:`dobtsmc.expr.on_grid`)."""
    return on_grid(text, t)


def prefilter_derivative(steps: list, w: float, n: int, dt: float, t: np.ndarray, k: int) -> np.ndarray:
    """``r^(k)`` (``1 <= k <= n + 1``) of a steps reference through the prefilter ``w^N / (s + w)^N``,
    ``N = n + 1`` (docs/tracking.md), in closed form: the unit step response's ``k``-th derivative is
    ``w^k (k-1)!/n! x^(N-k) e^(-x) L_(k-1)^(N-k)(x)``, ``x = w tau`` (Rodrigues' formula of the generalised
    Laguerre polynomials; ``k = N``: ``w^N e^(-x) L_n(x)``, ``w^N`` right after the step), summed over the
    steps, each acting from the first sample at or after its time (as the kernel's prefilter does)."""
    from scipy.special import eval_genlaguerre

    N = n + 1
    t = np.asarray(t, dtype=np.float64)
    out, prev = np.zeros_like(t), 0.0
    for t0, v in steps:
        on = math.ceil(t0 / dt - 1e-9) * dt  # the first sample at or after t0
        x = w * np.maximum(t - on, 0.0)
        shape = w**k * math.factorial(k - 1) / math.factorial(n) * x ** (N - k) * np.exp(-x)
        out += np.where(t >= on - 1e-12 * dt, (v - prev) * shape * eval_genlaguerre(k - 1, N - k, x), 0.0)
        prev = v
    return out


def reference_derivative(result, scenario, k: int) -> np.ndarray:
    """``r^(k)`` of the scenario's reference at the recorded times, exactly (not by finite differences,
    whose rounding grows as ``h^-k``): an expression's symbolic derivative, or the prefilter's closed form."""
    from ...expr import derivatives

    ref = scenario.sections.reference
    if ref.steps:
        return prefilter_derivative(ref.steps, float(ref.bandwidth), scenario.plant.n, scenario.dt, result.t, k)
    if ref.prefiltered:  # a profile or a filtered expression: the sampled prefilter (exact ZOH) at the samples
        from ...controllers.prefilter import commands_at, response

        samples = np.arange(scenario.nsteps + 1) * scenario.dt
        z = response(scenario.plant.n, float(ref.bandwidth), scenario.dt, commands_at(ref, samples))
        idx = np.clip(np.rint(np.asarray(result.t) / scenario.dt).astype(np.int64), 0, scenario.nsteps)
        return z[idx, k]
    return expression_on_grid(derivatives("reference.r", ref.r, k)[k], result.t)


def reference_bounds(result, scenario) -> dict:
    """Tracking (not in the paper): ``u_eq`` carries ``r^(n)`` at the sample, held over it, so the matched
    channel also sees ``r^(n)(t) - r^(n)(t_k)``: at most ``phi = Ts sup|r^(n+1)|`` with derivative
    ``rho = sup|r^(n+1)|``.  Bounded ``|r^(n+1)|`` (and ``|r^(n)|``, what ``u_eq`` carries: ``r_n``) is
    part of the gain condition (eq. 7 / 23).  Exact values (:func:`reference_derivative`) over the run."""
    n = scenario.plant.n
    rn1 = sup(reference_derivative(result, scenario, n + 1))
    return {"phi": scenario.dt * rn1, "rho": rn1, "r_n": sup(reference_derivative(result, scenario, n))}
