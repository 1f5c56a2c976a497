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

__all__ = [
    "ALPHAS",
    "BANDWIDTH_FACTORS",
    "COMPENSATE_KEYS",
    "GAIN_ITERATIONS",
    "GAIN_TOLERANCE",
    "KALMAN_FACTORS",
    "NEIGHBOUR",
    "T_FACTORS",
    "Candidate",
    "candidates",
    "describe",
    "neighbours_worst",
    "propose",
    "variants",
]

BANDWIDTH_FACTORS = (0.5, 0.7, 1.0, 1.4)  # choice: w0 x these, when no bandwidth or settle time is wished
# choice: alpha_n tried beside the sampling rule's (0.8 lost tracking on the motor: docs/design.md)
ALPHAS = (0.83, 0.9)
# choice: T = w x these (eq. 22's filter); the first for every candidate, the others for the best
T_FACTORS = (0.01, 0.1)
KALMAN_FACTORS = (0.5, 0.25)  # choice: the Kalman estimator's bandwidth = w x these (design_values: w / 2)
COMPENSATE_KEYS = ("controller.compensate_matched", "controller.dobtsmc.compensate_matched")
GAIN_ITERATIONS = 3  # gain <- GAIN_MARGIN x (rho + T phi) of its own run, from the formula's gain
GAIN_TOLERANCE = 0.05  # the fixed point is reached when the gain moves less than this (relative)
# choice: a finalist is judged also with its gain and the Kalman estimator's bandwidth this much off either way (on
# the motor the window error moved 1.8 -> 8.7 mrad with the estimator's bandwidth 20 % lower: a rough optimum)
NEIGHBOUR = 0.1
ROBUST_TRIED = 4  # the best candidates on the scenario's plant judged over the robustness set
CONTROLLERS = ("dobtsmc", "tsmc", "esosmc")


@dataclass
class Candidate:
    """One design: its bandwidth ``omega``, ``alpha_n``, ``T`` over ``omega``, the estimator's bandwidth over
    ``omega`` and eq. (32)'s matched compensation, its scenario keys ``values``, the DOBTSMC window error on the
    scenario's plant ``score`` (inf when a run is not acceptable), its ``rows``."""

    omega: float
    alpha_n: float
    t_factor: float
    values: dict
    floor: float = 0.0
    score: float = math.inf
    rows: list = field(default_factory=list)
    why: str = ""
    robust: float = math.inf  # the worst DOBTSMC window over the robustness set and the neighbours (when judged)
    neighbours: float = math.nan  # the worst DOBTSMC window with its gain or estimator NEIGHBOUR off (when judged)
    kalman_factor: float = KALMAN_FACTORS[0]  # the Kalman estimator's bandwidth over omega
    compensate: bool = False  # DOBTSMC subtracts eq. (32)'s estimate of d_n (controller.dobtsmc.compensate_matched)


def candidates(inp: dict, wished: bool, kinds=((KALMAN_FACTORS[0], False),), t_factors=T_FACTORS[:1]) -> list:
    """``[(omega, alpha_n, T factor, Kalman factor, compensate)]``: the wished bandwidth alone or
    :data:`BANDWIDTH_FACTORS` around the plant's (at most the sampling limit), each with the rule's ``alpha_n`` and
    :data:`ALPHAS`, each ``t_factors`` and each of the estimator ``kinds`` (:func:`variants`)."""
    n, Ts, w0 = inp["n"], inp["dt"], inp["omega"]
    ws = [w0] if wished else sorted({min(w0 * f, bw.sampling_limit(Ts)) for f in BANDWIDTH_FACTORS})
    out = []
    for w in ws:
        for a in sorted({round(bw.alpha_rule(w, Ts, n), 6), *ALPHAS}):
            for tf in t_factors:
                out += [(float(w), float(a), float(tf), float(kf), bool(comp)) for kf, comp in kinds]
    return out


def variants(sc, sets) -> list:
    """``[(Kalman factor, compensate)]`` a design tries: the Kalman estimator's bandwidth at w x each of
    :data:`KALMAN_FACTORS` (when the scenario runs the estimator) and DOBTSMC with and without eq. (32)'s matched
    compensation (a state-feedback DOBTSMC); a key the user pins (``--set``) is not varied."""
    pinned = {k for k, _ in sets}
    spec = sc.spec("dobtsmc") if "dobtsmc" in sc.controllers else None
    varied = spec is not None and spec.kalman and "observer.kalman.bandwidth" not in pinned
    kfs = KALMAN_FACTORS if varied else KALMAN_FACTORS[:1]
    free = spec is not None and not spec.output_feedback and not pinned.intersection(COMPENSATE_KEYS)
    comps = (False, True) if free else (False,)
    return [(kf, comp) for comp in comps for kf in kfs]


