"""A physical plant file as a plant model of the engine (``plant.model = "physical"``).

The file's chain form (:func:`~dobtsmc.plants.physical.derive`, cached by its text) gives the
:class:`~dobtsmc.plants.base.PlantModel`: its states, units, disturbance inputs, parameters,
``LIMITS``, ``LABELS`` and ``STATE_SCALE`` as the model's names, its relative degree ``r`` as the
order ``n`` of eq. (33), and the generated plant module (:func:`~dobtsmc.plants.physical.emit_module`,
the protocol of :mod:`dobtsmc.plants.base` on the branch of the map's inverse that gives ``plant.x0``
back) as its ``source``, which the kernel binds as text (:func:`dobtsmc.controllers.kernel.plant_binding`):
the simulator, the step API, python-control and the exported C all run that one module.

:func:`check_physical` refuses an initial state where the chain form is singular (``g = 0``) or the
dynamics are not finite; :func:`singular_time` tells a run that stopped because it reached ``g = 0``.
"""

from __future__ import annotations

import dataclasses
import math
import os

import numpy as np

from ...errors import ConfigError
from ..arrays import plant_params
from ..base import Limit, PlantModel
from .chain import ChainForm
from .derive import derive
from .emit import emit_module
from .inverse import choose_branch
from .numeric import cached_evaluator, values
from .trace import KEY
from .zero import check_singular

__all__ = [
    "MODEL",
    "SINGULAR_REL",
    "chain_of",
    "chain_text",
    "check_physical",
    "context",
    "declared_model",
    "physical_model",
    "singular_time",
]

MODEL = "physical"  # the plant.model value
SINGULAR_REL = 1e-9  # |g| at or below this times |g(x0)|: the chain form is singular there
_MODULES: dict = {}  # (file digest, file, branch) -> the generated module's text (about 0.2 s of SymPy printing each)


def chain_of(plant) -> "ChainForm":
    """The :class:`~dobtsmc.plants.physical.ChainForm` of a physical plant model (derived once per file text)."""
    return derive(plant.file)


def declared_model(file: str) -> PlantModel:
    """The plant model of the file's declarations and derived chain form, before a branch is chosen (no ``source``)."""
    if not isinstance(file, str) or not file:
        raise ConfigError(
            KEY, file, "must name a Python file defining STATES, INPUT, DISTURBANCES, dynamics and output"
        )
    chain = derive(file)
    limits = tuple(
        Limit(chain.states[i], -math.inf if lo is None else lo, math.inf if hi is None else hi, "LIMITS")
        for i, lo, hi in chain.limits
    )
    return PlantModel(
        model_id=f"physical:{os.path.basename(chain.file)}",
        n=chain.r,
        kind="physical",
        module="",
        file=chain.file,
        state_names=chain.states,
        input_names=chain.disturbances,
        mismatched=chain.mismatched,
        labels=chain.labels,
        state_units=chain.state_units,
        canonical_units=chain.chain_units,
        input_unit=chain.input_unit,
        params=chain.params,
        scale=chain.scale,
        limits=limits,
    )


def physical_model(section) -> PlantModel:
    """The plant model of a resolved ``[plant]`` section with ``model = "physical"`` (its module generated on the
    branch of the inverse that gives ``plant.x0`` back with the nominal parameters)."""
    pm = declared_model(section.get("file"))
    chain = chain_of(pm)
    x0 = _initial(pm, section.get("x0"))
    branch = 0
    if x0 is not None and len(chain.in_chain) > 1:
        _, pn = plant_params(pm, section)
        branch = choose_branch(chain, x0, pn)
    return dataclasses.replace(pm, source=_module(chain, branch), branch=branch)


def _module(chain, branch: int) -> str:
    """:func:`emit_module` of ``chain`` on ``branch``, generated once per file text and branch in this process (a
    study or a tuning loads the scenario again for every run)."""
    key = (chain.digest, chain.file, branch)
    if key not in _MODULES:
        _MODULES[key] = emit_module(chain, branch, strict=True)
    return _MODULES[key]


