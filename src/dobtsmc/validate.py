"""Checking primitives for configuration values: one place for every "must be ..." rule.

Each function checks one value and returns it (converted where stated), or raises
:class:`~dobtsmc.errors.ConfigError` naming the key, the value and what is allowed.
Scenarios (:mod:`dobtsmc.scenario`), controller specs (:mod:`dobtsmc.controllers.spec`),
studies (:mod:`dobtsmc.analysis.study`) and tuning recipes
(:mod:`dobtsmc.analysis.tune.recipe`) all check their values here.
"""

from __future__ import annotations

import math

from .errors import ConfigError

__all__ = ["is_num", "integer", "finite", "boolean", "str_list", "number", "number_list", "choice", "channels"]


def is_num(v: object) -> bool:
    """A real number (``int`` or ``float``, not ``bool``)."""
    return isinstance(v, (int, float)) and not isinstance(v, bool)


def integer(where: str, v: object, *, minimum: "int | None" = None, strict: bool = False) -> int:
    """An integer (an integral float is accepted and converted), optionally ``>= minimum``.

    ``strict``: only an ``int`` is accepted, and every refusal says "must be an integer >=
    minimum" (the tuning recipe's rule).
    """
    if strict:
        if isinstance(v, bool) or not isinstance(v, int) or v < minimum:
            raise ConfigError(where, v, f"must be an integer >= {minimum}")
        return v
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


def number(
    key: str, v: object, *, positive: bool = False, nonneg: bool = False, integer: bool = False
) -> "int | float":
    """A finite number (returned as ``float``, or ``int`` with ``integer``), optionally > 0 or >= 0."""
    if isinstance(v, bool) or not isinstance(v, (int, float)):
        raise ConfigError(key, v, "must be a number")
    if integer and (not isinstance(v, int) and not float(v).is_integer()):
        raise ConfigError(key, v, "must be an integer")
    if not math.isfinite(v):
        raise ConfigError(key, v, "must be finite")
    if positive and not v > 0:
        raise ConfigError(key, v, "must be > 0")
    if nonneg and v < 0:
        raise ConfigError(key, v, "must be >= 0")
    return int(v) if integer else float(v)


def number_list(key: str, v: object, length: "int | None" = None, **kw) -> list:
    """A list (or tuple) of numbers, each checked as by :func:`number` with ``kw``."""
    if not isinstance(v, (list, tuple)):
        raise ConfigError(key, v, "must be a list of numbers")
    if length is not None and len(v) != length:
        raise ConfigError(key, v, f"must be a list of {length} numbers")
    try:
        return [number(key, x, **kw) for x in v]
    except ConfigError as exc:
        raise ConfigError(key, v, f"each element {exc.allowed}") from None


def choice(key: str, v: object, allowed) -> object:
    """One of ``allowed`` (the message quotes them)."""
    if v not in allowed:
        raise ConfigError(key, v, f"must be one of {', '.join(map(repr, allowed))}")
    return v


def channels(key: str, v: object, n: int, *, base: int) -> tuple:
    """Mismatched channels ``i`` (``x_i' = x_{i+1} + d_i``): distinct integers in ``[base, n - 2 + base]``.

    A scenario file numbers them from 1 (``plant.mismatched_channels``), a
    :class:`~dobtsmc.controllers.spec.ControllerSpec` from 0; returned 0-based, as a tuple.
    """
    if (
        not isinstance(v, (list, tuple))
        or not all(isinstance(i, int) and not isinstance(i, bool) and base <= i <= n - 2 + base for i in v)
        or len(set(v)) != len(v)
    ):
        raise ConfigError(
            key,
            list(v) if isinstance(v, tuple) else v,
            f"must be a list of distinct integers in [{base}, {n - 2 + base}]",
        )
    return tuple(i - base for i in v)
