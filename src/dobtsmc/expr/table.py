"""The one table of the expression language: its functions, constants and operators.

Every consumer reads this table and nothing else: the checker (names, arity), the Python value
(:mod:`.evaluate`), the compiled numba text (:mod:`.compile`), the interpreter inside the compiled
loop (:mod:`.vm`, its dispatch generated from the table), the C text (:mod:`.c`), the SymPy form
(:mod:`.sympy_form`), the derivative (:mod:`.derivative`), and the C translation of a plant file's
``math`` calls (:mod:`dobtsmc.export.cgen`).  A function added here works in ``disturbance.*``,
``reference.r`` (with a derivative rule), the compiled run, the C export and the derivative; one
without a derivative rule is refused in ``reference.r`` with one line.

A row (:class:`Function`) gives the name, the number of arguments, the Python implementation
(floats in, a float out; it raises as Python's ``math`` does), the numba form (the name called in
the compiled code, imported from ``numba_import`` if it is not ``math.*``, ``np.*`` or a builtin),
the C form (a ``<math.h>`` name with ``{f}`` for the ``f`` of single precision, or a helper whose
definition is ``c_helper``), the SymPy form (a name in ``sympy``, or a dotted path), the derivative
rule (``None``: no derivative everywhere), the name of the same function in Python's ``math``
module (what a plant file writes) and, optionally, a numpy form (else the Python one, vectorised).
"""

from __future__ import annotations

import math
import operator
from dataclasses import dataclass
from typing import Callable

import numpy as np

from .tree import add, call, div, mul, neg, num, power, sub, value

__all__ = [
    "MAX_LENGTH",
    "MAX_DEPTH",
    "MAX_ARGS",
    "Function",
    "chain",
    "FUNCTIONS",
    "CONSTANTS",
    "SYMPY_CONSTANTS",
    "Operator",
    "OPERATORS",
    "C_MOD",
    "smooth",
    "by_math_name",
    "numba_imports",
    "arity_text",
]

MAX_LENGTH = 10_000  # characters of an expression
MAX_DEPTH = 200  # nesting of the expression tree (a 2000-term sum is 2000 deep)
MAX_ARGS = 3  # arguments of a function of fixed arity (the interpreter's dispatch)


@dataclass(frozen=True)
class Function:
    """One function of the expression language (module docstring)."""

    name: str
    arity: tuple  # (least, most); most None: any number, folded pairwise (min, max)
    py: Callable
    numba: str
    c: str
    sympy: str
    derivative: Callable | None = None  # (args, d) -> tree of the derivative; d differentiates a tree
    math: str | None = None
    numpy: Callable | None = None
    numba_import: str | None = None  # module the numba form is imported from
    c_helper: str | None = None  # C text of the helper the C form names ({name}, {real}, {f})

    def numpy_form(self) -> Callable:
        return self.numpy or np.vectorize(self.py, otypes=[np.float64])


def chain(outer: Callable) -> Callable:
    """The derivative rule of a function of one argument with derivative ``outer(u)``: ``outer(u) u'``."""

    def rule(args, d):
        (u,) = args
        du = d(u)
        if value(du) == 0.0:
            return num(0.0)
        return mul(outer(u), du)

    return rule


def _atan2(args, d):  # atan2(y, x)' = (x y' - y x') / (x^2 + y^2)
    y, x = args
    return div(sub(mul(x, d(y)), mul(y, d(x))), add(power(x, 2.0), power(y, 2.0)))


def _hypot(args, d):  # hypot(a, b)' = (a a' + b b') / hypot(a, b)
    a, b = args
    return div(add(mul(a, d(a)), mul(b, d(b))), call("hypot", a, b))


def _one_over(f):
    return lambda u: div(num(1.0), f(u))


def _sign(v: float) -> float:
    return 1.0 if v > 0 else (-1.0 if v < 0 else 0.0)


def _floor(v: float) -> float:  # as numpy's (and C's) floor: a float, inf and nan pass
    return float(math.floor(v)) if math.isfinite(v) else v


def _ceil(v: float) -> float:
    return float(math.ceil(v)) if math.isfinite(v) else v


