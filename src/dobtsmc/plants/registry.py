"""Plant models by id: the built-in entries (:mod:`.numerical_model`, :mod:`.eha_model`), a user's plant
from its file (:mod:`.user`), the scenario's names and units on them, and the initial state's limits.

The parameter arrays are :mod:`.arrays`'; every name these modules define is importable from here too.
"""

from __future__ import annotations

import dataclasses

from ..errors import ConfigError
from .arrays import plant_params  # noqa: F401 (public here)
from .base import PlantModel, canonical_plant
from .eha_model import EHA
from .numerical_model import NUMERICAL
from .user import (  # noqa: F401 (public here)
    check_user_plant,
    declared_params,
    explain_compile_error,
    explain_runtime_error,
    user_module,
    with_declared_scale,
    check_user_functions,
)

__all__ = ["MODELS", "USER", "plant_model", "check_x0", "signal_labels"]

MODELS = {pm.model_id: pm for pm in (NUMERICAL, EHA)}  # the built-in plant models by id
USER = "user"  # a plant file in the canonical form of eq. (33): f(x, t), g(x, t)
PHYSICAL = "physical"  # a plant file of physics: STATES, INPUT, DISTURBANCES, dynamics, output (plants/physical)
KINDS = (USER, PHYSICAL)


def _allowed() -> str:
    return ", ".join(list(MODELS) + list(KINDS))


def plant_model(section) -> PlantModel:
    """The :class:`PlantModel` for a resolved ``[plant]`` section."""
    model = section.get("model")
    if not isinstance(model, str):
        raise ConfigError("plant.model", model, f"must be one of {_allowed()}")
    if model == PHYSICAL:  # SymPy is imported here, for a physical plant only
        from .physical.model import physical_model

        return _labelled(physical_model(section), section)
    if model in MODELS:
        return _labelled(MODELS[model], section)
    if model == USER:
        if not section.get("file"):
            raise ConfigError("plant.file", section.get("file"), "must name a Python file defining f(x, t) and g(x, t)")
        for k in ("f", "g"):
            if not isinstance(section[k], str) or not section[k].isidentifier():
                raise ConfigError(f"plant.{k}", section[k], "must be a Python function name")
        pm = canonical_plant(section["n"], section["file"], section["f"], section["g"])
        check_user_functions(pm)
        params, fp, gp = declared_params(pm.file, pm.f, pm.g)
        pm = dataclasses.replace(pm, params=params, f_params=fp, g_params=gp)
        return with_declared_scale(_labelled(pm, section))
    raise ConfigError("plant.model", model, f"must be one of {_allowed()}")


def _labelled(pm, section):
    """``pm`` with the scenario's names and units: ``plant.state_names``, ``.state_units``, ``.input_unit``,
    ``.input_name``, ``.param_units`` (record columns keep ``pm.state_names``)."""
    n = len(pm.state_names)
    names = section.get("state_names", list(pm.state_names))
    units = section.get("state_units", list(pm.state_units) or ["1"] * n)
    for key, v in (("plant.state_names", names), ("plant.state_units", units)):
        if not isinstance(v, list) or len(v) != n or any(not isinstance(x, str) or not x.strip() for x in v):
            raise ConfigError(
                key, v, f"must be a list of {n} non-empty strings (one per state: {', '.join(pm.state_names)})"
            )
    iu = section.get("input_unit", pm.input_unit)
    if not isinstance(iu, str) or not iu.strip():
        raise ConfigError("plant.input_unit", iu, "must be a non-empty string (CF/UDUNITS text, e.g. 'V', 'N m')")
    name = section.get("input_name", pm.input_name)
    if not isinstance(name, str) or not name.strip():
        raise ConfigError("plant.input_name", name, "must be a non-empty string (the control's name, e.g. 'V')")
    pu = section.get("param_units", {})
    for k, v in pu.items():
        if not isinstance(v, str) or not v.strip():
            raise ConfigError(f"plant.param_units.{k}", v, "must be a non-empty unit string")
    params = tuple(dataclasses.replace(q, unit=pu.get(q.name, q.unit)) for q in pm.params)
    if set(units) == {"1"} and iu == "1":  # a dimensionless plant: every signal "1" (no "s-1" derivatives)
        units = list(pm.state_units)
    return dataclasses.replace(
        pm, state_labels=tuple(names), state_units=tuple(units), input_unit=iu, input_name=name, params=params
    )


def check_x0(plant, x0, p=None, pn=None) -> None:
    """The initial state within the plant's declared limits (:attr:`PlantModel.limits`: the EHA's stroke and
    relief valve); a plant that declares none takes any finite ``x0``.  A physical plant file's chain form must
    not be singular there (:func:`dobtsmc.plants.physical.model.check_physical`)."""
    shown = [float(v) for v in x0]  # plain floats in the message, not np.float64(...)
    for lim in plant.limits:
        j = plant.state_names.index(lim.state)
        if not lim.holds(float(x0[j])):
            raise ConfigError(
                "plant.x0",
                shown,
                f"{lim.state} = x0[{j}] must lie within {lim.text(plant.state_unit(lim.state))} ({lim.what})",
            )
    if plant.derived and p is not None and pn is not None:
        from .physical.model import check_physical

        check_physical(plant, x0, p, pn)


# ----------------------------------------------------------------------------- names
def signal_labels(pm: PlantModel, names) -> dict:
    """Display name of every recorded signal of plant ``pm`` (as the scenario labels it,
    :func:`plant_model`): a canonical plant's ``x_i`` is its ``plant.state_names`` entry,
    ``plant_<s>`` the name of physical state ``s``; any other signal its column name."""
    out = {"t": "t"}
    for name in names:
        out[name] = name
        if name.startswith("plant_") and name[6:] in pm.state_names:
            out[name] = pm.state_label(pm.state_names.index(name[6:]))
        elif pm.kind == "canonical" and name[:1] == "x" and name[1:].isdigit() and 1 <= int(name[1:]) <= pm.n:
            out[name] = pm.state_label(int(name[1:]) - 1)
    return out
