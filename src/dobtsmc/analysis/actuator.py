"""Actuator metrics of one run: the time ``u`` sits at ``plant.u_limit``'s bounds or moves at the slew limit
``plant.u_rate_limit`` (rows of :mod:`.metric_table`)."""

from __future__ import annotations

import numpy as np

__all__ = ["actuator_metrics"]


def actuator_metrics(result) -> dict:
    """With ``plant.u_limit`` set: ``u_at_limit_s``, the time ``u`` sits at ``u_min`` or ``u_max`` (recorded samples
    times their spacing, the input held over each); with ``plant.u_rate_limit`` set: ``u_at_rate_limit_s``, the
    time its change from the sample before is the slew limit (within 1e-9 of it).  Nothing without them."""
    from ..controllers.params import check_u_limit, input_range

    ctl, t, u = result.sections.controller, result.t, np.asarray(result["u"])
    spacing = float(t[1] - t[0]) if t.size > 1 else 0.0
    out = {}
    on, lo, hi = input_range(check_u_limit("plant.u_limit", ctl.value("plant.u_limit")))
    if on:
        out["u_at_limit_s"] = float(np.count_nonzero((u <= lo) | (u >= hi)) * spacing)
    rate = float(ctl.value("plant.u_rate_limit"))
    if rate > 0 and u.size > 1:
        step = rate * spacing
        out["u_at_rate_limit_s"] = float(np.count_nonzero(np.abs(np.diff(u)) >= step * (1 - 1e-9)) * spacing)
    return out