def _pick(better):  # Python's min/max of two: the first unless the second is strictly better
    return lambda a, b: np.where(better(b, a), b, a)


_SIGN_C = """static {real} {name}(const {real} a)
{{
    return a > 0 ? 1 : (a < 0 ? -1 : 0);
}}
"""
_MIN_C = """static {real} {name}(const {real} a, const {real} b)
{{
    return b < a ? b : a;
}}
"""
_MAX_C = """static {real} {name}(const {real} a, const {real} b)
{{
    return b > a ? b : a;
}}
"""

_CLIP_C = """static {real} {name}(const {real} a, const {real} lo, const {real} hi)
{{
    const {real} y = lo > a ? lo : a;
    return hi < y ? hi : y;
}}
"""


def _clip(a: float, lo: float, hi: float) -> float:  # min(max(a, lo), hi), as Python's min and max
    return min(max(a, lo), hi)


def _clip_np(a, lo, hi):
    return _pick(np.less)(_pick(np.greater)(a, lo), hi)


_ROWS = [
    # name, arity, python, numba, C, sympy, derivative, math name, numpy
    Function("sin", (1, 1), math.sin, "math.sin", "sin{f}", "sin", chain(lambda u: call("cos", u)), "sin", np.sin),
    Function("cos", (1, 1), math.cos, "math.cos", "cos{f}", "cos", chain(lambda u: neg(call("sin", u))), "cos", np.cos),
    Function(
        "tan", (1, 1), math.tan, "math.tan", "tan{f}", "tan", chain(_one_over(lambda u: power(call("cos", u), 2.0))),
        "tan", np.tan,
    ),
    Function("exp", (1, 1), math.exp, "math.exp", "exp{f}", "exp", chain(lambda u: call("exp", u)), "exp", np.exp),
    Function("log", (1, 1), math.log, "math.log", "log{f}", "log", chain(_one_over(lambda u: u)), "log", np.log),
    Function(
        "sqrt", (1, 1), math.sqrt, "math.sqrt", "sqrt{f}", "sqrt",
        chain(_one_over(lambda u: mul(num(2.0), call("sqrt", u)))), "sqrt", np.sqrt,
    ),
    Function(
        "tanh", (1, 1), math.tanh, "math.tanh", "tanh{f}", "tanh",
        chain(lambda u: sub(num(1.0), power(call("tanh", u), 2.0))), "tanh", np.tanh,
    ),
    Function("sinh", (1, 1), math.sinh, "math.sinh", "sinh{f}", "sinh", chain(lambda u: call("cosh", u)), "sinh", np.sinh),
    Function("cosh", (1, 1), math.cosh, "math.cosh", "cosh{f}", "cosh", chain(lambda u: call("sinh", u)), "cosh", np.cosh),
    Function(
        "atan", (1, 1), math.atan, "math.atan", "atan{f}", "atan",
        chain(_one_over(lambda u: add(num(1.0), power(u, 2.0)))), "atan", np.arctan,
    ),
    Function(
        "asin", (1, 1), math.asin, "math.asin", "asin{f}", "asin",
        chain(_one_over(lambda u: call("sqrt", sub(num(1.0), power(u, 2.0))))), "asin", np.arcsin,
    ),
    Function(
        "acos", (1, 1), math.acos, "math.acos", "acos{f}", "acos",
        chain(lambda u: neg(div(num(1.0), call("sqrt", sub(num(1.0), power(u, 2.0)))))), "acos", np.arccos,
    ),
    Function("atan2", (2, 2), math.atan2, "math.atan2", "atan2{f}", "atan2", _atan2, "atan2", np.arctan2),
    Function(
        "log10", (1, 1), math.log10, "math.log10", "log10{f}", "sympy.codegen.cfunctions.log10",
        chain(_one_over(lambda u: mul(u, call("log", num(10.0))))), "log10", np.log10,
    ),
    Function(
        "log1p", (1, 1), math.log1p, "math.log1p", "log1p{f}", "sympy.codegen.cfunctions.log1p",
        chain(_one_over(lambda u: add(num(1.0), u))), "log1p", np.log1p,
    ),
    Function(
        "expm1", (1, 1), math.expm1, "math.expm1", "expm1{f}", "sympy.codegen.cfunctions.expm1",
        chain(lambda u: call("exp", u)), "expm1", np.expm1,
    ),
    Function(
        "hypot", (2, 2), math.hypot, "math.hypot", "hypot{f}", "sympy.codegen.cfunctions.hypot", _hypot, "hypot",
        np.hypot,
    ),
    # no derivative everywhere: refused in reference.r unless reference.bandwidth is set (the prefilter then
    # supplies the derivatives of the sampled command)
    Function("abs", (1, 1), abs, "abs", "fabs{f}", "Abs", None, "fabs", np.abs),
    Function("min", (2, None), min, "min", "min", "Min", None, None, _pick(np.less), c_helper=_MIN_C),
    Function("max", (2, None), max, "max", "max", "Max", None, None, _pick(np.greater), c_helper=_MAX_C),
    Function(
        "clip", (3, 3), _clip, "clip", "clip", "dobtsmc.expr.sympy_form.clip", None, None, _clip_np,
        numba_import="dobtsmc._math", c_helper=_CLIP_C,
    ),
    Function("sign", (1, 1), _sign, "sgn", "sgn", "sign", None, None, numba_import="dobtsmc._math", c_helper=_SIGN_C),
    Function("floor", (1, 1), _floor, "np.floor", "floor{f}", "floor", None, "floor", np.floor),
    Function("ceil", (1, 1), _ceil, "np.ceil", "ceil{f}", "ceiling", None, "ceil", np.ceil),
]  # fmt: skip
FUNCTIONS: dict = {row.name: row for row in _ROWS}

