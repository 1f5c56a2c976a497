"""A tuning's search space: the ``[[space]]`` entries of a recipe, each a scenario key and how a
sampled number sets it (``value``, ``scale``, ``pole``, ``alpha``)."""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

from ...controllers.spec import alpha_eq37
from ...errors import ConfigError
from ...scenario import load_scenario
from ...validate import finite
from ..check import pole_c

__all__ = ["SPACE_KEYS", "SPACE_KINDS", "SpaceEntry", "get_key", "put_key", "space_entry"]

SPACE_KEYS = ("key", "index", "kind", "low", "high", "log", "int")
SPACE_KINDS = ("value", "pole", "scale", "alpha")


def _number(where, v):
    return float(finite(where, v))


@dataclass(frozen=True)
class SpaceEntry:
    """One searched parameter: ``value`` sets the key, ``scale`` multiplies the base value,
    ``pole`` sets ``c`` from ``(p + omega)^n`` (one number ``omega``), ``alpha`` sets the
    exponents from ``alpha_n`` by eq. (37) (eq. (8) for ``n = 2``)."""

    key: str
    index: int | None
    kind: str
    low: float
    high: float
    log: bool
    integer: bool

    @property
    def label(self) -> str:
        lab = self.key if self.index is None else f"{self.key}[{self.index}]"
        return lab if self.kind == "value" else f"{lab}:{self.kind}"

    def sets(self, x, data: dict) -> list:
        """The ``(key, value)`` override for the sampled number ``x`` on resolved scenario ``data``."""
        base = get_key(data, self.key)
        if self.kind == "pole":
            return [(self.key, pole_c(float(x), len(base)))]
        if self.kind == "alpha":
            return [(self.key, [float(a) for a in alpha_eq37(float(x), len(base))])]  # eq. (37)
        if self.kind == "scale":
            v = [float(b) * float(x) for b in base] if isinstance(base, list) else float(base) * float(x)
        else:
            v = int(round(x)) if self.integer else float(x)
        if self.index is not None:
            lst = copy.deepcopy(base)
            lst[self.index] = v if self.kind == "value" else v[self.index]
            v = lst
        return [(self.key, v)]

    def to_dict(self) -> dict:
        d = {
            "key": self.key,
            "kind": self.kind,
            "low": self.low,
            "high": self.high,
            "log": self.log,
            "int": self.integer,
        }
        if self.index is not None:
            d["index"] = self.index
        return d


def get_key(data, key) -> object:
    """The value at dotted ``key`` (``plant.params.NAME`` not set: the nominal value it defaults to;
    ``reference.*`` not set: ``None``)."""
    from ..study.keys import effective_data

    node = effective_data(data, key)
    for part in key.split("."):
        if not isinstance(node, dict) or part not in node:
            raise ConfigError("key", key, "is not a key of the base scenario; see `dobtsmc show <base>`")
        node = node[part]
    return node


def put_key(data: dict, key: str, value: object) -> None:
    """Set the dotted ``key`` of ``data`` to (a copy of) ``value``."""
    node = data
    parts = key.split(".")
    for part in parts[:-1]:
        node = node[part]
    node[parts[-1]] = copy.deepcopy(value)


def space_entry(j: int, e: object, data: dict, controller: str) -> SpaceEntry:
    """The ``j``-th ``[[space]]`` entry ``e``, checked against the resolved base scenario ``data``."""
    where = f"space[{j}]"
    if not isinstance(e, dict):
        raise ConfigError(where, e, "must be a table ([[space]] entry)")
    for k in e:
        if k not in SPACE_KEYS:
            raise ConfigError(f"{where}.{k}", e[k], f"is not a space key; allowed: {', '.join(SPACE_KEYS)}")
    key = e.get("key")
    if not isinstance(key, str) or not key:
        raise ConfigError(f"{where}.key", key, "is required: a dotted scenario key, e.g. 'observer.dob.L'")
    where = f"space[{j}] ({key})"
    kind = e.get("kind", "value")
    if kind not in SPACE_KINDS:
        raise ConfigError(f"{where}.kind", kind, f"must be one of {', '.join(SPACE_KINDS)}")
    for k in ("low", "high"):
        if k not in e:
            raise ConfigError(f"{where}.{k}", None, "is required")
    low, high = _number(f"{where}.low", e["low"]), _number(f"{where}.high", e["high"])
    if not low < high:
        raise ConfigError(f"{where}.high", e["high"], f"must be > low = {e['low']} (the range is empty)")
    log, integer = e.get("log", False), e.get("int", False)
    if not isinstance(log, bool) or not isinstance(integer, bool):
        raise ConfigError(f"{where}.log", log, "log and int must be true or false")
    if log and low <= 0:
        raise ConfigError(f"{where}.low", e["low"], "must be > 0 with log = true")
    if kind == "pole" and low <= 0:
        raise ConfigError(f"{where}.low", e["low"], "must be > 0: omega of (p + omega)^n")
    index = e.get("index")
    if index is not None and (isinstance(index, bool) or not isinstance(index, int) or index < 0):
        raise ConfigError(f"{where}.index", index, "must be an integer >= 0")
    try:
        base = get_key(data, key)
    except ConfigError as exc:
        raise ConfigError(f"{where}.key", key, exc.allowed) from None
    _check_target(where, key, kind, index, base, low, high)
    entry = SpaceEntry(key, index, kind, low, high, log, integer)
    ends = []
    for x in (low, high):  # both ends must give a valid scenario
        try:
            ends.append(load_scenario(data, entry.sets(x, data)))
        except ConfigError as exc:
            raise ConfigError(where, x, f"is not valid for the base scenario ({exc})") from None
    _check_effect(where, entry, ends, controller)
    return entry


def _check_target(where: str, key: str, kind: str, index, base, low: float, high: float) -> None:
    """A kind that applies to a whole list, alpha's range, and an index into the key's list value."""
    if kind == "pole" and not (isinstance(base, list) and index is None):
        raise ConfigError(f"{where}.kind", kind, "pole applies to a whole list of gains c (e.g. controller.c)")
    if kind == "alpha" and not (isinstance(base, list) and index is None):
        raise ConfigError(f"{where}.kind", kind, "alpha applies to a whole list of exponents (e.g. controller.alpha)")
    if kind == "alpha" and not (0 < low and high < 1):
        raise ConfigError(
            f"{where}.{'low' if low <= 0 else 'high'}",
            low if low <= 0 else high,
            "must lie in (0, 1): alpha_n of eq. (37)",
        )
    if index is not None and isinstance(base, list) and not base:
        raise ConfigError(
            f"{where}.index",
            index,
            f"indexes {key} = [] (its default): give the whole list in [set] first, e.g. observer.kalman.q "
            "with one number per channel d_1..d_n",
        )
    if index is not None and not (isinstance(base, list) and index < len(base)):
        raise ConfigError(f"{where}.index", index, "must index an element of the key's list value")


def _check_effect(where, entry, ends, controller):
    """A controller or estimator key whose two ends give the same kernel parameters is a dead dimension:
    another controller's key, or an ``observer.kalman.q`` entry of a channel the estimator does not model
    (folded, or no disturbance state there; ``dobtsmc.sensors``)."""
    if not entry.key.startswith(("controller.", "observer.", "sensors.")):
        return
    a, b = (sc.spec(controller) for sc in ends)
    if a.layout == b.layout and np.array_equal(a.params(), b.params(), equal_nan=True):
        raise ConfigError(
            where,
            [entry.low, entry.high],
            f"changes nothing that {controller} runs between low and high (another controller's key, or a "
            "process noise of a disturbance the estimator does not model)",
        )
