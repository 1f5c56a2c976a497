"""The runs a design is judged by: the robustness set (the scenario's plant and random draws over
``plant.variance``) and one row per plant and controller (status, window error, the true-state gain bound)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ...status import SIGN_FLOOR  # a sign_agreement below it never slides (one threshold for check and design)

__all__ = ["AUTO_SAMPLES", "SIGN_FLOOR", "Row", "acceptable", "robust_plants", "run_row", "window_error"]

AUTO_SAMPLES = 8  # design.robust_samples = "auto": 8 random plants when a variance is declared (else none)


@dataclass
class Row:
    """One verification run: ``plant`` (``"scenario"`` or ``"random k"``), ``controller``, its run ``status`` (and
    ``reason``), ``window`` (max ``|e1|`` over ``metrics.window``, ``x1`` without a reference), ``need`` (the
    true-state ``rho + T phi`` of eq. 7 / 23 on this run, NaN without one), ``sign`` (``sign_agreement``)."""

    plant: str
    controller: str
    status: str
    reason: str
    window: float
    need: float
    sign: float


def robust_plants(sections) -> list:
    """``[(label, sets)]`` of the robustness set: the scenario's own plant (no sets), then
    ``design.robust_samples`` random plants (``plant.variation = "random"``, ``plant.variation_seed =
    design.robust_seed + k``); ``"auto"``: :data:`AUTO_SAMPLES` when ``plant.variance`` declares a non-zero
    variance, else none."""
    des = sections.design
    n = des.robust_samples
    if n is None:
        n = AUTO_SAMPLES if any(_nonzero(v) for v in sections.plant.variance.values()) else 0
    out = [("scenario", [])]
    for k in range(int(n)):
        seed = int(des.robust_seed) + k
        out.append((f"random {k}", [("plant.variation", "random"), ("plant.variation_seed", seed)]))
    return out


def _nonzero(v) -> bool:
    if isinstance(v, str):
        return float(v.strip().rstrip("%") or 0) != 0
    return float(v) != 0


def window_error(metrics: dict) -> float:
    """Max ``|e1|`` over the metrics' window (``e1_band``; ``x1_band`` in regulation), NaN without one."""
    b = metrics.get("e1_band") or metrics.get("x1_band")
    return float(max(abs(b[0]), abs(b[1]))) if b else float("nan")


def run_row(sc, controller: str, label: str = "scenario") -> Row:
    """Simulate ``controller`` on the loaded scenario ``sc``: its :class:`Row`."""
    from ...errors import SimulationDiverged
    from ...sim.engine import simulate
    from ...status import of_error
    from ..check.assumptions import required_gain
    from ..check.bounds import measured_bounds
    from ..metrics import compute_metrics

    try:
        res = simulate(sc, controller)
    except SimulationDiverged as exc:
        return Row(label, controller, of_error(exc), str(exc), math.inf, math.nan, math.nan)
    try:
        m = compute_metrics(res)
    except (ValueError, IndexError, ArithmeticError) as exc:
        return Row(label, controller, res.status, f"no metrics: {exc}", math.inf, math.nan, math.nan)
    need = float(required_gain(measured_bounds(res, sc), sc, sc.spec(controller).T)[0])
    err = window_error(m)
    sign = float(m.get("sign_agreement", math.nan))
    return Row(label, controller, res.status, res.status_reason, err if np.isfinite(err) else math.inf, need, sign)


def acceptable(row: Row) -> bool:
    """A run a design may rest on: ok, and sliding (``sign_agreement`` at least :data:`SIGN_FLOOR`, or none)."""
    from ...status import OK

    return row.status == OK and not row.sign < SIGN_FLOOR