def values_of(
    data: dict, omega: float, alpha_n: float, t_factor: float, kalman_factor: float = 0.5, compensate: bool = False
) -> dict:
    """The design keys of one candidate: :func:`~dobtsmc.scenario.defaults.design_defaults` at ``omega`` with
    eq. (37)'s exponents from ``alpha_n``, ``T = t_factor omega``, the Kalman estimator's bandwidth
    ``kalman_factor omega`` and, with ``compensate``, DOBTSMC's eq. (32) matched compensation."""
    from ...controllers.spec import alpha_eq37
    from ...scenario.defaults import design_defaults

    vals = design_defaults(data, omega)
    vals["controller.alpha"] = [float(a) for a in alpha_eq37(alpha_n, len(vals["controller.c"]))]
    vals["controller.T"] = float(t_factor * omega)
    vals["observer.kalman.bandwidth"] = float(kalman_factor * omega)
    if compensate:
        vals["controller.dobtsmc.compensate_matched"] = True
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
        old, new = cand.values["controller.gain"], max(float(bw.GAIN_MARGIN * row.need), cand.floor)
        cand.values["controller.gain"] = new
        if abs(new - old) <= GAIN_TOLERANCE * old:
            break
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


def neighbours_worst(source, sets, cand: Candidate) -> float:
    """The worst DOBTSMC window error on the scenario's plant with ``cand``'s gain, and its Kalman estimator's
    bandwidth when one runs, :data:`NEIGHBOUR` off either way (a key the user pins stays): inf when one of those
    runs is not acceptable."""
    from .runs import acceptable, run_row

    pinned = {k for k, _ in sets}
    spec = load(source, sets, cand.values).spec("dobtsmc")
    keys = ["controller.gain"] + (["observer.kalman.bandwidth"] if spec.kalman else [])
    keys = [k for k in keys if k not in pinned]
    worst = 0.0
    for key in keys:
        for f in (1.0 - NEIGHBOUR, 1.0 + NEIGHBOUR):
            vals = dict(cand.values)
            vals[key] = float(vals[key]) * f
            try:
                row = run_row(load(source, sets, vals), "dobtsmc")
            except (ConfigError, np.linalg.LinAlgError):
                return math.inf
            worst = max(worst, row.window if acceptable(row) else math.inf)
    return worst


def _try(source, sets, data: dict, inp: dict, grid: list, log=None) -> list:
    out = []
    for omega, a, tf, kf, comp in grid:
        vals = values_of(data, omega, a, tf, kf, comp)
        cand = Candidate(
            omega, a, tf, vals, bw.gain_floor(inp["X"], omega, inp["n"]), kalman_factor=kf, compensate=comp
        )
        out.append(fix_gain(source, sets, cand))
        if log:
            log(f"  {describe(cand)}: window max |e1| = {cand.score:.4g}")
    return out


def describe(cand: Candidate) -> str:
    """One candidate in words (the log's and design.md's)."""
    return (
        f"w = {cand.omega:.4g} rad/s, alpha_n = {cand.alpha_n:.3g}, T = {cand.t_factor:g} w, Kalman "
        f"{cand.kalman_factor:g} w{', eq. (32) compensation' if cand.compensate else ''}"
    )


def propose(source, sets, data: dict, inp: dict, plants: list, wished: bool, log=None, kinds=None) -> tuple:
    """``(chosen Candidate, its verification rows, every candidate tried)``: the candidates (every bandwidth,
    exponent and estimator kind at the first of :data:`T_FACTORS`, the best :data:`ROBUST_TRIED` again at the
    others) by their DOBTSMC window error on the scenario's plant; the best :data:`ROBUST_TRIED` judged by their
    worst DOBTSMC window over the robustness set (:func:`robust_gain`) and their neighbours
    (:func:`neighbours_worst`), the best of those verified for all three controllers."""
    kinds = kinds or ((KALMAN_FACTORS[0], False),)
    tried = _try(source, sets, data, inp, candidates(inp, wished, kinds), log)
    best = [c for c in sorted(tried, key=lambda c: c.score) if math.isfinite(c.score)][:ROBUST_TRIED]
    again = [(c.omega, c.alpha_n, tf, c.kalman_factor, c.compensate) for c in best for tf in T_FACTORS[1:]]
    tried += _try(source, sets, data, inp, again, log)
    order = sorted(tried, key=lambda c: c.score)
    finalists = [c for c in order if math.isfinite(c.score)][:ROBUST_TRIED] or order[:1]
    judged = []
    for cand in finalists:
        chosen, rows = robust_gain(source, sets, cand, plants) if len(plants) > 1 else (cand, [])
        cand.neighbours = chosen.neighbours = neighbours_worst(source, sets, chosen)
        cand.robust = chosen.robust = max(worst_window(rows) if rows else cand.score, cand.neighbours)
        judged.append((cand.robust, chosen))
        if log:
            log(
                f"  judged {describe(cand)}: worst window {cand.robust:.4g} (robustness set and the gain or "
                f"estimator {NEIGHBOUR:.0%} off: {cand.neighbours:.4g})"
            )
    best = min(judged, key=lambda jc: jc[0])[1]
    return best, verify(source, sets, best, plants), tried
