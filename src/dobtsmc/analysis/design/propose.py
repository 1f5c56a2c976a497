"""The proposal: candidate designs around the plant's bandwidth, each one's switching gain raised to its own
true-state bound (a fixed point: the gain moves the bound), the best by the DOBTSMC window error, verified over
the robustness set for all three controllers (:func:`propose`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field

import numpy as np

from ...controllers import bandwidth as bw
from ...errors import ConfigError

__all__ = ["ALPHAS", "BANDWIDTH_FACTORS", "GAIN_ITERATIONS", "T_FACTORS", "Candidate", "candidates", "propose"]

BANDWIDTH_FACTORS = (0.5, 0.7, 1.0, 1.4)  # choice: w0 x these, when no bandwidth or settle time is wished
ALPHAS = (0.8, 0.9)  # choice: alpha_n tried beside the sampling rule's (bandwidth.alpha_rule)
T_FACTORS = (0.01, 0.1)  # choice: T = w x these (eq. 22's filter; bandwidth.design_values takes 0.01)
GAIN_ITERATIONS = 3  # gain <- GAIN_MARGIN x (rho + T phi) of its own run, from the formula's gain
CONTROLLERS = ("dobtsmc", "tsmc", "esosmc")


@dataclass
class Candidate:
    """One design: its bandwidth ``omega``, ``alpha_n``, ``T`` over ``omega``, its scenario keys ``values``, the
    DOBTSMC window error on the scenario's plant ``score`` (inf when a run is not acceptable), its ``rows``."""

    omega: float
    alpha_n: float
    t_factor: float
    values: dict
    floor: float = 0.0
    score: float = math.inf
    rows: list = field(default_factory=list)
    why: str = ""


def candidates(inp: dict, wished: bool) -> list:
    """``[(omega, alpha_n, T factor)]``: the wished bandwidth alone or :data:`BANDWIDTH_FACTORS` around the
    plant's (at most the sampling limit), each with the rule's ``alpha_n`` and :data:`ALPHAS`, and
    :data:`T_FACTORS`."""
    n, Ts, w0 = inp["n"], inp["dt"], inp["omega"]
    ws = [w0] if wished else sorted({min(w0 * f, bw.sampling_limit(Ts)) for f in BANDWIDTH_FACTORS})
    out = []
    for w in ws:
        for a in sorted({round(bw.alpha_rule(w, Ts, n), 6), *ALPHAS}):
            for tf in T_FACTORS:
                out.append((float(w), float(a), float(tf)))
    return out


def values_of(data: dict, omega: float, alpha_n: float, t_factor: float) -> dict:
    """The design keys of one candidate: :func:`~dobtsmc.scenario.defaults.design_defaults` at ``omega`` with
    eq. (37)'s exponents from ``alpha_n`` and ``T = t_factor omega``."""
    from ...controllers.spec import alpha_eq37
    from ...scenario.defaults import design_defaults

    vals = design_defaults(data, omega)
    vals["controller.alpha"] = [float(a) for a in alpha_eq37(alpha_n, len(vals["controller.c"]))]
    vals["controller.T"] = float(t_factor * omega)
    return vals


def load(source, sets, values: dict, plant_sets=()):
    """The scenario of ``source`` with ``values`` (the user's ``sets`` win) and a robustness plant's sets."""
    from ...scenario import load_scenario

    pinned = {k for k, _ in sets}
    return load_scenario(source, [(k, v) for k, v in values.items() if k not in pinned] + list(sets) + list(plant_sets))


def fix_gain(source, sets, cand: Candidate) -> Candidate:
    """Raise ``cand``'s gain to ``GAIN_MARGIN x`` its own run's true-state bound, :data:`GAIN_ITERATIONS` times;
    its score the DOBTSMC window error of the last run (inf when a run is not acceptable)."""
    try:
        return _fix_gain(source, sets, cand)
    except (ConfigError, np.linalg.LinAlgError) as exc:  # e.g. a Kalman design without a stabilising solution
        cand.score, cand.why = math.inf, f"refused: {exc}"
        return cand


def _fix_gain(source, sets, cand: Candidate) -> Candidate:
    from .runs import acceptable, run_row

    row = None
    for _ in range(GAIN_ITERATIONS):
        sc = load(source, sets, cand.values)
        row = run_row(sc, "dobtsmc")
        if not acceptable(row) or not math.isfinite(row.need):
            cand.score, cand.rows, cand.why = math.inf, [row], row.reason or f"sign_agreement {row.sign:.3g}"
            return cand
        if "controller.gain" in {k for k, _ in sets}:
            break
        cand.values["controller.gain"] = max(float(bw.GAIN_MARGIN * row.need), cand.floor)
    sc = load(source, sets, cand.values)
    row = run_row(sc, "dobtsmc")
    cand.rows = [row]
    cand.score = row.window if acceptable(row) and row.need < cand.values["controller.gain"] else math.inf
    if not math.isfinite(cand.score):
        cand.why = row.reason or f"gain {cand.values['controller.gain']:.4g} below its bound {row.need:.4g}"
    return cand


def verify(source, sets, cand: Candidate, plants: list) -> list:
    """Every controller on every plant of the robustness set: the rows (:class:`.runs.Row`)."""
    from .runs import run_row

    rows = []
    for label, plant_sets in plants:
        sc = load(source, sets, cand.values, plant_sets)
        rows += [run_row(sc, c, label) for c in CONTROLLERS if c in sc.controllers]
    return rows


def propose(source, sets, data: dict, inp: dict, plants: list, wished: bool, log=None) -> tuple:
    """``(chosen Candidate, its verification rows, every candidate tried)``: the candidates by score, the first
    whose verification over ``plants`` is acceptable for every controller after its gain is raised to cover the
    largest DOBTSMC bound of the set (at most three verified; the best tried when none holds)."""
    from .runs import acceptable

    tried = []
    for omega, a, tf in candidates(inp, wished):
        vals = values_of(data, omega, a, tf)
        cand = Candidate(omega, a, tf, vals, bw.gain_floor(inp["X"], omega, inp["n"]))
        tried.append(fix_gain(source, sets, cand))
        if log:
            log(f"  w = {omega:.4g} rad/s, alpha_n = {a:.3g}, T = {tf:g} w: window max |e1| = {cand.score:.4g}")
    order = sorted(tried, key=lambda c: c.score)
    pinned = {k for k, _ in sets}
    best = None
    for cand in [c for c in order if math.isfinite(c.score)][:3]:
        rows = verify(source, sets, cand, plants)
        need = max((r.need for r in rows if r.controller == "dobtsmc" and math.isfinite(r.need)), default=0.0)
        if "controller.gain" not in pinned and need >= cand.values["controller.gain"]:
            cand.values["controller.gain"] = max(float(bw.GAIN_MARGIN * need), cand.floor)
            rows = verify(source, sets, cand, plants)
        if best is None:
            best = (cand, rows)
        if all(acceptable(r) for r in rows):
            return cand, rows, tried
    if best is None:
        cand = order[0]
        return cand, verify(source, sets, cand, plants), tried
    return best[0], best[1], tried
