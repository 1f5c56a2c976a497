"""The closed forms of the design constants derived from a tunable gain, written once for every consumer.

The controller's parameter vector (:mod:`dobtsmc.controllers.params`) holds, beside the configured values,
constants computed from them: the switching filter's exact hold discretisation ``exp(-T Ts)`` and
``(1 - exp(-T Ts)) / T`` (eqs. 6, 22) and an observer's gains ``lambda_j L^(1/(N-j+1))`` (eq. 35).  These
functions are those formulas; :mod:`dobtsmc.controllers.params` and :func:`dobtsmc.observers.dob.dob_coefficients`
call them, and the C export translates them (:mod:`dobtsmc.export.cgen`), so a gain tuned in the exported C
gives the constants the scenario would (the same libm calls in the same order: the same bits in double).
Restricted Python of the translator's subset: scalars only.
"""

import math

__all__ = ["filter_pole", "filter_gain", "observer_gain"]


def filter_pole(T, Ts) -> float:
    """``exp(-T Ts)``: the pole of ``u_n' + T u_n = v`` (eqs. 6, 22) sampled at ``Ts`` with ``v`` held."""
    return math.exp(-T * Ts)


def filter_gain(T, Ts) -> float:
    """``(1 - exp(-T Ts)) / T``: the held ``v``'s gain of the same exact discretisation."""
    return (1.0 - filter_pole(T, Ts)) / T


def observer_gain(lam, L, N, j) -> float:
    """``k_j = lambda_j L^(1/(N-j+1))`` of eq. (35) (``j`` from 1 to ``N``, the observer's order)."""
    return lam * math.pow(L, 1.0 / (N - j + 1))
