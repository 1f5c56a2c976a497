"""The one parser: expression text -> checked tree (:mod:`.tree`), by walking Python's :mod:`ast`.

Nothing is evaluated as text.  Every node not listed is refused; names come from the caller's
name space (:class:`~dobtsmc.expr.names.Names`), functions from the table
(:data:`~dobtsmc.expr.table.FUNCTIONS`).  With ``fold`` the values of constant subtrees are
computed (with the table's Python forms) so that a constant error, such as a division by zero,
is found when the scenario is loaded, not in the run.  Errors are one
:class:`~dobtsmc.errors.ConfigError` naming the key, the text and what is allowed.
"""

from __future__ import annotations

import ast
import difflib
import functools
import math

from ..errors import ConfigError
from . import table
from .names import Names
from .power import ipow
from .tree import Bin, Call, Const, Neg, Node, Num, Sym, int_exponent

__all__ = ["allowed_text", "suggest", "parse"]

_BINOPS = {ast.Add: "+", ast.Sub: "-", ast.Mult: "*", ast.Div: "/", ast.Pow: "**", ast.Mod: "%"}


def allowed_text(names: Names) -> str:
    """What an expression of ``names`` may contain (the end of every message)."""
    listed = ", ".join(names.names)
    return f"arithmetic (+ - * / ** %) on numbers, {listed} and " + ", ".join(sorted(table.FUNCTIONS)) + ", pi, e"


def suggest(word: str, choices) -> str:
    close = difflib.get_close_matches(word, list(choices), n=1, cutoff=0.6)
    return f" (did you mean '{close[0]}'?)" if close else ""


def parse(key: str, text, names: Names, *, allowed: str | None = None, fold: bool = True) -> Node:
    """The checked tree of ``text`` (a string or a number) in the name space ``names``.

    ``allowed``: the end of the messages (default :func:`allowed_text`); ``fold``: find constant
    errors (division by zero, overflow, a domain error) now.  Raises :class:`ConfigError`.
    """
    if isinstance(text, bool) or not isinstance(text, (str, int, float)):
        raise ConfigError(key, text, "must be an expression string: " + (allowed or allowed_text(names)))
    return _parse(key, str(text), names, allowed, fold, tuple(map(id, table.FUNCTIONS.values())))


@functools.lru_cache(maxsize=2048)
def _parse(key: str, src: str, names: Names, allowed, fold: bool, _table: tuple):
    allowed = allowed or allowed_text(names)
    tree = _syntax(key, src, allowed)
    return _Check(key, src, names, allowed, fold).visit(tree.body)[0]


def _syntax(key: str, src: str, allowed: str) -> ast.Expression:
    """The Python syntax tree of ``src`` (length, syntax and depth refused here)."""
    if len(src) > table.MAX_LENGTH:
        raise ConfigError(key, src, f"is {len(src)} characters long; at most {table.MAX_LENGTH}")
    try:
        tree = ast.parse(src.strip(), mode="eval")
    except SyntaxError as exc:
        raise ConfigError(key, src, f"is not a valid expression ({exc.msg}); allowed: {allowed}") from None
    except (RecursionError, MemoryError):  # too deeply nested for the parser
        raise ConfigError(key, src, f"is nested too deeply to parse; at most {table.MAX_DEPTH} levels") from None
    except ValueError as exc:  # e.g. a NUL character
        raise ConfigError(key, src, f"is not a valid expression ({exc})") from None
    stack = [(tree, 0)]
    while stack:  # without recursion: the check is what keeps the walk below shallow
        node, depth = stack.pop()
        if depth > table.MAX_DEPTH:
            raise ConfigError(
                key,
                src,
                f"is nested more than {table.MAX_DEPTH} deep (e.g. a sum of more than "
                f"{table.MAX_DEPTH} terms); split it or simplify it",
            )
        stack.extend((child, depth + 1) for child in ast.iter_child_nodes(node))
    return tree


