"""The scenario a command writes beside its results (``scenario.toml``): complete and self-contained.

Every key resolved (no ``base`` file left to read: its ``base`` is the built-in the keys come from),
``plant.file`` and ``reference.table`` relative to the folder (move the two together and it still loads), and the description
ending with what differs from the built-in base."""

from __future__ import annotations

import copy
import os

from ..errors import shown
from .load import read_builtin
from .merge import adapt_defaults, context

__all__ = ["DIFF_MARK", "overrides", "portable_data"]

DIFF_MARK = " [differs from the built-in "


def _flat(tree, prefix=""):
    out = {}
    for k, v in tree.items():
        if isinstance(v, dict):
            out.update(_flat(v, f"{prefix}{k}."))
        else:
            out[f"{prefix}{k}"] = v
    return out


def overrides(data: dict) -> list:
    """``[(key, value)]`` where resolved scenario data differ from their built-in base."""
    base = read_builtin(data["base"])
    plant = data["plant"]
    adapt_defaults(base, context(plant.get("model"), {"n": plant.get("n", 2)}))
    mine, theirs = _flat(data), _flat(base)
    skip = {"name", "description", "base"}
    return [(k, v) for k, v in mine.items() if k not in skip and theirs.get(k, object()) != v]


def relative_files(data: dict, out: str) -> dict:
    """A copy of scenario ``data`` as written into the folder ``out``: ``plant.file`` and ``reference.table``
    relative to ``out`` (a scenario file's relative paths are read relative to the file: move them together and it
    still loads); on another drive (Windows) they stay absolute."""
    data = copy.deepcopy(data)
    for table, key in (("plant", "file"), ("reference", "table")):
        node = data.get(table)
        pf = node.get(key) if isinstance(node, dict) else None
        if isinstance(pf, str) and pf:  # absolute, or relative to the current folder (as it was loaded)
            try:
                node[key] = os.path.relpath(os.path.abspath(pf), os.path.abspath(out))
            except ValueError:  # another drive (Windows): keep it absolute
                node[key] = os.path.abspath(pf)
    return data


def portable_data(data: dict, out: str, *, diff: bool = True) -> dict:
    """The scenario as written into the folder ``out``: ``plant.file`` and ``reference.table`` relative to it, the
    user's own description (a user plant's, if the user wrote none, is not the base's), and with ``diff`` what
    differs from the built-in base appended to it."""
    data = relative_files(data, out)
    plant = data["plant"]
    diff = overrides(data) if diff else []
    desc = str(data.get("description", "")).split(DIFF_MARK)[0]
    base = read_builtin(data["base"])
    if plant.get("model") != base["plant"]["model"] and desc == base.get("description"):
        desc = f"User plant {plant.get('file', '')}"  # the base's description does not describe a user plant
    if diff:
        items = ", ".join(f"{k} = {shown(v, 60)}" for k, v in diff)
        if len(items) > 400:
            items = items[:400] + "..."
        desc += f"{DIFF_MARK}'{data['base']}' in: {items}]"
    data["description"] = desc
    return data
