"""When a run has diverged: a bound per plant state, and the disturbance behind a NaN.

The compiled loop stops at the first NaN or infinity, and at a finite blow-up (``1e304``):
every recorded sample and the state at the end of each piece (:func:`dobtsmc.sim.engine.run_in_chunks`) are
compared with a bound per physical plant state (in the loop: :func:`dobtsmc.sim.loop.beyond`; :class:`Watch`
raises the error),

    ``bound_i = FACTOR * scale_i``,

``scale_i`` being what the plant declares (:attr:`dobtsmc.plants.base.PlantModel.scale`:
the EHA's stroke, 1 m/s, the relief pressure; ``STATE_SCALE`` in a user's plant file),
else, for a canonical plant, ``max(1, max |x0|)`` for every state.  A state held at a
physical limit (the EHA at its end stop) is within one scale, far inside its bound.  The
records are not touched, so a run that stays inside its bounds is the same bit for bit.
See docs/engine.md, "Divergence".
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import SimulationDiverged
from ..expr import value_at

__all__ = ["FACTOR", "HUGE", "state_scales", "state_bounds", "check_state", "Watch", "disturbance_cause"]

FACTOR = 1e6  # bound = FACTOR x the state's scale (docs/engine.md: why a million)
HUGE = 1e100  # a disturbance this large makes any state overflow within a step


def state_scales(plant, x0) -> np.ndarray:
    """The scale of each physical state: the plant's own, else ``max(1, max |x0|)`` for all."""
    if plant.scale:
        return np.array(plant.scale, dtype=np.float64)
    size = max(1.0, float(np.max(np.abs(x0)))) if len(x0) else 1.0
    return np.full(plant.nphys, size)


def state_bounds(scenario) -> np.ndarray:
    """``FACTOR`` times each physical state's scale (:func:`state_scales`)."""
    return FACTOR * state_scales(scenario.plant, scenario.x0)


def check_state(controller: str, t: float, xp: np.ndarray, bounds: np.ndarray, names, where: str = "") -> None:
    """Raise :class:`SimulationDiverged` if a plant state ``xp[j]`` is beyond ``bounds[j]``
    (for the loops outside the engine: python-control, the exported C in the loop)."""
    for j in range(xp.size):
        if abs(xp[j]) > bounds[j]:
            raise SimulationDiverged(
                controller, t, f"plant state {names[j]}{where}", value=float(xp[j]), bound=float(bounds[j])
            )


class Watch:
    """Raises :class:`SimulationDiverged` for a piece of a run that the compiled loop stopped beyond a bound.

    The loop (:func:`dobtsmc.sim.loop.run`) compares each recorded row's plant state, and the state at the end of
    each call, with ``plan.bounds`` (the record's ``record[4]``) and stops there: status 2 (the row just recorded)
    or 3 (the end of the call).  ``plan`` is the run's :class:`~dobtsmc.sim.plan.RunPlan`, ``rec`` its record;
    ``row`` is the next row of the record (the rows a partial result keeps).
    """

    def __init__(self, plan, rec: np.ndarray):
        self.bounds = plan.bounds
        self.labels = list(plan.plant.state_names)
        self.controller, self.rec, self.row = plan.controller, rec, 0
        self.dt, self.nsteps = plan.dt, plan.nsteps

    def __call__(self, row: int, k: int, xp: np.ndarray, status: int, which: int = 0) -> None:
        """After a call of the loop that recorded rows ``self.row .. row - 1`` and ended at sample ``k``."""
        self.row = row
        if status == 2:  # the last recorded row: its time, the state's value as recorded
            self._raise(float(self.rec[row - 1, 0]), which, float(xp[which]))
        if status == 3:
            self._raise(min(k, self.nsteps) * self.dt, which, float(xp[which]))

    def _raise(self, t, j, value):
        raise SimulationDiverged(
            self.controller, t, f"plant state {self.labels[j]}", value=value, bound=float(self.bounds[j])
        )


def disturbance_cause(plan, t: float, x) -> "str | None":
    """``"disturbance.d1 = '...', which is nan at t = ..."`` for a switched-on disturbance that is
    not finite (or beyond :data:`HUGE`) in the sample ending at ``t``, evaluated at the canonical
    state ``x`` (the last one recorded), else ``None``.  ``plan``: the run's :class:`~dobtsmc.sim.plan.RunPlan`."""
    dt, nsub = plan.dt, plan.substeps
    times = [max(0.0, t - dt) + j * dt / (2 * nsub) for j in range(2 * nsub + 1)]
    for (name, text), on in zip(plan.expressions.items(), plan.switch_on):
        for tt in times:
            if tt < on:
                continue
            v = value_at(text, tt, x, names=plan.plant.expression_names(), p=plan.p)  # u unknown: None
            if v is not None and not (math.isfinite(v) and abs(v) < HUGE):
                return f"disturbance.{name} = {text!r}, which is {v:.3g} at t = {tt:.6g} s"
    return None
