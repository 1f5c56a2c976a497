"""Plant models by id, their scenario sections and parameter arrays."""
from __future__ import annotations

import math
import os

import numpy as np

from ..errors import ConfigError
from . import eha
from .base import NUMERICAL, PlantModel, canonical_plant

EHA = PlantModel(
    model_id="eha-v1", n=3, kind="physical", module="dobtsmc.plants.eha",
    state_names=("x", "xdot", "P1", "P2"), input_names=("delta2", "delta31", "delta32"), mismatched=(1,),
    labels=("d_x1", "d1", "d2"),  # eq. (46): the paper calls the channel-2 disturbance d1
)
MODELS = {"numerical-v1": NUMERICAL, "eha-v1": EHA}
USER = "user"


def base_scenario_for(model):
    """Built-in scenario whose keys a scenario for ``model`` may set."""
    return {"numerical-v1": "numerical", "eha-v1": "eha", USER: "numerical"}.get(model, "numerical")


def adapt_defaults(data, model, user_plant):
    """Adjust the base data for a user plant (extra keys, n-dependent defaults)."""
    if model != USER:
        return
    n = user_plant.get("n", 2)
    if not isinstance(n, int) or isinstance(n, bool) or n < 2:
        raise ConfigError("plant.n", n, "must be an integer >= 2")
    pl = data["plant"]
    pl.update({"model": USER, "file": "", "n": n, "f": "f", "g": "g"})
    pl["x0"] = [0.0] * n
    pl["mismatched_channels"] = list(range(1, n))
    dist = data["disturbance"]
    for i in range(1, n + 1):
        dist.setdefault(f"d{i}", "0")
        dist.setdefault(f"d{i}_on", 0.0)
    if n != 2:
        data["noise"]["level"] = [0.0] * n
        data["noise"]["quantum"] = [0.0] * n


def plant_model(section):
    """The :class:`PlantModel` for a resolved ``[plant]`` section."""
    model = section.get("model")
    if model in MODELS:
        return MODELS[model]
    if model == USER:
        if not section.get("file"):
            raise ConfigError("plant.file", section.get("file"), "must name a Python file defining f(x, t) and g(x, t)")
        for k in ("f", "g"):
            if not isinstance(section[k], str) or not section[k].isidentifier():
                raise ConfigError(f"plant.{k}", section[k], "must be a Python function name")
        pm = canonical_plant(section["n"], section["file"], section["f"], section["g"])
        _check_user_functions(pm)
        return pm
    raise ConfigError("plant.model", model, f"must be one of {', '.join(list(MODELS) + [USER])}")


def _check_user_functions(pm):
    import importlib.util
    spec = importlib.util.spec_from_file_location("dobtsmc_user_check", pm.file)
    mod = importlib.util.module_from_spec(spec)
    try:
        spec.loader.exec_module(mod)
    except Exception as exc:  # the user's own code: report, do not crash
        raise ConfigError("plant.file", pm.file, f"could not be imported ({type(exc).__name__}: {exc})") from None
    for k, name in (("f", pm.f), ("g", pm.g)):
        if not callable(getattr(mod, name, None)):
            raise ConfigError(f"plant.{k}", name, f"must be a function defined in {pm.file}")


def plant_params(plant, section):
    """``(p, pn)``: true and nominal parameter arrays for the plant."""
    if plant.model_id != EHA.model_id:
        return np.zeros(1), np.zeros(1)
    nom = section.get("nominal", {})
    for k, v in nom.items():  # checked here so the message names the scenario key
        if k not in eha.PARAM_NAMES:
            raise ConfigError(f"plant.nominal.{k}", v, f"is not an EHA parameter; allowed: {', '.join(eha.PARAM_NAMES)}")
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (v > 0 and math.isfinite(v)):
            raise ConfigError(f"plant.nominal.{k}", v, "must be a positive number (physical parameter)")
    pn = eha.params_from_dict(nom)
    mode = section.get("variation", "listed")
    if mode not in eha.PERTURB_MODES:
        raise ConfigError("plant.variation", mode, f"must be one of {', '.join(eha.PERTURB_MODES)}")
    signs = rng = None
    if mode == "signs":
        signs = section.get("variation_signs", [])
        n = len(eha.PARAM_NAMES)
        if not isinstance(signs, list) or len(signs) != n or any(x not in (-1, 0, 1) for x in signs):
            raise ConfigError("plant.variation_signs", signs,
                              f"must be a list of {n} values from -1, 0, 1 (order: {', '.join(eha.PARAM_NAMES)})")
    elif mode == "random":
        seed = section.get("variation_seed", 0)
        if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
            raise ConfigError("plant.variation_seed", seed, "must be a non-negative integer")
        rng = np.random.default_rng(seed)
    p = eha.perturbed(mode, signs=signs, rng=rng, nominal=pn)  # Table 4 variance ("listed": every "+")
    for i, name in enumerate(eha.PARAM_NAMES):
        if not p[i] > 0:
            raise ConfigError(f"plant.nominal.{name}", float(pn[i]), "with the variance gives a non-positive plant value")
    return p, pn


def check_x0(plant, x0, p):
    """Physical admissibility of the initial state."""
    if plant.model_id != EHA.model_id:
        return
    shown = [float(v) for v in x0]  # plain floats in the message, not np.float64(...)
    if abs(x0[0]) > eha.STROKE:
        raise ConfigError("plant.x0", shown, f"position x0[0] must lie within +-{eha.STROKE} m (stroke)")
    for j, nm in ((2, "P1"), (3, "P2")):
        if not (eha.P_MIN <= x0[j] <= eha.P_MAX):
            raise ConfigError("plant.x0", shown,
                              f"{nm} = x0[{j}] must lie within [0, {eha.P_MAX:g}] Pa (relief valve)")
