"""The one rule for powers: an integer power is a product, in numba, in C and in Python alike.

What numba does (measured with numba 0.61 / LLVM on this machine, 220 000 arguments each;
``tests/expr/test_power_rule.py`` keeps measuring it):

* ``x ** n`` for an integer ``n`` (a literal such as ``3`` or ``-2``, or an integer variable)
  is numba's integer power: binary exponentiation, ``r = 1; while e: if e & 1: r *= x;
  e >>= 1; x *= x`` (``r *= x`` in that order), then ``1 / r`` for ``n < 0``; beyond
  ``|n| > 65536`` it is ``pow(x, n)``.  ``math.pow(x, n)`` with an integer ``n`` is the same.
  glibc's ``pow`` differs from the product in about 26 % of ``x`` for ``n = 3`` (by an ulp).
* ``x ** c`` for a float constant ``c`` is LLVM's ``pow`` intrinsic, which LLVM rewrites:
  ``c = 2.0`` is ``x * x``, ``c = -1.0`` is ``1 / x``, ``c = 0.5`` is
  ``x == -inf ? inf : fabs(sqrt(x))``; any other ``c`` (``3.0``, ``-2.0``, ``1.5``...) and a
  runtime float exponent stay glibc's ``pow``.

:func:`plant_form` says which of these a plant file's power is, for the C translation of a
plant's ``f`` and ``g`` (:mod:`dobtsmc.export.cgen`); :data:`C_IPOW` and :data:`C_SQRT` are the
C helpers that compute the same bits.  The expression language uses the first rule for every
power whose exponent is written as an integer (:func:`dobtsmc.expr.tree.int_exponent`): the
compiled text writes ``a ** 3`` with an integer literal (numba's integer power), the
interpreter and the C call the helpers, Python :func:`ipow`.
"""

from __future__ import annotations

import math

import numpy as np

from .tree import MAX_INT_POWER

__all__ = ["ipow", "ipow_array", "C_IPOW", "C_SQRT", "plant_form"]


def ipow(a: float, n: int) -> float:
    """``a ** n`` for an integer ``n``, as numba computes it (the bits of the compiled code).

    Raises ``OverflowError`` where the product overflows a finite ``a`` (``n > 0``) and ``ZeroDivisionError``
    for ``0 ** -k``, as Python's ``**`` does (numba gives ``inf`` and raises ``ZeroDivisionError``).
    """
    if abs(n) > MAX_INT_POWER:
        return math.pow(a, float(n))
    r, v, e = 1.0, float(a), abs(n)
    while e:
        if e & 1:
            r *= v
        e >>= 1
        v *= v
    if n > 0 and math.isinf(r) and math.isfinite(a):
        raise OverflowError("integer power overflows a float")
    return 1.0 / r if n < 0 else r


def ipow_array(a, n: int) -> "np.ndarray":
    """:func:`ipow` elementwise on a numpy array (the same products; overflow gives ``inf``)."""
    if abs(n) > MAX_INT_POWER:
        return np.power(a, float(n))
    r, v, e = np.ones_like(a, dtype=np.float64), np.asarray(a, dtype=np.float64), abs(n)
    while e:
        if e & 1:
            r = r * v
        e >>= 1
        v = v * v
    return 1.0 / r if n < 0 else r


# C helpers: {name} their C name, {real} the C type, {f} the float suffix of <math.h> ("" or "f")
C_IPOW = """static {real} {name}(const {real} a, const int n)
{{
    /* a**n as numba computes it: binary exponentiation (r *= v in this order), 1/r for n < 0 */
    {real} r = 1, v = a;
    int e = n < 0 ? -n : n;
    if (n > {cut} || n < -{cut}) {{
        return pow{f}(a, ({real})n);
    }}
    while (e != 0) {{
        if (e & 1) {{
            r *= v;
        }}
        e >>= 1;
        v *= v;
    }}
    return n < 0 ? 1 / r : r;
}}
""".replace("{cut}", str(MAX_INT_POWER))

C_SQRT = """static {real} {name}(const {real} a)
{{
    /* a**0.5 as LLVM rewrites numba's pow(a, 0.5) */
    return a == -INFINITY ? INFINITY : fabs{f}(sqrt{f}(a));
}}
"""


def plant_form(exponent: "int | float | None", integer: bool) -> tuple:
    """How numba computes ``a ** b`` (or ``math.pow(a, b)``) in a plant file, from the exponent.

    ``exponent``: its value if it is a constant (a literal, maybe signed), else ``None``;
    ``integer``: whether it is of integer type (an ``int`` literal, local or constant).
    Returns ``("ipow", n)`` (the product; ``n`` ``None`` for a runtime integer), ``("sqrt",)``
    or ``("pow",)``.
    """
    if integer:
        return ("ipow", None if exponent is None else int(exponent))
    if exponent == 2.0:
        return ("ipow", 2)
    if exponent == -1.0:
        return ("ipow", -1)
    if exponent == 0.5:
        return ("sqrt",)
    return ("pow",)
