"""The sampling period against the fastest rates of the design: the surface's and the observer's."""

from __future__ import annotations

import math

import numpy as np

from ...controllers import registry
from . import suggestions as suggest
from .report import FAIL, PASS, WARN, CheckItem

__all__ = ["SAMPLING_FAIL", "SAMPLING_PASS", "sampling_item"]

SAMPLING_PASS = 0.1  # choice: Ts * rate <= 0.1 passes (sample at least 10x faster than the fastest rate)
SAMPLING_FAIL = 1.0  # choice: Ts * rate > 1 fails (RK4 / Euler stability edges are 2.8 / 2); between: warn


def sampling_item(scenario, spec, c: list) -> CheckItem:
    """Ts against the fastest rates: the surface's (|roots| of c) and the observer's (a choice)."""
    Ts = scenario.dt
    rates = {"surface |root|max": float(np.abs(np.roots([1.0] + list(reversed(c)))).max())}
    observer = registry.kind(spec.kind).observer
    if observer == "dob":
        N = scenario.plant.n + 1
        rates["observer lambda_1 L^(1/N)"] = float(spec.dob_lambda[0] * spec.dob_L ** (1.0 / N))  # eq. (35), j = 1
        rates["observer max mu_j"] = float(max(spec.dob_mu))
    elif observer == "eso":
        rates["ESO sqrt(a2 b)"] = float(math.sqrt(spec.eso_a2 * spec.eso_b))
    name, rate = max(rates.items(), key=lambda kv: kv[1])
    prod = Ts * rate
    meas = {"Ts": Ts, "rates": rates, "fastest": name, "Ts_x_rate": prod}
    txt = (
        f"sim.dt = Ts = {Ts:.4g} s; fastest rate {rate:.4g} 1/s ({name}): Ts x rate = {prod:.3g} "
        f"(pass <= {SAMPLING_PASS}, fail > {SAMPLING_FAIL})"
    )
    margin = SAMPLING_PASS / prod - 1.0 if prod > 0 else math.inf
    sug = suggest.sampling_dt(rate, SAMPLING_PASS)
    if prod <= SAMPLING_PASS:
        return CheckItem("sampling", PASS, txt, meas, margin)
    return CheckItem("sampling", WARN if prod <= SAMPLING_FAIL else FAIL, txt, meas, margin, sug)
