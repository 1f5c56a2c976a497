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

    Ranges (choices): switching gain, ``T`` and ``L`` each a decade either way (log; ``c``, ``T`` and the gain
    under the controller's own key where the scenario sets one, ``controller.<name>.gain``);
    ``lambda`` scaled 0.5-2; ``c`` as ``(p + omega)^n`` with ``omega`` from a fifth to five
    times ``c_1^(1/n)``.  The robustness set draws noise seeds (if there is noise) and
    ``x1(0)`` scaled 0.5-1.5; the objective is the 95th percentile of the x1 band (abs), with a reference
    (``[reference]``, docs/tracking.md) of the tracking error's band ``e1_band`` (abs).
    """
    import tomli_w

    sc = load_scenario(scenario, sets)
    d, n = sc.data, sc.plant.n
    L = sc.sections.controller.value("observer.dob.L")  # the shared DOB's, as written
    # the controller's own keys and values: a per-controller table (eha's [controller.dobtsmc] gain) wins
    law = controller_keys(d, controller)
    (c_key, c), (t_key, T), (g_key, gain) = law["c"], law["T"], law["gain"]
    omega = abs(float(c[0])) ** (1.0 / n)
    # relative to the current folder, where the printed recipe is saved (base is relative to the recipe)
    src = _relative(str(scenario)) if os.path.isfile(str(scenario)) else str(scenario)
    space = [
        {"key": g_key, "low": gain / 10, "high": gain * 10, "log": True},
        {"key": t_key, "low": T / 10, "high": T * 10, "log": True},
        {"key": c_key, "kind": "pole", "low": omega / 5, "high": omega * 5, "log": True},
    ]
    if registry.kind(controller).observer == "dob":  # its DOB's L and lambda too
        space += [
            {"key": "observer.dob.L", "low": L / 10, "high": L * 10, "log": True},
            {"key": "observer.dob.lambda", "kind": "scale", "low": 0.5, "high": 2.0, "log": True},
        ]
    rnd = [{"key": "plant.x0[0]", "distribution": "uniform", "low": 0.5, "high": 1.5, "apply": "scale"}]
    band = "e1_band_abs" if sc.sections.reference.kind != "none" else "x1_band_abs"  # tracking: the error e1 = x1 - r
    if np.any(sc.noise_std > 0):
        rnd.append({"key": "noise.seed", "distribution": "uniform", "low": 0, "high": 2**31 - 1, "integer": True})
    rec = {
        "name": f"{sc.name}-tune",
        "description": f"starting recipe for {sc.name} (dobtsmc tune --init)",
        "base": src,
        "controller": controller,
        "trials": 40,
        "seed": 0,
        "sampler": "tpe",
        "space": space,
        "robustness": {"seed": 1, "samples": 20, "random": rnd},
        "objective": {"terms": [{"metric": band, "stat": "quantile", "q": 0.95}], "constraints": []},
    }
    text = tomli_w.dumps({k: v for k, v in rec.items()})
    head = (
        "# Starting recipe written by `dobtsmc tune --init`; edit the ranges, the set and the objective.\n"
        "# Run: dobtsmc tune THIS.toml --out tune-out   (docs/design.md)\n"
        "# base is relative to this recipe's folder: save it in the current folder, or edit base.\n"
    )
    return head + text


def _relative(path: str) -> str:
    """``path`` relative to the current folder (absolute if that cannot be, e.g. another drive)."""
    try:
        return os.path.relpath(path)
    except ValueError:  # pragma: no cover - Windows, another drive
        return os.path.abspath(path)
