"""Dotted scenario keys of a study: ``"observer.dob.L"``, ``"plant.x0[0]"``."""

from __future__ import annotations

import re

from ...errors import ConfigError
from ...scenario import effective_data as scenario_effective_data, suggest

__all__ = ["flatten", "split_key", "effective_data", "get_dotted", "label"]

_KEY_RE = re.compile(r"^([A-Za-z_][A-Za-z0-9_]*(?:\.[A-Za-z_][A-Za-z0-9_]*)*)(?:\[(\d+)\])?$")


def flatten(tree: object, where: str, prefix: str = "") -> list:
    """``{"a": {"b": 1}, "c.d": 2}`` -> ``[("a.b", 1), ("c.d", 2)]`` (tables or quoted dotted keys)."""
    if not isinstance(tree, dict):
        raise ConfigError(where, tree, "must be a table of dotted scenario keys")
    out = []
    for k, v in tree.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.extend(flatten(v, where, key + "."))
        else:
            out.append((key, v))
    return out


def split_key(where: str, key: object) -> tuple:
    """``"plant.x0[0]"`` -> ``("plant.x0", 0)``; ``"sim.dt"`` -> ``("sim.dt", None)``."""
    m = _KEY_RE.match(key) if isinstance(key, str) else None
    if not m:
        raise ConfigError(
            where,
            key,
            "must be a dotted scenario key, optionally with an element index, e.g. 'observer.dob.L' or 'plant.x0[0]'",
        )
    return m.group(1), (int(m.group(2)) if m.group(2) is not None else None)


def effective_data(data: dict, key: str) -> dict:
    """:func:`dobtsmc.scenario.effective_data`: ``data``, or a copy with the value a key the scenario leaves out
    stands for (``plant.params.NAME``: its nominal value; ``reference.*``: ``None``), what a study axis or a
    tuning variable over the key starts from."""
    return scenario_effective_data(data, key)


def get_dotted(data: dict, key: str, where: str) -> object:
    """The value at dotted ``key`` of the scenario ``data`` (a value, not a table; ``plant.params.NAME``
    not set: the nominal value it defaults to; ``reference.*`` not set: ``None``)."""
    node = effective_data(data, key)
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            hint = suggest(part, node) if isinstance(node, dict) else ""
            raise ConfigError(
                where, key, f"is not a key of the base scenario{hint}; see `dobtsmc show <base>` for the keys"
            )
        node = node[part]
    if isinstance(node, dict):
        raise ConfigError(where, key, "is a table of the base scenario, not a value")
    return node


def label(key: str, index: "int | None") -> str:
    """The column name of a varied key: ``key`` or ``key[index]``."""
    return key if index is None else f"{key}[{index}]"
