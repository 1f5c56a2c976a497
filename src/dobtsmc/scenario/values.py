"""Values of dotted keys that a scenario leaves out but means: what a study axis or a tuning variable over
such a key starts from."""

from __future__ import annotations

from ..controllers.params import OVERRIDES, PARAMS
from ..controllers.spec import CONTROLLERS
from .rows import REFERENCE_KEYS

__all__ = ["effective_data"]


def effective_data(data: dict, key: str) -> dict:
    """``data`` itself, or a copy with the value the key ``key`` stands for filled in when the scenario does not
    set it: ``plant.params.NAME`` its nominal value (``plant.nominal.NAME``), ``reference.r``, ``.steps``,
    ``.profile``, ``.bandwidth`` ``None`` (no reference: regulation), ``controller.<kind>.<name>`` the shared
    value it overrides (``controller.<name>``, as the run resolves it: :func:`dobtsmc.controllers.params.lookup`)."""
    parts = key.split(".")
    if not isinstance(data, dict):
        return data
    if len(parts) == 3 and parts[:2] == ["plant", "params"] and isinstance(data.get("plant"), dict):
        pl = data["plant"]
        nominal, params = pl.get("nominal") or {}, pl.get("params") or {}
        if parts[2] in params or parts[2] not in nominal:
            return data
        return dict(data, plant=dict(pl, params=dict(params, **{parts[2]: nominal[parts[2]]})))
    if len(parts) == 3 and parts[0] == "controller" and parts[1] in CONTROLLERS and parts[2] in OVERRIDES:
        ctl = data.get("controller") if isinstance(data.get("controller"), dict) else {}
        own = ctl.get(parts[1]) if isinstance(ctl.get(parts[1]), dict) else {}
        if parts[2] in own:
            return data
        shared = next(p.key for p in PARAMS if p.override and p.name == parts[2])
        node = data
        for part in shared.split("."):
            if not isinstance(node, dict) or part not in node:
                return data  # the shared key is not there either: the caller says so
            node = node[part]
        return dict(data, controller=dict(ctl, **{parts[1]: dict(own, **{parts[2]: node})}))
    if len(parts) == 2 and parts[0] == "reference" and parts[1] in REFERENCE_KEYS:
        ref = data.get("reference") or {}
        if parts[1] not in ref:
            return dict(data, reference=dict(ref, **{parts[1]: None}))
    return data
