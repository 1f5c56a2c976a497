"""Disturbance expressions: checked with :mod:`ast`, never evaluated as text.

An expression is arithmetic (``+ - * / ** %``, unary ``+ -``, parentheses) on
numbers, ``t``, the canonical states ``x1..xn`` and the functions/constants in
:data:`FUNCTIONS` / :data:`CONSTANTS`.  The checked tree is rewritten into numba
source (``x1 -> xc[0]``, ``sin -> math.sin``); nothing else is ever executed.
"""

from __future__ import annotations

import ast
import math
import operator

import numpy as np

from .errors import ConfigError

FUNCTIONS = {
    "sin": "math.sin",
    "cos": "math.cos",
    "tan": "math.tan",
    "exp": "math.exp",
    "log": "math.log",
    "sqrt": "math.sqrt",
    "tanh": "math.tanh",
    "sinh": "math.sinh",
    "cosh": "math.cosh",
    "atan": "math.atan",
    "asin": "math.asin",
    "acos": "math.acos",
    "atan2": "math.atan2",
    "abs": "abs",
    "min": "min",
    "max": "max",
    "sign": "sgn",
    "floor": "math.floor",
    "ceil": "math.ceil",
}
CONSTANTS = {"pi": repr(math.pi), "e": repr(math.e)}
_BINOPS = (ast.Add, ast.Sub, ast.Mult, ast.Div, ast.Pow, ast.Mod)
# number of arguments of each function: (min, max); max None = any number
ARITY = {name: (1, 1) for name in FUNCTIONS}
ARITY.update({"atan2": (2, 2), "min": (2, None), "max": (2, None)})
MAX_LENGTH = 10_000  # characters of an expression
MAX_DEPTH = 200  # nesting of the expression tree (a 2000-term sum is 2000 deep)
_FOLD_FUNCS = {name: getattr(math, name) for name in FUNCTIONS if hasattr(math, name)}
_FOLD_FUNCS.update({"abs": abs, "min": min, "max": max, "sign": lambda v: float((v > 0) - (v < 0))})
_UNOPS = (ast.UAdd, ast.USub)
ALLOWED = "arithmetic (+ - * / ** %) on numbers, t, {states} and " + ", ".join(sorted(FUNCTIONS)) + ", pi, e"


def compile_expression(key, text, n, consts=None) -> str:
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
    src, tree = _parse(key, text, allowed)
    out = _Rewrite(key, src, states, allowed, consts).visit(tree)
    return "(" + ast.unparse(out.body) + ")"


def _parse(key, text, allowed):
    """The source text and its checked :mod:`ast` tree (length, syntax and depth refused here)."""
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise ConfigError(key, text, "must be an expression string: " + allowed)
    src = str(text)
    if len(src) > MAX_LENGTH:
        raise ConfigError(key, src, f"is {len(src)} characters long; at most {MAX_LENGTH}")
    try:
        tree = ast.parse(src.strip(), mode="eval")
    except SyntaxError as exc:
        raise ConfigError(key, src, f"is not a valid expression ({exc.msg}); allowed: {allowed}") from None
    except (RecursionError, MemoryError):  # too deeply nested for the parser
        raise ConfigError(key, src, f"is nested too deeply to parse; at most {MAX_DEPTH} levels") from None
    except ValueError as exc:  # e.g. a NUL character
        raise ConfigError(key, src, f"is not a valid expression ({exc})") from None
    _check_depth(key, src, tree)
    return src, tree