class _Check:
    """``visit(node) -> (tree node, its value if constant else None)``; refuses what is not handled."""

    def __init__(self, key, src, names, allowed, fold):
        self.key, self.src, self.text = key, src, src.strip()
        self.names, self.allowed, self.fold_values = names, allowed, fold

    def bad(self, what: str, hint: str = ""):
        raise ConfigError(self.key, self.src, f"{what} is not allowed{hint}; allowed: {self.allowed}")

    def fail(self, what: str):  # a constant error: well-formed, but it cannot be computed
        raise ConfigError(self.key, self.src, what)

    def segment(self, node) -> str:
        return ast.get_source_segment(self.text, node) or "?"

    def visit(self, node) -> tuple:
        method = getattr(self, f"visit_{type(node).__name__}", None)
        if method is None:
            self.bad(f"'{type(node).__name__}'")
        return method(node)

    def fold(self, out, orig, func, *values) -> tuple:
        """``(out, func(*values))`` if every operand is a constant (errors found now), else ``(out, None)``."""
        if not self.fold_values or any(v is None for v in values):
            return out, None
        try:
            result = func(*values)
        except ZeroDivisionError:
            self.fail(f"'{self.segment(orig)}' divides by zero")
        except OverflowError:
            self.fail(f"'{self.segment(orig)}' overflows a float")
        except ValueError:
            self.fail(f"'{self.segment(orig)}' is outside the function's domain")
        if isinstance(result, complex) or not math.isfinite(result):
            self.fail(f"'{self.segment(orig)}' gives {result}, not a finite real number")
        return out, float(result)

    def visit_BinOp(self, node) -> tuple:
        op = _BINOPS.get(type(node.op))
        if op is None:
            self.bad(f"operator '{type(node.op).__name__}'")
        left, a = self.visit(node.left)
        right, b = self.visit(node.right)
        if op in ("/", "%") and b == 0.0:
            self.fail(f"'{self.segment(node)}' divides by zero")
        n = int_exponent(right) if op == "**" else None
        func = table.OPERATORS[op].py if n is None else (lambda x, _: ipow(x, n))
        return self.fold(Bin(op, left, right), node, func, a, b)

    def visit_UnaryOp(self, node) -> tuple:
        if not isinstance(node.op, (ast.UAdd, ast.USub)):
            self.bad(f"operator '{type(node.op).__name__}'")
        arg, v = self.visit(node.operand)
        if isinstance(node.op, ast.UAdd):  # +a is a
            return arg, v
        return Neg(arg), (None if v is None else -v)

    def visit_Constant(self, node) -> tuple:
        if isinstance(node.value, bool) or not isinstance(node.value, (int, float)):
            self.bad(f"constant {node.value!r}")
        if isinstance(node.value, int) and abs(node.value) > 10**300:
            self.fail(f"an integer literal of {len(str(abs(node.value)))} digits is too large for a float")
        if not math.isfinite(float(node.value)):
            self.fail(f"the number {self.segment(node)} is too large for a float")
        value = float(node.value)
        return Num(value), value

    def visit_Name(self, node) -> tuple:
        why = self.names.why_ambiguous(node.id)
        if why is not None:
            self.fail(f"the name '{node.id}' is ambiguous ({why}); rename the plant's parameter")
        sym = self.names.get(node.id)
        if sym is not None:
            return Sym(sym), None
        if node.id in table.CONSTANTS:
            value = table.CONSTANTS[node.id]
            return Const(node.id, value), value
        choices = [*self.names.names, *table.CONSTANTS]
        self.bad(f"name '{node.id}'", suggest(node.id, choices))

    def visit_Call(self, node) -> tuple:
        if not isinstance(node.func, ast.Name):
            self.bad(f"call of '{ast.unparse(node.func)}'")
        name = node.func.id
        fn = table.FUNCTIONS.get(name)
        if fn is None or node.keywords:
            if fn is None:
                self.bad(f"{name}()", suggest(name, table.FUNCTIONS))
            self.bad(f"{name}() with keyword arguments")
        lo, hi = fn.arity
        if len(node.args) < lo or (hi is not None and len(node.args) > hi):
            need = table.arity_text(fn)
            plural = "" if need == "1" else "s"
            self.fail(
                f"'{self.segment(node)}' calls {name}() with {len(node.args)} arguments; "
                f"{name} takes {need} argument{plural}"
            )
        parts = [self.visit(a) for a in node.args]
        return self.fold(Call(name, tuple(p[0] for p in parts)), node, fn.py, *(p[1] for p in parts))
