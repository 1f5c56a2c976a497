"""A starting recipe for a scenario (``dobtsmc tune --init SCENARIO``): ranges around its current
values, a robustness set and an objective to edit."""

from __future__ import annotations

import os

import numpy as np

from ...controllers import registry
from ...scenario import load_scenario
from ..check import controller_keys

__all__ = ["init_recipe"]


def init_recipe(scenario, sets=(), controller: str = "dobtsmc") -> str:
    """A starting recipe (TOML text) for a scenario, with ranges around its current values.

    The values the ranges are around are the scenario's own (a user or physical plant's: the design defaults
    of one bandwidth, :mod:`dobtsmc.controllers.bandwidth`, the values ``dobtsmc design`` starts from).
    Ranges (choices): switching gain, ``T`` and ``L`` each a decade either way (log; ``c``, ``T`` and the gain
    under the controller's own key where the scenario sets one, ``controller.<name>.gain``);
    ``lambda`` scaled 0.5-2; ``c`` as ``(p + omega)^n`` with ``omega`` from a fifth to five
    times ``c_1^(1/n)``; ``alpha_n`` (eq. 37) in [0.5, 0.99] for a law with exponents; with a Kalman
    estimator its bandwidth from a quarter to 1.5 times (a higher one may have no stabilising design).  The robustness set is ``dobtsmc design``'s
    (:func:`dobtsmc.analysis.design.robust_plants`): random plants over ``plant.variance`` (``plant.variation =
    "random"`` and a drawn ``plant.variation_seed``) when a variance is declared, noise seeds when there is
    noise, ``x1(0)`` scaled 0.5-1.5 only when it is not 0 (a scaled 0 is the same run); the objective is the
    95th percentile of the x1 band (abs), with a reference (``[reference]``, docs/tracking.md) of the
    tracking error's band ``e1_band`` (abs).
    """
    import tomli_w

    sc = load_scenario(scenario, sets)
    space = _space(sc, controller)
    # relative to the current folder, where the printed recipe is saved (base is relative to the recipe)
    src = _relative(str(scenario)) if os.path.isfile(str(scenario)) else str(scenario)
    rnd, fixed, samples = _robustness(sc)
    band = "e1_band_abs" if sc.sections.reference.kind != "none" else "x1_band_abs"  # tracking: the error e1 = x1 - r
    rec = {
        "name": f"{sc.name}-tune",
        "description": f"starting recipe for {sc.name} (dobtsmc tune --init)",
        "base": src,
        "controller": controller,
        "trials": 40,
        "seed": 0,
        "sampler": "tpe",
        "space": space,
        "robustness": {"seed": 1, "samples": samples, "random": rnd},
        "objective": {"terms": [{"metric": band, "stat": "quantile", "q": 0.95}], "constraints": []},
    }
    if fixed:
        rec["set"] = fixed
    text = tomli_w.dumps({k: v for k, v in rec.items()})
    head = (
        "# Starting recipe written by `dobtsmc tune --init`; edit the ranges, the set and the objective.\n"
        "# Run: dobtsmc tune THIS.toml --out tune-out   (docs/design.md)\n"
        "# base is relative to this recipe's folder: save it in the current folder, or edit base.\n"
    )
    return head + text


def _space(sc, controller: str) -> list:
    """The search space of :func:`init_recipe` around the scenario's own values (its docstring says the ranges)."""
    d, n = sc.data, sc.plant.n
    L = sc.sections.controller.value("observer.dob.L")  # the shared DOB's, as written
    # the controller's own keys and values: a per-controller table (eha's [controller.dobtsmc] gain) wins
    law = controller_keys(d, controller)
    (c_key, c), (t_key, T), (g_key, gain) = law["c"], law["T"], law["gain"]
    omega = abs(float(c[0])) ** (1.0 / n)
    space = [
        {"key": g_key, "low": gain / 10, "high": gain * 10, "log": True},
        {"key": t_key, "low": T / 10, "high": T * 10, "log": True},
        {"key": c_key, "kind": "pole", "low": omega / 5, "high": omega * 5, "log": True},
    ]
    if "alpha" in registry.reads(controller):  # a terminal surface: its exponents by eq. (37)
        space.append({"key": law["alpha"][0], "kind": "alpha", "low": 0.5, "high": 0.99})
    if registry.kind(controller).observer == "dob":  # its DOB's L and lambda too
        space += [
            {"key": "observer.dob.L", "low": L / 10, "high": L * 10, "log": True},
            {"key": "observer.dob.lambda", "kind": "scale", "low": 0.5, "high": 2.0, "log": True},
        ]
    spec = sc.spec(controller)
    if spec.kf_gain is not None and float(spec.kalman_bw) > 0:
        kb = float(spec.kalman_bw)
        space.append({"key": "observer.kalman.bandwidth", "low": kb / 4, "high": kb * 1.5, "log": True})
    return space


def _robustness(sc) -> tuple:
    """``(random entries, fixed sets, samples)`` of the starting recipe's robustness set (see :func:`init_recipe`):
    ``design.robust_samples`` plants (8 when a variance is declared), at least 20 draws when only noise or
    ``x1(0)`` vary, 1 run when nothing does."""
    from ..design import robust_plants

    rnd, fixed = [], {}
    plants = len(robust_plants(sc.sections)) - 1
    if plants:
        fixed["plant"] = {"variation": "random"}
        rnd.append({"key": "plant.variation_seed", "distribution": "uniform", "low": 0, "high": 2**31 - 1,
                    "integer": True})  # fmt: skip
    if np.any(sc.noise_std > 0):
        rnd.append({"key": "noise.seed", "distribution": "uniform", "low": 0, "high": 2**31 - 1, "integer": True})
    if float(sc.x0[0]) != 0:
        rnd.append({"key": "plant.x0[0]", "distribution": "uniform", "low": 0.5, "high": 1.5, "apply": "scale"})
    samples = max(plants, 20 if len(rnd) > bool(plants) else 0) or 1
    return rnd, fixed, samples


def _relative(path: str) -> str:
    """``path`` relative to the current folder (absolute if that cannot be, e.g. another drive)."""
    try:
        return os.path.relpath(path)
    except ValueError:  # pragma: no cover - Windows, another drive
        return os.path.abspath(path)