class _Rewrite(ast.NodeTransformer):
    """Refuse every node not handled below; rewrite the rest into numba source, folding constants.

    A node whose value is known at load carries it as ``_const`` (so that constant errors, such as a
    division by zero, are found when the scenario is loaded, not in the run).
    """

    def __init__(self, key, src, states, allowed, consts):
        self.key, self.src, self.text = key, src, src.strip()
        self.states, self.allowed, self.consts = states, allowed, consts

    def bad(self, node, what):
        raise ConfigError(self.key, self.src, f"{what} is not allowed; allowed: {self.allowed}")

    def fail(self, what):  # a constant error: the expression is well-formed but cannot be computed
        raise ConfigError(self.key, self.src, what)

    def segment(self, node):
        """The source text of an original node (for messages)."""
        return ast.get_source_segment(self.text, node) or "?"

    def fold(self, node, orig, func, *args):
        """Evaluate a subtree whose operands are all constants (to find constant errors at load)."""
        values = [getattr(a, "_const", None) for a in args]
        if any(v is None for v in values):
            return node
        try:
            value = func(*values)
        except ZeroDivisionError:
            self.fail(f"'{self.segment(orig)}' divides by zero")
        except OverflowError:
            self.fail(f"'{self.segment(orig)}' overflows a float")
        except ValueError:
            self.fail(f"'{self.segment(orig)}' is outside the function's domain")
        if isinstance(value, complex) or not math.isfinite(value):
            self.fail(f"'{self.segment(orig)}' gives {value}, not a finite real number")
        node._const = float(value)
        return node

    def generic_visit(self, node):  # anything not handled below is refused
        self.bad(node, f"'{type(node).__name__}'")

    def visit_Expression(self, node):
        node.body = self.visit(node.body)
        return node

    def visit_BinOp(self, node):
        if not isinstance(node.op, _BINOPS):
            self.bad(node, f"operator '{type(node.op).__name__}'")
        node.left = self.visit(node.left)
        node.right = self.visit(node.right)
        right = getattr(node.right, "_const", None)
        if isinstance(node.op, (ast.Div, ast.Mod)) and right == 0.0:
            self.fail(f"'{self.segment(node)}' divides by zero")
        return self.fold(node, node, _BINOP_FUNCS[type(node.op)], node.left, node.right)

    def visit_UnaryOp(self, node):
        if not isinstance(node.op, _UNOPS):
            self.bad(node, f"operator '{type(node.op).__name__}'")
        node.operand = self.visit(node.operand)
        sign = -1.0 if isinstance(node.op, ast.USub) else 1.0
        return self.fold(node, node, lambda v: sign * v, node.operand)

    def visit_Constant(self, node):
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            self.bad(node, f"constant {node.value!r}")
        if isinstance(node.value, int) and abs(node.value) > 10**300:
            self.fail(f"an integer literal of {len(str(abs(node.value)))} digits is too large for a float")
        if not math.isfinite(float(node.value)):
            self.fail(f"the number {self.segment(node)} is too large for a float")
        value = float(node.value)
        if self.consts is None:
            out = ast.Constant(value)
        else:  # a runtime value: the compiled code depends on the expression's structure only
            self.consts.append(value)
            out = ast.Subscript(ast.Name("dc", ast.Load()), ast.Constant(len(self.consts) - 1), ast.Load())
        out._const = value
        return out

    def visit_Name(self, node):
        if node.id == "t":
            return ast.Name("t", ast.Load())
        if node.id in self.states:
            return ast.Subscript(ast.Name("xc", ast.Load()), ast.Constant(int(node.id[1:]) - 1), ast.Load())
        if node.id in CONSTANTS:
            out = ast.Constant(float(CONSTANTS[node.id]))
            out._const = out.value
            return out
        self.bad(node, f"name '{node.id}'")

    def visit_Call(self, node):
        if not isinstance(node.func, ast.Name) or node.func.id not in FUNCTIONS or node.keywords:
            name = node.func.id if isinstance(node.func, ast.Name) else ast.unparse(node.func)
            self.bad(node, f"call of '{name}'")
        lo, hi = ARITY[node.func.id]
        if len(node.args) < lo or (hi is not None and len(node.args) > hi):
            need = f"{lo}" if lo == hi else (f"at least {lo}" if hi is None else f"{lo} to {hi}")
            plural = "" if need == "1" else "s"
            self.fail(f"'{self.segment(node)}': {node.func.id} takes {need} argument{plural}, not {len(node.args)}")
        args = [self.visit(a) for a in node.args]
        fn = ast.parse(FUNCTIONS[node.func.id], mode="eval").body
        return self.fold(ast.Call(fn, args, []), node, _FOLD_FUNCS[node.func.id], *args)


