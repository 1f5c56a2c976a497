"""A plant's parameter arrays: ``plant.nominal``, ``plant.params``, ``plant.variance`` and ``plant.variation``
turned into the runtime arrays ``p`` (the simulated plant) and ``pn`` (the controller's model)."""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from .base import VARIATION_MODES, perturb

__all__ = ["plant_params"]


def plant_params(plant, section) -> tuple:
    """``(p, pn)``: the simulated plant's and the nominal model's parameter arrays (``plant.params`` order).

    ``pn``: ``plant.nominal.NAME`` (default: the declared value).  The simulated plant:
    ``plant.params.NAME`` (default: the nominal value), moved by ``plant.variation``
    (:func:`dobtsmc.plants.base.perturb`) with ``plant.variance.NAME`` (an amount in the
    parameter's unit, or ``"10%"``: a fraction of the ``plant.params`` value).  A plant
    without parameters gets one unused zero each.
    """
    names = plant.param_names
    mode = section.get("variation", "nominal")
    if not isinstance(mode, str) or mode not in VARIATION_MODES:
        raise ConfigError("plant.variation", mode, f"must be one of {', '.join(VARIATION_MODES)}")
    signs = _signs(section, names, mode)
    seed = section.get("variation_seed", 0)
    if isinstance(seed, bool) or not isinstance(seed, int) or seed < 0:
        raise ConfigError("plant.variation_seed", seed, "must be a non-negative integer")
    if not names:
        for t in ("nominal", "params", "variance"):
            for k, v in (section.get(t) or {}).items():
                raise ConfigError(f"plant.{t}.{k}", v, "is not a parameter: this plant declares none")
        return np.zeros(1), np.zeros(1)
    pn = _table(plant, section, "nominal", {q.name: q.value for q in plant.params})
    base = _table(plant, section, "params", dict(zip(names, pn)))
    var = np.array(
        [
            _variance(q, (section.get("variance") or {}).get(q.name, q.variance), base[i])
            for i, q in enumerate(plant.params)
        ]
    )
    rng = np.random.default_rng(seed) if mode == "random" else None
    p = perturb(mode, base, var, signs=signs, rng=rng)
    for i, q in enumerate(plant.params):
        if not math.isfinite(p[i]) or (q.positive and not p[i] > 0):
            key = f"plant.params.{q.name}" if q.name in (section.get("params") or {}) else f"plant.nominal.{q.name}"
            raise ConfigError(
                key, float(base[i]), f"with the variance {var[i]:g} gives a non-positive plant value {p[i]:g}"
            )
    return p, pn


def _signs(section, names, mode):
    """``plant.variation_signs``: checked whenever given (a list that is not used is still refused if wrong)."""
    signs = section.get("variation_signs", [])
    n = len(names)
    if mode == "signs" or signs != []:
        if (
            not isinstance(signs, list)
            or len(signs) != n
            or any(isinstance(x, bool) or x not in (-1, 0, 1) for x in signs)
        ):
            raise ConfigError(
                "plant.variation_signs",
                signs,
                f"must be a list of {n} values from -1, 0, 1 (order: {', '.join(names) or 'no parameters'})",
            )
    return signs if mode == "signs" else None


def _table(plant, section, table, default):
    """The values of ``plant.<table>.NAME`` over the plant's parameters (``default`` for those not set)."""
    given = section.get(table) or {}
    if not isinstance(given, dict):
        raise ConfigError(f"plant.{table}", given, "must be a table of parameter values")
    names = plant.param_names
    for k, v in given.items():  # checked here so the message names the scenario key
        if k not in names:
            raise ConfigError(f"plant.{table}.{k}", v, f"is not a parameter of this plant; allowed: {', '.join(names)}")
    out = np.empty(len(names))
    for i, q in enumerate(plant.params):
        v = given.get(q.name, default[q.name])
        if isinstance(v, bool) or not isinstance(v, (int, float, np.floating)) or not math.isfinite(v):
            raise ConfigError(f"plant.{table}.{q.name}", v, "must be a finite number")
        if q.positive and not v > 0:
            raise ConfigError(f"plant.{table}.{q.name}", v, "must be a positive number (physical parameter)")
        out[i] = float(v)
    return out


def _variance(q, v, base) -> float:
    """``plant.variance.NAME``: an amount >= 0 in the parameter's unit, or ``"X%"`` with 0 <= X < 100 of ``base``."""
    key = f"plant.variance.{q.name}"
    if isinstance(v, str):
        text = v.strip()
        try:
            pct = float(text[:-1]) if text.endswith("%") else math.nan
        except ValueError:
            pct = math.nan
        if not (0.0 <= pct < 100.0):
            raise ConfigError(
                key, v, "must be an amount >= 0 in the parameter's unit or a percentage in [0%, 100%), e.g. '10%'"
            )
        return pct / 100.0 * abs(float(base))
    if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or v < 0:
        raise ConfigError(
            key, v, "must be an amount >= 0 in the parameter's unit or a percentage in [0%, 100%), e.g. '10%'"
        )
    return float(v)
