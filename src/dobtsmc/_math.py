"""Elementary functions shared by every model.

``sgn`` is defined here once and used everywhere: ``sgn(0) = 0`` (the paper's
``sign``), ``sgn(NaN) = 0`` as well (NaN compares false both ways), so a NaN
never flips a switching term; the engine instead stops on non-finite signals.
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["sgn", "spow"]


@njit(cache=True, forceinline=True)
def sgn(s):
    """Sign with ``sgn(0) = 0`` (and ``sgn(nan) = 0``)."""
    if s > 0.0:
        return 1.0
    if s < 0.0:
        return -1.0
    return 0.0


@njit(cache=True, forceinline=True)
def clip(a, lo, hi):
    """``min(max(a, lo), hi)`` as Python's ``min`` and ``max`` compute it (the expression language's ``clip``)."""
    y = lo if lo > a else a
    return hi if hi < y else y


@njit(cache=True, forceinline=True)
def spow(s, a):
    """Signed power ``|s|**a * sgn(s)``, the paper's ``|*|^a sign(*)``.

    ``a == 0`` gives ``sgn(s)``; ``a == 1`` gives ``s`` exactly; ``a == 0.5`` is computed
    with ``sqrt`` (correctly rounded, and what a compiler makes of a constant 1/2), so the
    simulator and the exported C take the same path whether the exponent is a constant
    or a runtime value.
    """
    if a == 1.0:
        return s
    if a == 0.5:
        if s > 0.0:
            return math.sqrt(s)
        if s < 0.0:
            return -math.sqrt(-s)
        return 0.0
    if s > 0.0:
        return s**a
    if s < 0.0:
        return -((-s) ** a)
    return 0.0
