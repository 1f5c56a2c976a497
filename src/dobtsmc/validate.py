"""Checking primitives for configuration values: one place for every "must be ..." rule.

Each function checks one value and returns it (converted where stated), or raises
:class:`~dobtsmc.errors.ConfigError` naming the key, the value and what is allowed.
Scenarios (:mod:`dobtsmc.scenario`), controller specs (:mod:`dobtsmc.controllers.spec`),
studies (:mod:`dobtsmc.analysis.study`) and tuning recipes
(:mod:`dobtsmc.analysis.tune_recipe`) all check their values here.
"""
from __future__ import annotations

import math

from .errors import ConfigError


def is_num(v: object) -> bool:
    """A real number (``int`` or ``float``, not ``bool``)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def integer(where: str, v: object, *, minimum: "int | None" = None) -> int:
    """An integer (an integral float is accepted and converted), optionally ``>= minimum``."""
    if isinstance(v, bool) or not (isinstance(v, int) or (isinstance(v, float) and v.is_integer())):
        raise ConfigError(where, v, "must be an integer")
    v = int(v)
    if minimum is not None and v < minimum:
        raise ConfigError(where, v, f"must be an integer >= {minimum}")
    return v


def finite(where: str, v: object) -> "int | float":
    """A finite real number, returned as given."""
    if not is_num(v) or not math.isfinite(v):
        raise ConfigError(where, v, "must be a finite number")
    return v


def boolean(where: str, v: object) -> bool:
    """``true`` or ``false``."""
    if not isinstance(v, bool):
        raise ConfigError(where, v, "must be true or false")
    return v


def str_list(where: str, v: object, allowed=None) -> list:
    """A list of distinct strings, each one of ``allowed`` if given."""
    if not isinstance(v, list) or not all(isinstance(x, str) for x in v):
        raise ConfigError(where, v, "must be a list of strings")
    if allowed is not None:
        for x in v:
            if x not in allowed:
                raise ConfigError(where, x, f"must be one of {', '.join(allowed)}")
    if len(set(v)) != len(v):
        raise ConfigError(where, v, "must not repeat a name")
    return list(v)
