"""Nonlinear extended-state observer with a tanh injection (eq. 39), baseline ESOSMC.

For channel ``i``: ``Z1' = Z2 - a1 (Z1 - x_i) + x_{i+1}``, ``Z2' = -a2 tanh(b (Z1 - x_i))``
with ``Z1 -> x_i``, ``Z2 -> d_i``.  ``Z2'`` itself is the (only) derivative estimate
it offers; higher derivatives are taken as zero (our nth-order extension).
"""

from __future__ import annotations

import math

from numba import njit

__all__ = ["eso_rate", "eso_deriv"]


@njit(cache=True, forceinline=True)
def eso_rate(z1, xi, a2, b) -> float:
    """``Z2' = -a2 tanh(b (Z1 - x_i))``: eq. (39), second line (also the estimate of ``d_i'``)."""
    return -a2 * math.tanh(b * (z1 - xi))


@njit(cache=True, forceinline=True)
def eso_deriv(z, base, xi, xnext, a1, a2, b, dz) -> float:
    """Right-hand side of eq. (39) for one channel, in place; returns ``Z2'``."""
    dz[base] = z[base + 1] - a1 * (z[base] - xi) + xnext  # eq. (39), first line
    dz2 = eso_rate(z[base], xi, a2, b)  # eq. (39), second line
    dz[base + 1] = dz2
    return dz2
