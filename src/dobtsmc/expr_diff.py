"""Symbolic time derivatives of a reference expression ``r(t)``, in the expression language.

Tracking in error coordinates (``e_1 = x_1 - r``, ``e_i = x_i - r^(i-1)``; not in the
paper) needs ``r, r', ..., r^(n)``.  A reference given as an expression of ``t`` is
differentiated here, by the chain rule over :data:`dobtsmc.expr.FUNCTIONS`, into new
expression texts: they go through the same checked compiler
(:func:`dobtsmc.expr.compile_expression`) as every other expression, so nothing is
evaluated as text and the C translation sees ordinary expressions.

Functions without a derivative everywhere (``abs``, ``sign``, ``min``, ``max``,
``floor``, ``ceil``, ``%``) are refused with one line naming the key: a piecewise
command belongs in ``reference.steps`` (shaped by the prefilter).
"""

from __future__ import annotations

import ast

from .errors import ConfigError
from .expr import CONSTANTS, FUNCTIONS, MAX_DEPTH, MAX_LENGTH

NOT_SMOOTH = ("abs", "sign", "min", "max", "floor", "ceil")
SMOOTH = tuple(sorted(set(FUNCTIONS) - set(NOT_SMOOTH)))  # the functions a reference may use
ALLOWED = "a smooth expression of t: arithmetic (+ - * / **) on numbers, t and " + ", ".join(SMOOTH)


def _num(v: float) -> ast.expr:
    return ast.Constant(float(v)) if v >= 0 else ast.UnaryOp(ast.USub(), ast.Constant(float(-v)))


def _value(node: ast.expr) -> "float | None":
    """The number a node is, or None."""
    if isinstance(node, ast.Constant) and isinstance(node.value, (int, float)) and not isinstance(node.value, bool):
        return float(node.value)
    if isinstance(node, ast.UnaryOp) and isinstance(node.op, ast.USub):
        v = _value(node.operand)
        return None if v is None else -v
    return None


def _add(a: ast.expr, b: ast.expr) -> ast.expr:
    va, vb = _value(a), _value(b)
    if va is not None and vb is not None:
        return _num(va + vb)
    if va == 0.0:
        return b
    if vb == 0.0:
        return a
    return ast.BinOp(a, ast.Add(), b)


def _neg(a: ast.expr) -> ast.expr:
    va = _value(a)
    if va is not None:
        return _num(-va)
    if isinstance(a, ast.UnaryOp) and isinstance(a.op, ast.USub):
        return a.operand
    return ast.UnaryOp(ast.USub(), a)


def _sub(a: ast.expr, b: ast.expr) -> ast.expr:
    return _add(a, _neg(b)) if _value(b) is not None else (_neg(b) if _value(a) == 0.0 else ast.BinOp(a, ast.Sub(), b))


def _mul(a: ast.expr, b: ast.expr) -> ast.expr:
    va, vb = _value(a), _value(b)
    if va is not None and vb is not None:
        return _num(va * vb)
    if va == 0.0 or vb == 0.0:
        return _num(0.0)
    if va == 1.0:
        return b
    if vb == 1.0:
        return a
    return ast.BinOp(a, ast.Mult(), b)


def _div(a: ast.expr, b: ast.expr) -> ast.expr:
    if _value(a) == 0.0:
        return _num(0.0)
    return a if _value(b) == 1.0 else ast.BinOp(a, ast.Div(), b)


def _pow(a: ast.expr, k: float) -> ast.expr:
    return _num(1.0) if k == 0.0 else (a if k == 1.0 else ast.BinOp(a, ast.Pow(), _num(k)))


def _call(name: str, *args: ast.expr) -> ast.expr:
    return ast.Call(ast.Name(name, ast.Load()), list(args), [])


def _has_t(node: ast.expr) -> bool:
    return any(isinstance(n, ast.Name) and n.id == "t" for n in ast.walk(node))


