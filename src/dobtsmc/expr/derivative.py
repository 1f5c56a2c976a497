"""Symbolic time derivatives of a reference expression ``r(t)``, in the expression language.

Tracking in error coordinates (``e_1 = x_1 - r``, ``e_i = x_i - r^(i-1)``; not in the
paper) needs ``r, r', ..., r^(n)``.  A reference given as an expression of ``t`` is
differentiated here, by the chain rule over the derivative rules of the function table
(:data:`dobtsmc.expr.table.FUNCTIONS`), into new expression texts: they go through the same
checked compiler as every other expression, so nothing is evaluated as text and the C
translation sees ordinary expressions.

A function without a derivative rule (``abs``, ``sign``, ``min``, ``max``, ``clip``, ``floor``,
``ceil``) and ``%`` are refused with one line naming the key: a piecewise command is shaped by the
prefilter (``reference.bandwidth`` with this expression, ``reference.steps`` or ``reference.profile``).
"""

from __future__ import annotations

from ..errors import ConfigError
from . import table
from .names import time_names
from .parse import parse
from .tree import Bin, Call, Const, Neg, Sym, add, call, div, has_symbol, mul, neg, num, power, sub, text, value

__all__ = ["allowed", "derivatives"]


def allowed() -> str:
    """What a reference may contain (the end of its messages)."""
    return "a smooth expression of t: arithmetic (+ - * / **) on numbers, t and " + ", ".join(table.smooth())


class _Derivative:
    """``d/dt`` of a checked tree of ``t``; ``key`` and ``text`` name the expression in errors."""

    def __init__(self, key: str, text: str):
        self.key, self.text = key, text

    def refuse(self, what: str) -> ConfigError:
        return ConfigError(
            self.key,
            self.text,
            f"{what} has no derivative everywhere; set reference.bandwidth (rad/s) to run this expression "
            f"through the prefilter, which supplies the derivatives (or use reference.profile / reference.steps); "
            f"without it allowed here: {allowed()}",
        )

    def d(self, node):
        if value(node) is not None or isinstance(node, Const):
            return num(0.0)
        if isinstance(node, Sym):
            if node.symbol.source != "t":
                raise ConfigError(self.key, self.text, f"{node.name!r} is not allowed: {allowed()}")
            return num(1.0)
        if isinstance(node, Neg):
            return neg(self.d(node.arg))
        if isinstance(node, Bin):
            return self._binop(node)
        if isinstance(node, Call):
            rule = table.FUNCTIONS[node.name].derivative
            if rule is None:
                raise self.refuse(f"{node.name}()")
            return rule(node.args, self.d)
        raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover

    def _binop(self, node: Bin):
        u, v = node.left, node.right
        if node.op == "+":
            return add(self.d(u), self.d(v))
        if node.op == "-":
            return sub(self.d(u), self.d(v))
        if node.op == "*":  # (u v)' = u' v + u v'
            return add(mul(self.d(u), v), mul(u, self.d(v)))
        if node.op == "/":  # (u / v)' = (u' v - u v') / v^2
            return div(sub(mul(self.d(u), v), mul(u, self.d(v))), power(v, 2.0))
        if node.op == "**":
            return self._power(u, v)
        raise self.refuse(f"'{node.op}'")

    def _power(self, u, v):
        k = value(v)
        if not has_symbol(v):  # (u^k)' = k u^(k-1) u'  (k constant, possibly an expression of pi, e)
            base = power(u, k - 1.0) if k is not None else Bin("**", u, sub(v, num(1.0)))
            return mul(mul(v if k is None else num(k), base), self.d(u))
        # (u^v)' = u^v (v' log u + v u' / u)
        return mul(Bin("**", u, v), add(mul(self.d(v), call("log", u)), div(mul(v, self.d(u)), u)))


def derivatives(key: str, source: "str | float | int", order: int) -> list:
    """``[r, r', ..., r^(order)]`` of the expression ``source`` of ``t``, as expression texts.

    Raises
    ------
    ConfigError
        Naming ``key`` for text the expression language refuses, a name other than ``t``,
        ``pi``, ``e``, or a function without a derivative everywhere.
    """
    tree = parse(key, source, time_names(), allowed=allowed(), fold=False)
    diff = _Derivative(key, str(source).strip())
    out = [tree]
    for _ in range(order):
        out.append(diff.d(out[-1]))
    texts = [text(node) for node in out]
    for t in texts:  # the derivatives must stay within the compiler's limits too
        try:
            parse(key, t, time_names(), fold=False)
        except ConfigError:
            raise ConfigError(
                key, source, f"its derivative up to order {order} grows beyond {table.MAX_LENGTH} characters"
            ) from None
    return texts
