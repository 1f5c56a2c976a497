"""The paper's conditions against the bounds measured on the run: Assumption 1 (eq. 2), Assumption 2
(the DOB's Lipschitz constant ``L``, eqs. 15 / 35) and the switching gain of eq. (7) / (23)."""

from __future__ import annotations

import math

from . import suggestions as suggest
from .bounds import REF_HELD, fd_derivative, sup
from .report import FAIL, INFO, PASS, WARN, CheckItem

__all__ = ["COARSE", "assumption1_item", "assumption2_item", "gain_item"]

COARSE = 10  # choice: the derivative is also measured at 10x the recorded spacing (smoothness test)


def assumption1_item(bounds: dict) -> CheckItem:
    """Assumption 1 (eq. 2): the measured phi_i, rho_i of every channel (information)."""
    parts = [f"{k}: phi = {v['phi']:.4g}, rho = {v['rho']:.4g}" for k, v in bounds.items()]
    return CheckItem(
        "assumption1",
        INFO,
        "measured sup|d_i| = phi_i, sup|d_i'| = rho_i (eq. 2): " + "; ".join(parts),
        {"bounds": bounds},
    )


def assumption2_item(result, scenario, spec) -> CheckItem:
    """Assumption 2: ``|d_i^(N-1)| <= L`` (N = n + 1 observer states, eq. 34) for each observed channel."""
    N = scenario.plant.n + 1
    labels = scenario.plant.disturbance_labels()
    jumps = [float(t) for t in scenario.switch_on if t > 0]
    meas, worst, parts = {"L": spec.dob_L, "order": N - 1}, math.inf, []
    for i in spec.channels:
        lab = labels[i]
        fine = sup(fd_derivative(result.t, result[lab], N - 1, jumps))
        coarse = sup(fd_derivative(result.t[::COARSE], result[lab][::COARSE], N - 1, jumps))
        meas[lab], meas[f"{lab}_at_{COARSE}h"] = fine, coarse
        m = spec.dob_L / fine - 1.0 if fine > 0 else math.inf
        worst = min(worst, m)
        parts.append(f"sup|{lab}^({N - 1})| = {fine:.4g}")
        if fine > 2.0 * coarse:  # a smooth signal gives about the same sup at h and 10 h
            parts[-1] += (
                f" (at {COARSE}x the spacing {coarse:.3g}: the value depends on the spacing, the "
                f"sampled {lab} is not {N - 1} times differentiable here, e.g. steps of the held u)"
            )
    txt = f"observer.dob.L = {spec.dob_L:.4g} against {', '.join(parts)} (margin L/measured - 1 = {worst:.3g})"
    if worst >= 0:
        return CheckItem("assumption2", PASS, txt, meas, worst)
    need = max(meas[labels[i]] for i in spec.channels)
    return CheckItem(
        "assumption2",
        FAIL,
        txt + ": L does not bound the derivative",
        meas,
        worst,
        suggest.dob_L(need),
    )


def gain_item(bounds: dict, scenario, spec) -> CheckItem:
    """Eq. (7) / (23): ``gain = rho_n + k_T + eta`` with ``k_T >= T phi_n``, ``eta > 0``."""
    lab = scenario.plant.disturbance_labels()[-1]  # the matched disturbance d_n
    held = bounds.get(REF_HELD, {"phi": 0.0, "rho": 0.0})  # a reference's held r^(n) (reference_bounds)
    phi, rho = bounds[lab]["phi"] + held["phi"], bounds[lab]["rho"] + held["rho"]
    n = scenario.plant.n
    if REF_HELD in bounds:  # u_eq carries r^(n) (sup |r^(n)| = r_n); held over a sample it leaves the rest
        lab += f" + the held r^({n}) of the reference (|r^({n})| <= {held['r_n']:.4g} in u_eq)"
    need = rho + spec.T * phi
    margin = spec.gain / need - 1.0 if need > 0 else math.inf
    meas = {"gain": spec.gain, "T": spec.T, "phi": phi, "rho": rho, "required": need, "matched": lab}
    if REF_HELD in bounds:
        meas["reference"] = dict(held)
    txt = (
        f"controller gain = {spec.gain:.4g} against rho + T phi = {rho:.4g} + {spec.T:.4g} x {phi:.4g} = "
        f"{need:.4g} of {lab} (eq. 7 / 23; margin gain/required - 1 = {margin:.3g})"
    )
    if margin > 0:
        return CheckItem("switching_gain", PASS, txt, meas, margin)
    paper = bounds[scenario.plant.disturbance_labels()[-1]]  # d_n alone: the paper's condition
    if REF_HELD in bounds and spec.gain > paper["rho"] + spec.T * paper["phi"]:  # (a choice: warn, not fail)
        return CheckItem(
            "switching_gain",
            WARN,
            txt
            + f": only the reference's held r^({n}) breaks it (d_n alone needs {paper['rho'] + spec.T * paper['phi']:.4g},"
            f" which the gain meets); that residual is at most Ts sup|r^({n + 1})| = {held['phi']:.3g}, reset to 0"
            " at every sample",
            meas,
            margin,
            suggest.gain_or_reference(need),
        )
    return CheckItem(
        "switching_gain",
        FAIL,
        txt + ": eta = gain - rho - k_T would not be > 0",
        meas,
        margin,
        suggest.gain(need),
    )