_BINOP_FUNCS = {
    ast.Add: operator.add,
    ast.Sub: operator.sub,
    ast.Mult: operator.mul,
    ast.Div: operator.truediv,
    ast.Pow: operator.pow,
    ast.Mod: operator.mod,
}


def _check_depth(key, src, tree):
    """Refuse trees nested deeper than :data:`MAX_DEPTH` (checked without recursion)."""
    stack = [(tree, 0)]
    while stack:
        node, depth = stack.pop()
        if depth > MAX_DEPTH:
            raise ConfigError(
                key,
                src,
                f"is nested more than {MAX_DEPTH} deep (e.g. a sum of more than "
                f"{MAX_DEPTH} terms); split it or simplify it",
            )
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))


def value_at(text, t: float, x=None) -> "float | None":
    """The value of a checked expression at time ``t`` (and canonical state ``x``, if given), else ``None``.

    Without ``x`` only an expression of ``t`` alone has a value.  Interprets the syntax tree
    with the same operator and function tables as the constant folding of
    :func:`compile_expression` (numbers, ``t``, ``x1..xn``, ``pi``, ``e``, arithmetic, the
    allowed functions); the text is never evaluated as code.  An overflow gives ``inf``; a
    domain or division error gives ``None``, or ``nan`` when ``x`` is given (what the
    compiled loop computes there: ``log(-1)`` is NaN).
    """
    names = {"t": t, **{k: float(v) for k, v in CONSTANTS.items()}}
    if x is not None:
        names.update({f"x{i + 1}": float(v) for i, v in enumerate(x)})

    def ev(node):
        if isinstance(node, ast.Constant):
            return float(node.value)
        if isinstance(node, ast.Name):
            return names.get(node.id)
        if isinstance(node, ast.UnaryOp):
            v = ev(node.operand)
            return None if v is None else (-v if isinstance(node.op, ast.USub) else v)
        if isinstance(node, ast.BinOp):
            a, b = ev(node.left), ev(node.right)
            return None if a is None or b is None else _BINOP_FUNCS[type(node.op)](a, b)
        if isinstance(node, ast.Call):
            args = [ev(a) for a in node.args]
            return None if any(a is None for a in args) else _FOLD_FUNCS[node.func.id](*args)
        return None

    domain = None if x is None else math.nan
    try:
        value = ev(ast.parse(str(text).strip(), mode="eval").body)
    except OverflowError:
        return math.inf
    except (ArithmeticError, ValueError):
        return domain
    except (TypeError, AttributeError, KeyError, RecursionError):
        return None
    if isinstance(value, complex):
        return domain
    return None if value is None else float(value)


def expression_code(plant, expressions: dict, sources: list | None = None, reference: tuple = ()) -> tuple:
    """``(body, constants)``: the engine's ``disturbances`` body and the numbers it reads from ``dc``;
    ``sources``, if given, receives each expression's checked source.

    ``reference``: the texts of ``r, r', ..., r^(n)`` (:func:`dobtsmc.expr_diff.derivatives`),
    written after the disturbances (``w[len(plant.input_names) + k]``, their switch-on times ``-inf``).
    """
    consts: list = []
    lines = []
    items = [(f"disturbance.{name}", expressions.get(name, "0")) for name in plant.input_names]
    items += [("reference.r", text) for text in reference]
    for i, (key, text) in enumerate(items):
        src = compile_expression(key, text, plant.n, consts)
        if sources is not None:
            sources.append(src)
        lines.append(f"    w[{i}] = {src} if t >= on[{i}] else 0.0")
    return "\n".join(lines or ["    pass"]), np.array(consts or [0.0], dtype=np.float64)
