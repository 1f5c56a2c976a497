"""The plant protocol for a plant given in the canonical form of eq. (33).

A canonical plant (the numerical example, or a user's file) is two functions
``f(x, t, **params)`` and ``g(x, t, **params)``, bound as ``_uf(x, t, p)`` and ``_ug(x, t, p)``
(``p`` the parameter array: the true plant's in ``rhs``, the nominal one in ``f_nom``/``g_nom``); this adapter turns them into the protocol of
:mod:`dobtsmc.plants.base` (``rhs``, ``canonical``, ``canonical_dot``, ``f_nom``,
``g_nom``, ``project``).  The file is a template: the block between ``# <plant>`` and
``# </plant>`` binds the numerical example here, and is replaced by the user's
functions (and ``N_X``) when a kernel or engine module is generated.  It is written
in the restricted Python that :mod:`dobtsmc.export.cgen` translates to C.
"""

import math  # noqa: F401  (used by the bound functions of a generated module)

from numba import njit

# the block below is generated, byte for byte, when a module is built from this file: not formatted
__all__ = [
    "rhs",
    "canonical",
    "canonical_dot",
    "f_nom",
    "g_nom",
    "project",
]  # the functions (the generated block's constants vary per build)

# fmt: off
# <plant>
from dobtsmc.plants.numerical import f as _uf_py, g as _ug_py
N_X = 2
_uf_j = njit(forceinline=True)(getattr(_uf_py, 'py_func', _uf_py))


@njit(cache=True, forceinline=True)
def _uf(x, t, p):
    return _uf_j(x, t)


_ug_j = njit(forceinline=True)(getattr(_ug_py, 'py_func', _ug_py))


@njit(cache=True, forceinline=True)
def _ug(x, t, p):
    return _ug_j(x, t)


# </plant>
# fmt: on


@njit(cache=True, forceinline=True)
def rhs(t, xp, u, p, w, out) -> None:
    """True dynamics: eq. (33), ``x_i' = x_{i+1} + d_i``, ``x_n' = f + g u + d_n`` with the true ``p``."""
    for i in range(N_X - 1):
        out[i] = xp[i + 1] + w[i]  # eq. (33), mismatched channels
    out[N_X - 1] = _uf(xp, t, p) + _ug(xp, t, p) * u + w[N_X - 1]  # eq. (33), matched channel


@njit(cache=True, forceinline=True)
def canonical(xp, pn, out) -> None:
    """The measured state *is* the canonical state."""
    for i in range(N_X):
        out[i] = xp[i]


@njit(cache=True, forceinline=True)
def canonical_dot(xp, dxp, pn, out) -> None:
    for i in range(N_X):
        out[i] = dxp[i]


@njit(cache=True, forceinline=True)
def f_nom(xc, t, pn) -> float:
    """The controller's f of eq. (33): the nominal model ``pn``."""
    return _uf(xc, t, pn)


@njit(cache=True, forceinline=True)
def g_nom(xc, t, pn) -> float:
    """The controller's g of eq. (33): the nominal model ``pn``."""
    return _ug(xc, t, pn)


@njit(cache=True, forceinline=True)
def project(xp, p) -> None:
    """No physical limits."""
    return