CONSTANTS = {"pi": math.pi, "e": math.e}  # numba: literals; C: the volatile number table; SymPy: pi, E
SYMPY_CONSTANTS = {"pi": "pi", "e": "E"}


@dataclass(frozen=True)
class Operator:
    """A binary operator: Python, numpy, C (``None``: a helper, or the power rule) and SymPy forms."""

    symbol: str
    py: Callable
    numpy: Callable
    c: str | None
    sympy: str


OPERATORS = {
    "+": Operator("+", operator.add, np.add, "+", "Add"),
    "-": Operator("-", operator.sub, np.subtract, "-", "Sub"),
    "*": Operator("*", operator.mul, np.multiply, "*", "Mul"),
    "/": Operator("/", operator.truediv, np.divide, "/", "Div"),
    "%": Operator("%", operator.mod, np.mod, None, "Mod"),  # C: Python's floored remainder (C_MOD)
    "**": Operator("**", operator.pow, np.power, None, "Pow"),  # the power rule (power.py)
}
C_MOD = """static {real} {name}(const {real} a, const {real} b)
{{
    /* a % b as Python (and numba) compute it: the remainder takes the sign of b */
    {real} m = fmod{f}(a, b);
    if (m != 0) {{
        if ((b < 0) != (m < 0)) {{
            m += b;
        }}
    }} else {{
        m = copysign{f}(0, b);
    }}
    return m;
}}
"""


def smooth() -> tuple:
    """The functions with a derivative rule (those a reference may use), sorted."""
    return tuple(sorted(name for name, fn in FUNCTIONS.items() if fn.derivative is not None))


def by_math_name() -> dict:
    """``math`` module name -> :class:`Function` (the functions a plant file may call as ``math.NAME``)."""
    return {fn.math: fn for fn in FUNCTIONS.values() if fn.math}


def numba_imports() -> str:
    """The import lines the compiled forms need (``from M import NAME``), one per line."""
    found = {
        f"from {fn.numba_import} import {fn.numba}  # noqa: E402, F401\n"
        for fn in FUNCTIONS.values()
        if fn.numba_import
    }
    lines = sorted(found)
    return "".join(lines)


def arity_text(fn: Function) -> str:
    lo, hi = fn.arity
    return f"{lo}" if lo == hi else (f"at least {lo}" if hi is None else f"{lo} to {hi}")
