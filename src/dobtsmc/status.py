"""The status of a run: one table that ``simulate``, ``check``, ``sweep``, ``tune``, ``design`` and the CLI read.

Every controller's run ends in one :class:`Status` of :data:`STATUSES`:

* ``ok``: the run finished, every plant state inside its divergence bound and the tracking error inside
  its tracking bound (below);
* ``lost tracking``: the run finished (no state reached its divergence bound) but ``|e1|`` (``x1`` without a
  reference) left the tracking bound: a drift, an offset or a slow divergence that the million-scale
  divergence bound does not see;
* ``diverged``: a plant state left its divergence bound or a state, the control or an observer became NaN
  or infinite (:class:`~dobtsmc.errors.SimulationDiverged`): the run stopped there;
* ``singular``: a physical plant's chain form became singular (``g = 0``,
  :class:`~dobtsmc.errors.SimulationSingular`): the run stopped there;
* ``failed``: the run could not be made at all (a study point whose drawn values the scenario refuses).

The exit code of a command that runs several controllers is the worst status's (:func:`exit_code`: the
highest :attr:`Status.rank` wins), so ``0`` means every run is ok.  ``2`` (bad input) and ``1`` (a failed
check) keep their meaning.

The tracking bound (a choice; docs/design.md, "Run status"): ``|e1| <= TRACKING_FACTOR * max(|e1(0)|,
span(r), settle_band)``, ``span(r)`` the range of the reference over the run (0 for regulation), the settle
band ``metrics.settle_band``; ``metrics.tracking_bound > 0`` replaces it.  A run that approaches its reference
from ``x0`` with an overshoot below ten times its initial error, or a step of its reference with one below
ten times the step, is never flagged; a run that ends tens of initial errors away is.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

__all__ = [
    "SIGN_FLOOR",
    "DIVERGED",
    "FAILED",
    "LOST",
    "OK",
    "SINGULAR",
    "STATUSES",
    "TRACKING_FACTOR",
    "Status",
    "counts",
    "exit_code",
    "of_error",
    "status",
    "tracking_bound",
    "tracking_status",
    "worst",
]

# choice: a sign_agreement below this never slides (the sign the law uses is wrong 70 % of the time); a loop
# chattering in its sliding mode agrees about half the time (measured 0.50-0.76: a DC motor, a buck converter)
SIGN_FLOOR = 0.3
TRACKING_FACTOR = 10.0  # choice: |e1| beyond 10 x the larger of |e1(0)|, the reference's span and the band


@dataclass(frozen=True)
class Status:
    """One run status: its ``name`` (what tables and messages print), the CLI's ``exit_code``, its ``rank`` (the
    worst of several wins) and its ``meaning``."""

    name: str
    exit_code: int
    rank: int
    meaning: str


STATUSES = (
    Status("ok", 0, 0, "finished, every state inside its divergence bound and |e1| inside the tracking bound"),
    Status("lost tracking", 4, 1, "finished, but |e1| left the tracking bound (a drift the divergence bound misses)"),
    Status("diverged", 3, 2, "a plant state beyond its divergence bound, or a non-finite value: the run stopped"),
    Status("singular", 5, 3, "a physical plant's chain form became singular (g = 0): the run stopped"),
    Status("failed", 2, 4, "the run could not be made (a drawn value the scenario refuses)"),
)
_BY_NAME = {s.name: s for s in STATUSES}
OK, LOST, DIVERGED, SINGULAR, FAILED = (s.name for s in STATUSES)


def status(name: str) -> Status:
    """The :class:`Status` named ``name`` (one of :data:`STATUSES`)."""
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown run status {name!r}; allowed: {', '.join(_BY_NAME)}") from None


def worst(names) -> str:
    """The worst of the status names ``names`` (the highest rank; ``ok`` for none)."""
    return max((status(n) for n in names), key=lambda s: s.rank, default=_BY_NAME[OK]).name


def exit_code(names) -> int:
    """The exit code of a command whose runs ended in ``names``: the worst status's (0 when all are ok)."""
    return status(worst(names)).exit_code


def counts(names) -> dict:
    """``{status: how many}`` of ``names``, in the table's order, every status present (0 when none)."""
    names = list(names)
    return {s.name: sum(1 for n in names if n == s.name) for s in STATUSES}


def of_error(exc: BaseException) -> str:
    """The status of a run that raised ``exc``: ``singular``, ``diverged`` (any
    :class:`~dobtsmc.errors.SimulationDiverged`) or ``failed``."""
    from .errors import SimulationDiverged, SimulationSingular

    if isinstance(exc, SimulationSingular):
        return SINGULAR
    if isinstance(exc, SimulationDiverged):
        return DIVERGED
    return FAILED


def tracking_bound(e0: float, r_span: float, band: float, given: float = 0.0) -> float:
    """The tracking bound on ``|e1|``: ``given`` if > 0, else ``TRACKING_FACTOR * max(|e0|, r_span, band)``."""
    if given > 0:
        return float(given)
    return TRACKING_FACTOR * max(abs(float(e0)), float(r_span), float(band))


def tracking_status(t: np.ndarray, e1: np.ndarray, bound: float) -> tuple:
    """``(status, reason)`` of a finished run's tracking error ``e1`` at times ``t`` against ``bound``:
    ``("ok", "")`` or ``("lost tracking", "|e1| = ... > bound ... first at t = ... s")``."""
    a = np.abs(np.asarray(e1, dtype=np.float64))
    bad = ~(a <= bound)  # a NaN is beyond every bound
    if not bad.any():
        return OK, ""
    k = int(np.flatnonzero(bad)[0])
    worst_k = int(np.nanargmax(a)) if np.isfinite(a).any() else k
    return LOST, (
        f"|e1| = {a[k]:.4g} beyond the tracking bound {bound:.4g} first at t = {float(t[k]):.6g} s "
        f"(max |e1| = {a[worst_k]:.4g} at t = {float(t[worst_k]):.6g} s)"
    )