class _Derivative:
    """``d/dt`` of a checked tree; ``key`` and ``text`` name the expression in errors."""

    def __init__(self, key: str, text: str):
        self.key, self.text = key, text

    def refuse(self, what: str) -> ConfigError:
        return ConfigError(
            self.key,
            self.text,
            f"{what} has no derivative everywhere; for a piecewise command use reference.steps "
            f"(a prefiltered step sequence); allowed here: {ALLOWED}",
        )

    def d(self, node: ast.expr) -> ast.expr:
        if _value(node) is not None:
            return _num(0.0)
        if isinstance(node, ast.Name):
            if node.id == "t":
                return _num(1.0)
            if node.id in CONSTANTS:
                return _num(0.0)
            raise ConfigError(self.key, self.text, f"{node.id!r} is not allowed: {ALLOWED}")
        if isinstance(node, ast.UnaryOp) and isinstance(node.op, (ast.UAdd, ast.USub)):
            du = self.d(node.operand)
            return du if isinstance(node.op, ast.UAdd) else _neg(du)
        if isinstance(node, ast.BinOp):
            return self._binop(node)
        if isinstance(node, ast.Call) and isinstance(node.func, ast.Name):
            return self._call(node.func.id, node.args)
        raise ConfigError(self.key, self.text, f"is not allowed: {ALLOWED}")

    def _binop(self, node: ast.BinOp) -> ast.expr:
        u, v = node.left, node.right
        if isinstance(node.op, ast.Add):
            return _add(self.d(u), self.d(v))
        if isinstance(node.op, ast.Sub):
            return _sub(self.d(u), self.d(v))
        if isinstance(node.op, ast.Mult):  # (u v)' = u' v + u v'
            return _add(_mul(self.d(u), v), _mul(u, self.d(v)))
        if isinstance(node.op, ast.Div):  # (u / v)' = (u' v - u v') / v^2
            return _div(_sub(_mul(self.d(u), v), _mul(u, self.d(v))), _pow(v, 2.0))
        if isinstance(node.op, ast.Pow):
            return self._power(u, v)
        raise self.refuse("'%'")

    def _power(self, u: ast.expr, v: ast.expr) -> ast.expr:
        k = _value(v)
        if not _has_t(v):  # (u^k)' = k u^(k-1) u'  (k constant, possibly an expression of pi, e)
            base = _pow(u, k - 1.0) if k is not None else ast.BinOp(u, ast.Pow(), _sub(v, _num(1.0)))
            return _mul(_mul(v if k is None else _num(k), base), self.d(u))
        # (u^v)' = u^v (v' log u + v u' / u)
        return _mul(ast.BinOp(u, ast.Pow(), v), _add(_mul(self.d(v), _call("log", u)), _div(_mul(v, self.d(u)), u)))

    def _call(self, name: str, args: list) -> ast.expr:
        if name in NOT_SMOOTH:
            raise self.refuse(f"{name}()")
        if name not in SMOOTH:
            raise ConfigError(self.key, self.text, f"{name}() is not allowed: {ALLOWED}")
        arity = 2 if name == "atan2" else 1
        if len(args) != arity:  # open('x', 'w'), sin(t, t), atan2(t): one line, not an unpacking error
            raise ConfigError(self.key, self.text, f"{name}() with {len(args)} arguments is not allowed: {ALLOWED}")
        if name == "atan2":  # atan2(y, x)' = (x y' - y x') / (x^2 + y^2)
            y, x = args
            return _div(_sub(_mul(x, self.d(y)), _mul(y, self.d(x))), _add(_pow(x, 2.0), _pow(y, 2.0)))
        (u,) = args
        du = self.d(u)
        if _value(du) == 0.0:
            return _num(0.0)
        one = _num(1.0)
        outer = {
            "sin": lambda: _call("cos", u),
            "cos": lambda: _neg(_call("sin", u)),
            "tan": lambda: _div(one, _pow(_call("cos", u), 2.0)),
            "exp": lambda: _call("exp", u),
            "log": lambda: _div(one, u),
            "sqrt": lambda: _div(one, _mul(_num(2.0), _call("sqrt", u))),
            "tanh": lambda: _sub(one, _pow(_call("tanh", u), 2.0)),
            "sinh": lambda: _call("cosh", u),
            "cosh": lambda: _call("sinh", u),
            "atan": lambda: _div(one, _add(one, _pow(u, 2.0))),
            "asin": lambda: _div(one, _call("sqrt", _sub(one, _pow(u, 2.0)))),
            "acos": lambda: _neg(_div(one, _call("sqrt", _sub(one, _pow(u, 2.0))))),
        }
        if name not in outer:
            raise ConfigError(self.key, self.text, f"{name}() is not allowed: {ALLOWED}")
        return _mul(outer[name](), du)


def _depth(node: ast.AST) -> int:
    return 1 + max((_depth(c) for c in ast.iter_child_nodes(node)), default=0)


def derivatives(key: str, text: "str | float | int", order: int) -> list:
    """``[r, r', ..., r^(order)]`` of the expression ``text`` of ``t``, as expression texts.

    Raises
    ------
    ConfigError
        Naming ``key`` for text the expression language refuses, a name other than ``t``,
        ``pi``, ``e``, or a function without a derivative everywhere.
    """
    src = str(text).strip()
    if len(src) > MAX_LENGTH:
        raise ConfigError(key, text, f"must be at most {MAX_LENGTH} characters")
    try:
        tree = ast.parse(src, mode="eval").body
    except SyntaxError:
        raise ConfigError(key, text, f"must be an expression: {ALLOWED}") from None
    diff = _Derivative(key, src)
    out = [tree]
    for _ in range(order):
        out.append(diff.d(out[-1]))
    texts = [ast.unparse(node) for node in out]
    for node, t in zip(out, texts):  # the derivatives must stay within the compiler's limits too
        if len(t) > MAX_LENGTH or _depth(node) > MAX_DEPTH:
            raise ConfigError(key, text, f"its derivative up to order {order} grows beyond {MAX_LENGTH} characters")
    return texts
