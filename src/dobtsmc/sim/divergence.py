"""When a run has diverged: a bound per plant state, and the disturbance behind a NaN.

The compiled loop stops at the first NaN or infinity.  A finite blow-up (``1e304``) is
caught here, in Python, between the loop's pieces (:func:`dobtsmc.sim.engine.run_in_chunks`):
every recorded sample and the state at the end of each piece are compared with a bound
per physical plant state,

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
    """Checks the record and the carried state of each piece of a run against the bounds.

    ``plan`` is the run's :class:`~dobtsmc.sim.plan.RunPlan` (its ``bounds`` and their record columns
    ``bound_cols``) and ``rec`` its record.  Raises :class:`SimulationDiverged` at the first recorded sample
    (or piece end) where a plant state is beyond its bound.  ``row`` is the next row of the record.
    """

    def __init__(self, plan, rec: np.ndarray):
        self.bounds = plan.bounds
        self.cols = list(plan.bound_cols)
        self.labels = list(plan.plant.state_names)
        self.controller, self.rec, self.row = plan.controller, rec, 0
        self.dt, self.nsteps = plan.dt, plan.nsteps

    def __call__(self, row: int, k: int, xp: np.ndarray, status: int) -> None:
        """After a piece that recorded rows ``self.row .. row - 1`` and ended at sample ``k``."""
        first, hit = row, None
        for j, c in enumerate(self.cols):
            seg, b = self.rec[self.row : row, c], self.bounds[j]
            if seg.size and (seg.max() > b or seg.min() < -b):  # two reductions, no temporary array
                at = self.row + int(np.flatnonzero(np.abs(seg) > b)[0])
                if at < first:
                    first, hit = at, j
        self.row = row
        if hit is not None:
            t = float(self.rec[first, 0])
            self._raise(t, hit, float(self.rec[first, self.cols[hit]]))
        if status == 0:
            check_state(self.controller, min(k, self.nsteps) * self.dt, xp, self.bounds, self.labels)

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
