"""What a design check returns: one :class:`CheckItem` per check, gathered in a :class:`CheckReport`."""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field

import numpy as np

__all__ = ["FAIL", "INFO", "NOTE", "PASS", "SKIP", "WARN", "CheckItem", "CheckReport", "jsonable"]

PASS, WARN, FAIL, INFO, SKIP = "pass", "warn", "fail", "info", "skipped"
NOTE = (
    "phi, rho and the derivative bound are measured on this one run (finite differences of the "
    "recorded true disturbances); they are not proven bounds: other initial states, plants or "
    "noise can exceed them."
)


@dataclass
class CheckItem:
    """One check: ``status`` is pass, warn, fail, info or skipped; ``margin`` >= 0 means it holds."""

    name: str
    status: str
    summary: str
    measured: dict = field(default_factory=dict)
    margin: float | None = None
    suggestion: str = ""


@dataclass
class CheckReport:
    """All checks of one scenario and controller (see :func:`check_design`)."""

    scenario: str
    controller: str
    items: list
    note: str = NOTE

    @property
    def ok(self) -> bool:
        """True if no check failed (warnings and skipped checks do not count)."""
        return not any(i.status == FAIL for i in self.items)

    def to_dict(self) -> dict:
        return {
            "scenario": self.scenario,
            "controller": self.controller,
            "ok": self.ok,
            "note": self.note,
            "checks": [jsonable(asdict(i)) for i in self.items],
        }


def jsonable(v: object) -> object:
    """``v`` with numpy numbers as Python ones and non-finite floats as ``None`` (JSON)."""
    if isinstance(v, dict):
        return {k: jsonable(x) for k, x in v.items()}
    if isinstance(v, (list, tuple)):
        return [jsonable(x) for x in v]
    if isinstance(v, (np.floating, float)):
        return None if not math.isfinite(float(v)) else float(v)
    if isinstance(v, np.integer):
        return int(v)
    return v
