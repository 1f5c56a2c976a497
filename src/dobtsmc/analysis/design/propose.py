"""The proposal: candidate designs around the plant's bandwidth, each one's switching gain raised to its own
true-state bound (a fixed point: the gain moves the bound), the best by the DOBTSMC window error, verified over
the robustness set for all three controllers (:func:`propose`)."""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace

import numpy as np

from ...controllers import bandwidth as bw
from ...errors import ConfigError
from .runs import Row

__all__ = ["ALPHAS", "BANDWIDTH_FACTORS", "GAIN_ITERATIONS", "T_FACTORS", "Candidate", "candidates", "propose"]

BANDWIDTH_FACTORS = (0.5, 0.7, 1.0, 1.4)  # choice: w0 x these, when no bandwidth or settle time is wished
ALPHAS = (0.8, 0.9)  # choice: alpha_n tried beside the sampling rule's (bandwidth.alpha_rule)
T_FACTORS = (0.01, 0.1)  # choice: T = w x these (eq. 22's filter; bandwidth.design_values takes 0.01)
GAIN_ITERATIONS = 3  # gain <- GAIN_MARGIN x (rho + T phi) of its own run, from the formula's gain
ROBUST_TRIED = 4  # the best candidates on the scenario's plant judged over the robustness set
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
    robust: float = math.inf  # the worst DOBTSMC window over the robustness set (when judged)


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


def verify(source, sets, cand: Candidate, plants: list, controllers=CONTROLLERS) -> list:
    """``controllers`` on every plant of the robustness set: the rows (:class:`.runs.Row`)."""
    from .runs import run_row

    rows = []
    for label, plant_sets in plants:
        try:
            sc = load(source, sets, cand.values, plant_sets)
        except (ConfigError, np.linalg.LinAlgError) as exc:
            rows += [Row(label, c, "failed", str(exc), math.inf, math.nan, math.nan) for c in controllers]
            continue
        rows += [run_row(sc, c, label) for c in controllers if c in sc.controllers]
    return rows


def worst_window(rows: list) -> float:
    """The largest DOBTSMC window error of ``rows`` (inf when one is not acceptable)."""
    from .runs import acceptable

    dob = [r for r in rows if r.controller == "dobtsmc"]
    if not dob or not all(acceptable(r) for r in dob):
        return math.inf
    return max(r.window for r in dob)


def robust_gain(source, sets, cand: Candidate, plants: list) -> tuple:
    """``(candidate, DOBTSMC rows)`` over the robustness set: the gain raised to ``GAIN_MARGIN x`` the set's largest
    true-state bound when that is not worse there (the sampled bound grows with the gain on a plant off its
    model: raising it can make it worse), else as it was."""
    rows = verify(source, sets, cand, plants, ("dobtsmc",))
    need = max((r.need for r in rows if math.isfinite(r.need)), default=0.0)
    if "controller.gain" in {k for k, _ in sets} or need < cand.values["controller.gain"]:
        return cand, rows
    trial = replace(cand, values=dict(cand.values))
    trial.values["controller.gain"] = max(float(bw.GAIN_MARGIN * need), cand.floor)
    rows2 = verify(source, sets, trial, plants, ("dobtsmc",))
    return (trial, rows2) if worst_window(rows2) <= worst_window(rows) else (cand, rows)


def propose(source, sets, data: dict, inp: dict, plants: list, wished: bool, log=None) -> tuple:
    """``(chosen Candidate, its verification rows, every candidate tried)``: the candidates by their DOBTSMC
    window error on the scenario's plant; the best :data:`ROBUST_TRIED` of them judged by their worst DOBTSMC
    window over the robustness set (:func:`robust_gain`), the best of those verified for all three controllers."""
    tried = []
    for omega, a, tf in candidates(inp, wished):
        vals = values_of(data, omega, a, tf)
        cand = Candidate(omega, a, tf, vals, bw.gain_floor(inp["X"], omega, inp["n"]))
        tried.append(fix_gain(source, sets, cand))
        if log:
            log(f"  w = {omega:.4g} rad/s, alpha_n = {a:.3g}, T = {tf:g} w: window max |e1| = {cand.score:.4g}")
    order = sorted(tried, key=lambda c: c.score)
    finalists = [c for c in order if math.isfinite(c.score)][:ROBUST_TRIED] or order[:1]
    judged = []
    for cand in finalists:
        chosen, rows = robust_gain(source, sets, cand, plants) if len(plants) > 1 else (cand, [])
        cand.robust = worst_window(rows) if rows else cand.score
        judged.append((cand.robust, chosen))
        if log and len(plants) > 1:
            log(
                f"  robustness set of w = {cand.omega:.4g}, alpha_n = {cand.alpha_n:.3g}: worst window {cand.robust:.4g}"
            )
    best = min(judged, key=lambda jc: jc[0])[1]
    return best, verify(source, sets, best, plants), tried
