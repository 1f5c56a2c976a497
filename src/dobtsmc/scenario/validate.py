"""The checks of a scenario that take more than one section: the plant's limits on the initial state and
on the reference, the user plant's functions at ``x0``.  (Each key's own check is its section reader's,
:mod:`dobtsmc.scenario.sections`.)"""

from __future__ import annotations

import numpy as np

from ..errors import ConfigError
from ..expr import value_at
from ..plants import registry

__all__ = ["check_plant", "x1_limit", "stroke_of", "check_reference", "sampled"]


def check_plant(plant, x0: np.ndarray, p: np.ndarray, pn: np.ndarray) -> None:
    """A user plant's ``f`` and ``g`` called at ``x0`` with both parameter sets, and ``x0`` within the limits."""
    registry.check_user_plant(plant, x0, p, pn)
    registry.check_x0(plant, x0, p, pn)


def x1_limit(plant) -> object:
    """The :class:`~dobtsmc.plants.base.Limit` on ``x1`` (the plant's first state: a canonical plant's ``x1``,
    the EHA's position ``x``), else ``None``."""
    return plant.limit(plant.state_names[0]) if plant.state_names else None


def stroke_of(plant) -> "float | None":
    """The half-width of a symmetric limit on ``x1`` (the EHA's stroke, ``plants/eha.py`` ``STROKE``), else ``None``."""
    lim = x1_limit(plant)
    return float(lim.high) if lim is not None and lim.low == -lim.high else None


def check_reference(plant, ref: dict, section, t_end: float) -> None:
    """A reference for ``x1`` within the plant's limit on it (none: any).  The prefilter has no overshoot
    (every pole at ``-w``: its impulse response is >= 0, its output a weighted mean of its past commands and
    its rest at 0), so a prefiltered reference stays within the range of its commands and 0.  ``ref``: the
    ``[reference]`` table as written (quoted in the message); ``section``: it read."""
    if x1_limit(plant) is None or section.kind == "none":
        return
    if section.kind in ("expression", "filtered"):  # (the prefilter's output stays within its command's range)
        _within(plant, "reference.r", ref["r"], sampled(section.r, t_end))
    elif section.kind == "profile":  # linear between the points: within them
        _within(plant, "reference.profile", ref["profile"], [v for _, v in section.profile])
    elif section.kind == "table":
        _within(plant, "reference.table", ref["table"], [float(v) for v in section.table_data.values[:, 0]])
    else:
        _within(plant, "reference.steps", ref["steps"], [v for _, v in section.steps])


def sampled(text: str, t_end: float, count: int = 4001) -> list:
    """``text`` at ``count`` evenly spaced times of ``[0, t_end]`` (``nan`` where it cannot be computed)."""
    return [value_at(text, t) for t in np.linspace(0.0, t_end, count)]


def _within(plant, key: str, given, values) -> None:
    lim = x1_limit(plant)
    if any(v is None or not lim.holds(v) for v in values):
        unit = plant.state_unit(lim.state)
        raise ConfigError(key, given, f"must stay within the {lim.what} {lim.text(unit)} of x1 ({lim.state}'s limit)")
