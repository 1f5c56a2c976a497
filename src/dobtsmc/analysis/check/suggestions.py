"""What a failing or warning check suggests: the text of each suggestion, and the values in it
(a Hurwitz ``c`` from one pole, eq. (37)'s exponents, a bound with a margin, rounded up)."""

from __future__ import annotations

import math

import numpy as np

from ...controllers.spec import alpha_eq37
from .text import fmt_list

__all__ = [
    "SUGGEST_MARGIN",
    "alpha_in_range",
    "alpha_rule",
    "dob_L",
    "gain",
    "gain_or_reference",
    "hurwitz_c",
    "pole_c",
    "round_up",
    "sampling_dt",
    "settle_outside",
    "settle_short",
]

SUGGEST_MARGIN = 1.25  # choice: suggested bounds are 25 % above the measured ones


def pole_c(omega: float, n: int) -> list:
    """``c_1..c_n`` of ``(p + omega)^n = p^n + c_n p^(n-1) + ... + c_1`` (all roots at -omega)."""
    coeffs = np.poly(-omega * np.ones(n))  # [1, c_n, ..., c_1]
    return [float(x) for x in reversed(coeffs[1:])]


def round_up(x: float) -> float:
    """``x`` rounded up to 2 significant digits."""
    if not x > 0 or not math.isfinite(x):
        return x
    e = math.floor(math.log10(x)) - 1
    return float(math.ceil(x / 10**e) * 10**e) if e < 0 else int(math.ceil(x / 10**e) * 10**e)


def hurwitz_c(key: str, c: list) -> str:
    """A Hurwitz ``c`` with the same ``c_1``: every root at ``-c_1^(1/n)`` (``(p + omega)^n``)."""
    n = len(c)
    omega = abs(c[0]) ** (1.0 / n) if c[0] != 0 else 1.0
    return f"{key} = {fmt_list(pole_c(omega, n))}  ((p + {omega:.4g})^{n}: same c_1, all roots at -{omega:.4g})"


def alpha_in_range(key: str, n: int) -> str:
    """Exponents in (0, 1): eq. (37) from ``alpha_n = 0.6``."""
    return f"{key} = {fmt_list(alpha_eq37(0.6, n))}  (eq. 37 with alpha_n = 0.6)"


def alpha_rule(key: str, want: list) -> str:
    """The exponents eq. (8) / (37) gives from the scenario's own ``alpha_n``."""
    return f"{key} = {fmt_list(want)}"


def dob_L(need: float) -> str:
    """An ``L`` that bounds the measured derivative, with :data:`SUGGEST_MARGIN`."""
    return (
        f"observer.dob.L = {round_up(SUGGEST_MARGIN * need)}  ({SUGGEST_MARGIN} x the measured bound; "
        "a larger L amplifies noise, see docs/design.md)"
    )


def gain(need: float) -> str:
    """A switching gain above ``rho + T phi``, with :data:`SUGGEST_MARGIN`."""
    return f"controller.gain = {round_up(SUGGEST_MARGIN * need)}  (eta = {SUGGEST_MARGIN - 1:.2f} x required)"


def gain_or_reference(need: float) -> str:
    """A larger gain, or a smoother reference (its held ``r^(n)`` alone breaks the gain condition)."""
    return (
        f"controller.gain = {round_up(SUGGEST_MARGIN * need)}, or a smoother reference (a lower "
        "reference.bandwidth: sup|r^(n+1)| of a step is |step| x bandwidth^(n+1))"
    )


def sampling_dt(rate: float, target: float) -> str:
    """The sampling period that gives ``Ts x rate = target``."""
    return f"sim.dt = {target / rate:.3g}  (Ts x rate = {target})"


def settle_short() -> str:
    """In the band at the end of the check, but for too short a time."""
    return "a longer check (metrics.settle_until, sim.t_end), a wider band, or a design that settles"


def settle_outside() -> str:
    """Outside the band at the end of the check."""
    return (
        "move the switch-on later, widen metrics.settle_band or set metrics.settle_until; "
        "or make the surface faster (larger c)"
    )
