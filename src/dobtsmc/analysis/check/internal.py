"""The internal dynamics of a physical plant file: what its chain form leaves out, and whether inverting it is safe.

A physical plant of ``N`` states whose relative degree is ``r < N`` has ``N - r`` internal states that the
chain form of eq. (33) does not contain (the EHA's pressure level: 4 states, ``r = 3``); the controller acts
on the chain alone, the simulation integrates them with the rest.  Their zero dynamics, linearised at the
equilibrium with ``y`` held at the reference's ``r(0)`` (:func:`dobtsmc.plants.physical.zero_dynamics`), decide
whether exact inversion (what sliding mode on eq. 33 does) can work: an eigenvalue with
``Re(lambda) > 1e-9 |lambda|max`` fails (non-minimum phase: the internal states diverge), a zero at 0 is a
warning (``marginal``: an integrator, as the EHA's pressure level with friction and leakage as disturbances).
"""

from __future__ import annotations

import numpy as np

from ...expr import value_at
from .report import FAIL, INFO, PASS, WARN, CheckItem

__all__ = ["internal_item", "held_output"]

_STATUS = {"none": INFO, "ok": PASS, "marginal": WARN, "fail": FAIL, "unresolved": WARN}


def held_output(sc) -> float:
    """The output the zero dynamics hold: the reference at ``t = 0`` (``r(0)``; a prefiltered reference's command
    then, a steps reference's 0 before its first step; a table's r(0); regulation: 0)."""
    ref = sc.sections.reference
    if ref.kind == "expression":
        return float(value_at(sc.reference[0], 0.0))
    if ref.kind == "steps":
        return float(next((v for t, v in ref.steps if t <= 0.0), 0.0))
    if ref.prefiltered:  # a profile or a filtered expression: its command at t = 0
        from ...controllers.prefilter import commands_at

        return float(commands_at(ref, np.array([0.0]))[0])
    if ref.kind == "table":
        return float(ref.table_data.at(np.array([0.0]))[0][0])
    return 0.0


def internal_item(sc) -> "CheckItem | None":
    """The internal dynamics of a physical plant file's scenario ``sc`` (``None`` for any other plant): INFO with
    none (``r = N``), else the zero dynamics' eigenvalues with the verdict (PASS, WARN marginal or unresolved, FAIL)."""
    if not sc.plant.derived:
        return None
    from ...plants.physical import zero_dynamics
    from ...plants.physical.model import chain_of

    chain = chain_of(sc.plant)
    n, r = chain.n_states, chain.r
    y = held_output(sc)
    zd = zero_dynamics(chain, sc.pn, y, sc.x0)
    measured = {
        "states": n,
        "relative_degree": r,
        "internal_states": n - r,
        "status": zd.status,
        "eigenvalues": [[v.real, v.imag] for v in zd.eigenvalues],
        "held_output": y,
    }
    if zd.status == "none":
        text = f"r = {r} = the number of states: no internal dynamics (the chain form is the whole plant)"
    else:
        text = (
            f"{n - r} internal state{'s' * (n - r > 1)} (N = {n} states, relative degree r = {r}), simulated with the "
            f"rest; {zd.message}"
        )
    suggestion = ""
    if zd.status == "fail":
        suggestion = "choose another output (one the input reaches with no unstable zero) or a design that does not invert the plant"
    elif zd.status == "marginal":
        suggestion = "the internal state drifts under a constant disturbance (an integrator): watch it in the record"
    return CheckItem("internal_dynamics", _STATUS[zd.status], text, measured, suggestion=suggestion)
