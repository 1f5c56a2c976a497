"""Disturbance expressions: checked with :mod:`ast`, never evaluated as text.

An expression is arithmetic (``+ - * / ** %``, unary ``+ -``, parentheses) on
numbers, ``t``, the canonical states ``x1..xn`` and the functions/constants in
:data:`FUNCTIONS` / :data:`CONSTANTS`.  The checked tree is rewritten into numba
source (``x1 -> xc[0]``, ``sin -> math.sin``); nothing else is ever executed.
"""
from __future__ import annotations

import ast
import math

from .errors import ConfigError

FUNCTIONS = {
    "sin": "math.sin", "cos": "math.cos", "tan": "math.tan", "exp": "math.exp",
    "log": "math.log", "sqrt": "math.sqrt", "tanh": "math.tanh", "sinh": "math.sinh",
    "cosh": "math.cosh", "atan": "math.atan", "asin": "math.asin", "acos": "math.acos",
    "atan2": "math.atan2", "abs": "abs", "min": "min", "max": "max", "sign": "sgn",
    "floor": "math.floor", "ceil": "math.ceil",
}
CONSTANTS = {"pi": repr(math.pi), "e": repr(math.e)}
_BINOPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Mod)
_UNOPS = (ast.UAdd, ast.USub)
ALLOWED = "arithmetic (+ - * / ** %) on numbers, t, {states} and " + ", ".join(sorted(FUNCTIONS)) + ", pi, e"


def compile_expression(key, text, n, consts=None):
    """Check ``text`` and return numba-ready Python source for it.

    Parameters
    ----------
    key : str
        Scenario key (for the error message), e.g. ``"disturbance.d1"``.
    text : str or number
        The expression.
    n : int
        Number of canonical states (``x1..xn`` allowed).
    consts : list, optional
        If given, every numeric literal is appended to it and written as ``dc[i]`` (its
        index in the list): the compiled code then depends on the expression's structure
        only, and changing a number never recompiles.

    Raises
    ------
    ConfigError
        Naming the key, the text and what is allowed.
    """
    states = [f"x{i}" for i in range(1, n + 1)]
    allowed = ALLOWED.format(states=", ".join(states))
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise ConfigError(key, text, "must be an expression string: " + allowed)
    src = str(text)
    try:
        tree = ast.parse(src.strip(), mode="eval")
    except SyntaxError as exc:
        raise ConfigError(key, src, f"is not a valid expression ({exc.msg}); allowed: {allowed}") from None

    def bad(node, what):
        raise ConfigError(key, src, f"{what} is not allowed; allowed: {allowed}")

    class Rewrite(ast.NodeTransformer):
        def generic_visit(self, node):  # anything not handled below is refused
            bad(node, f"'{type(node).__name__}'")

        def visit_Expression(self, node):
            node.body = self.visit(node.body)
            return node

        def visit_BinOp(self, node):
            if not isinstance(node.op, _BINOPS):
                bad(node, f"operator '{type(node.op).__name__}'")
            node.left = self.visit(node.left)
            node.right = self.visit(node.right)
            return node

        def visit_UnaryOp(self, node):
            if not isinstance(node.op, _UNOPS):
                bad(node, f"operator '{type(node.op).__name__}'")
            node.operand = self.visit(node.operand)
            return node

        def visit_Constant(self, node):
            if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
                bad(node, f"constant {node.value!r}")
            if consts is None:
                return ast.Constant(float(node.value))
            consts.append(float(node.value))
            return ast.Subscript(ast.Name("dc", ast.Load()), ast.Constant(len(consts) - 1), ast.Load())

        def visit_Name(self, node):
            if node.id == "t":
                return ast.Name("t", ast.Load())
            if node.id in states:
                return ast.Subscript(ast.Name("xc", ast.Load()), ast.Constant(int(node.id[1:]) - 1), ast.Load())
            if node.id in CONSTANTS:
                return ast.Constant(float(CONSTANTS[node.id]))
            bad(node, f"name '{node.id}'")

        def visit_Call(self, node):
            if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS or node.keywords:
                name = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
                bad(node, f"call of '{name}'")
            args = [self.visit(a) for a in node.args]
            fn = ast.parse(FUNCTIONS[node.func.id], mode="eval").body
            return ast.Call(fn, args, [])

    out = Rewrite().visit(tree)
    return "(" + ast.unparse(out.body) + ")"