def _initial(pm, x0):
    """``plant.x0`` as floats in state order if it reads as one (else ``None``: the scenario's own check says why)."""
    if isinstance(x0, dict):
        if set(x0) != set(pm.state_names):
            return None
        x0 = [x0[name] for name in pm.state_names]
    if not isinstance(x0, list) or len(x0) != pm.nphys:
        return None
    if any(isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) for v in x0):
        return None
    return [float(v) for v in x0]


def check_physical(pm, x0, p, pn) -> None:
    """Refuse (one line naming ``plant.x0``) an initial state where the chain form is singular (``g = 0`` with the
    nominal ``pn``), that lies on another branch of the map's inverse than the plant's module, or where the
    dynamics are not finite (with ``p`` and ``pn``, no input, no disturbance)."""
    chain = chain_of(pm)
    x0 = [float(v) for v in x0]
    shown = ", ".join(f"{s} = {v:g}" for s, v in zip(pm.state_names, x0))
    F = cached_evaluator((*chain.x, chain.u, *chain.w, chain.t, *chain.p), chain.F)
    zero = [0.0] * (1 + len(chain.w))
    for which, arr in (("nominal", pn), ("true", p)):
        got = values(F, (*x0, *zero, 0.0, *(float(v) for v in arr)))
        if got is None:
            raise ConfigError(
                "plant.x0",
                x0,
                f"dynamics of {os.path.basename(pm.file)} is not finite at x0 ({shown}) with the {which} "
                "parameters: start inside the plant's domain",
            )
    check_singular(chain, x0, pn)
    if len(chain.in_chain) > 1 and choose_branch(chain, x0, pn) != pm.branch:
        raise ConfigError(
            "plant.x0",
            x0,
            "lies on another branch of the chain map's inverse than the plant model was built for "
            "(load the scenario again with this x0)",
        )


def singular_time(pm, eng, rec: np.ndarray, names, pn) -> "float | None":
    """The first recorded time at which the true plant reached ``g = 0`` (``|g| <= SINGULAR_REL |g(x0)|``, not finite, or
    of the other sign than at ``t = 0``), from the record ``rec`` (columns ``t`` and ``names``); ``None`` if it did not.

    ``g`` is the chain form's ``g`` of the recorded physical state (``eng``'s ``g_phys``, nominal ``pn``).
    """
    if not pm.derived or rec.shape[0] == 0:
        return None
    cols = [1 + list(names).index(f"plant_{s}") for s in pm.state_names]
    g = np.empty(rec.shape[0])
    eng.plant_g_along(np.ascontiguousarray(rec[:, cols]), np.ascontiguousarray(rec[:, 0]), pn, g)
    g0 = g[0]
    if not math.isfinite(g0) or g0 == 0.0:
        return float(rec[0, 0])
    bad = ~np.isfinite(g) | (np.abs(g) <= SINGULAR_REL * abs(g0)) | (np.sign(g) != np.sign(g0))
    hit = np.flatnonzero(bad)
    return float(rec[hit[0], 0]) if hit.size else None


def context(file) -> dict:
    """What the scenario's keys of a physical plant depend on (:func:`dobtsmc.scenario.merge.context`): the declared
    parameters, disturbance inputs, states, units, the default observed channels and ``r`` (``{}``: no file yet).
    A file named but missing, a folder or not a string is refused here, naming ``plant.file``: the keys it would
    declare (its disturbance inputs, parameters) are not known without it, and refusing one of them instead would
    hide the cause."""
    if file is None:
        return {}
    pm = declared_model(file)
    return {
        "params": pm.params,
        "input_names": pm.input_names,
        "state_names": pm.state_names,
        "state_units": pm.state_units,
        "input_unit": pm.input_unit,
        "mismatched": pm.mismatched,
        "n": pm.n,
    }


def chain_text(pm) -> str:
    """The derived chain form of a physical plant model as TOML comment lines (``dobtsmc show``): the map, f and g,
    each disturbance's channel coefficients and f, g in the chain state on the plant's branch
    (:func:`~dobtsmc.plants.physical.describe`)."""
    from .describe import describe

    lines = describe(chain_of(pm), pm.branch).splitlines()
    return "".join((line if line.startswith("#") else f"#   {line}") + "\n" for line in lines)
