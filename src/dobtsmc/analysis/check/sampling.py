"""The sampling period against the fastest rates of the design (the surface's, every observer's and filter's
the controller runs) and the integration step against the plant's own fastest pole."""

from __future__ import annotations

import math

import numpy as np

from ...controllers import registry
from ...controllers.bandwidth import SUBSTEP_TARGET, substeps_for
from .report import FAIL, PASS, WARN, CheckItem

__all__ = ["RK4_EDGE", "SAMPLING_FAIL", "SAMPLING_PASS", "design_rates", "integration_item", "sampling_item"]

SAMPLING_PASS = 0.1  # choice: Ts * rate <= 0.1 passes (sample at least 10x faster than the fastest rate)
SAMPLING_FAIL = 1.0  # choice: Ts * rate > 1 fails (RK4 / Euler stability edges are 2.8 / 2); between: warn
RK4_EDGE = 2.78  # |lambda| h beyond which one classical RK4 step is unstable on a real pole (2.785)
ALONG = 50  # states of the run at which the plant's Jacobian is also evaluated


def design_rates(spec, n: int) -> dict:
    """``{name: rate (1/s)}`` of everything the controller runs at the sampling: the surface (``|roots|`` of
    ``c``), the channel DOB (eq. 35), eq. (32)'s second DOB (``compensate_matched``), the ESO (eq. 39), the
    Kalman estimator's bandwidth and the command prefilter."""
    c = list(spec.c)
    rates = {"surface |root|max": float(np.abs(np.roots([1.0] + list(reversed(c)))).max())}
    observer = registry.kind(spec.kind).observer
    if observer == "dob":
        N = n + 1
        rates["observer lambda_1 L^(1/N)"] = float(spec.dob_lambda[0] * spec.dob_L ** (1.0 / N))  # eq. (35), j = 1
        rates["observer max mu_j"] = float(max(spec.dob_mu))
        if spec.compensate:  # eq. (32)'s matched observer, three states
            rates["eq. (32) DOB lambda_1 L^(1/3)"] = float(spec.dob2_lambda[0] * spec.dob2_L ** (1.0 / 3.0))
            rates["eq. (32) DOB max mu_j"] = float(max(spec.dob2_mu))
    elif observer == "eso":
        rates["ESO sqrt(a2 b)"] = float(math.sqrt(spec.eso_a2 * spec.eso_b))
        rates["ESO a1"] = float(spec.eso_a1)
    if spec.kf_gain is not None and len(spec.kf_meas) and float(spec.kalman_bw) > 0:
        rates["Kalman bandwidth"] = float(spec.kalman_bw)
    if spec.prefilter and float(spec.ref_bandwidth) > 0:
        rates["prefilter bandwidth"] = float(spec.ref_bandwidth)
    return rates


def sampling_item(scenario, spec, c: list) -> CheckItem:
    """Ts against the fastest rate of :func:`design_rates` (a choice: pass <= 0.1, fail > 1)."""
    Ts = scenario.dt
    rates = design_rates(spec, scenario.plant.n)
    rates["surface |root|max"] = float(np.abs(np.roots([1.0] + list(reversed(c)))).max())
    name, rate = max(rates.items(), key=lambda kv: kv[1])
    prod = Ts * rate
    meas = {"Ts": Ts, "rates": rates, "fastest": name, "Ts_x_rate": prod}
    txt = (
        f"sim.dt = Ts = {Ts:.4g} s; fastest rate {rate:.4g} 1/s ({name}): Ts x rate = {prod:.3g} "
        f"(pass <= {SAMPLING_PASS}, fail > {SAMPLING_FAIL})"
    )
    margin = SAMPLING_PASS / prod - 1.0 if prod > 0 else math.inf
    if prod <= SAMPLING_PASS:
        return CheckItem("sampling", PASS, txt, meas, margin)
    t_end = float(scenario.t_end)
    dt = t_end / math.ceil(t_end * rate / SAMPLING_PASS - 1e-9)  # Ts x rate <= the pass limit, t_end whole samples
    sug = f"sim.dt = {dt:.6g}  (Ts x rate = {dt * rate:.3g}; a whole number of samples in sim.t_end)"
    return CheckItem("sampling", WARN if prod <= SAMPLING_FAIL else FAIL, txt, meas, margin, sug, [("sim.dt", dt)])


def plant_pole(scenario, states=None) -> tuple:
    """``(max |eigenvalue|, where)`` of the nominal model's Jacobian at ``x0`` and at up to :data:`ALONG`
    canonical ``states`` of a run (rows)."""
    from ...scenario.defaults import jacobian_rates

    pts = [("x0", None)]
    if states is not None and len(states):
        idx = np.unique(np.linspace(0, len(states) - 1, min(ALONG, len(states))).astype(int))
        pts += [(f"the run's sample {int(k)}", states[k]) for k in idx]
    best = (0.0, "x0")
    rates = jacobian_rates(scenario, [p for _, p in pts])
    for (label, _), r in zip(pts, rates):
        if math.isfinite(r) and r > best[0]:
            best = (float(r), label)
    return best


def integration_item(scenario, states=None) -> CheckItem:
    """One RK4 step ``h = sim.dt / sim.substeps`` against the plant's fastest pole ``|lambda|`` (the nominal
    model's Jacobian at ``x0`` and along the run): pass ``|lambda| h <= 0.5`` (accurate: bandwidth.SUBSTEP_TARGET),
    warn up to :data:`RK4_EDGE` (coarse: the substeps that make it accurate), fail beyond (RK4 unstable)."""
    sub = int(scenario.sections.sim.substeps)
    h = scenario.dt / sub
    lam, where = plant_pole(scenario, states)
    prod = lam * h
    need = substeps_for(lam, scenario.dt)
    meas = {"h": h, "substeps": sub, "fastest_pole": lam, "at": where, "lambda_h": prod, "substeps_needed": need}
    txt = (
        f"RK4 step h = sim.dt / sim.substeps = {h:.4g} s against the plant's fastest pole |lambda| = {lam:.4g} 1/s "
        f"(the nominal model's Jacobian at {where}): |lambda| h = {prod:.3g} (accurate <= {SUBSTEP_TARGET}, "
        f"unstable > {RK4_EDGE})"
    )
    margin = SUBSTEP_TARGET / prod - 1.0 if prod > 0 else math.inf
    if prod <= SUBSTEP_TARGET:
        return CheckItem("integration", PASS, txt, meas, margin)
    sug = f"sim.substeps = {need}  (|lambda| h = {lam * scenario.dt / need:.3g})"
    item = CheckItem("integration", WARN if prod <= RK4_EDGE else FAIL, txt, meas, margin, sug)
    item.sets = [("sim.substeps", need)]
    return item
