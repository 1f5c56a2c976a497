"""The checked syntax tree of an expression, its text, and the algebra that builds new trees.

Every form of an expression is written from this tree (:mod:`.parse` makes it): the compiled
numba text, the interpreter's program, the C text, the Python and numpy values, the SymPy
form and the derivative.  A number written in the text is a :class:`Num` (a runtime value of
the compiled code, so that changing it never compiles); ``pi`` and ``e`` are :class:`Const`;
a name is a :class:`Sym` of the caller's name space; a call holds the function's *name*, looked
up in :data:`dobtsmc.expr.table.FUNCTIONS` by every consumer.

The algebra (:func:`add`, :func:`mul`, ...) simplifies only what is exact: a number plus a
number, a zero or a one operand, a double negation (the derivative's rules).
"""

from __future__ import annotations

import ast
from collections.abc import Iterator
from dataclasses import dataclass

__all__ = [
    "Num",
    "Const",
    "Sym",
    "Neg",
    "Bin",
    "Call",
    "Node",
    "MAX_INT_POWER",
    "int_exponent",
    "value",
    "walk",
    "to_ast",
    "text",
    "num",
    "add",
    "neg",
    "sub",
    "mul",
    "div",
    "power",
    "call",
    "has_symbol",
]


@dataclass(frozen=True, eq=False)
class Num:
    value: float


@dataclass(frozen=True, eq=False)
class Const:
    name: str
    value: float


@dataclass(frozen=True, eq=False)
class Sym:
    symbol: object  # names.Symbol

    @property
    def name(self) -> str:
        return self.symbol.name


@dataclass(frozen=True, eq=False)
class Neg:
    arg: object


@dataclass(frozen=True, eq=False)
class Bin:
    op: str  # one of table.OPERATORS: + - * / % **
    left: object
    right: object


@dataclass(frozen=True, eq=False)
class Call:
    name: str
    args: tuple


Node = Num | Const | Sym | Neg | Bin | Call

MAX_INT_POWER = 0x10000  # beyond it an integer power is pow() (numba's own cut-off)


def int_exponent(node) -> "int | None":
    """The integer ``n`` of a power ``a ** n`` whose exponent is written as an integer (a number, maybe
    signed, with an integral value: ``3``, ``-2``, ``2.0``) of at most :data:`MAX_INT_POWER`, else ``None``.

    Such a power is a product (binary exponentiation, :func:`dobtsmc.expr.power.ipow`) in every form
    of the expression, as numba computes ``x ** 3`` in a plant file; any other power is ``pow()``.
    """
    v = value(node)
    if v is None or not float(v).is_integer() or abs(v) > MAX_INT_POWER:
        return None
    return int(v)


def value(node) -> "float | None":
    """The number a node is (a :class:`Num` or a negated one), or ``None``."""
    if isinstance(node, Num):
        return node.value
    if isinstance(node, Neg):
        v = value(node.arg)
        return None if v is None else -v
    return None


def walk(node: Node) -> Iterator[Node]:
    """Every node of a tree (iterative: a tree may be hundreds deep)."""
    todo = [node]
    while todo:
        n = todo.pop()
        yield n
        if isinstance(n, Neg):
            todo.append(n.arg)
        elif isinstance(n, Bin):
            todo += [n.right, n.left]
        elif isinstance(n, Call):
            todo += reversed(n.args)


_AST_OPS = {"+": ast.Add, "-": ast.Sub, "*": ast.Mult, "/": ast.Div, "%": ast.Mod, "**": ast.Pow}


def to_ast(node) -> ast.expr:
    """The Python syntax tree of the same expression (for its text)."""
    if isinstance(node, Num):
        return ast.Constant(float(node.value))
    if isinstance(node, (Const, Sym)):
        return ast.Name(node.name, ast.Load())
    if isinstance(node, Neg):
        return ast.UnaryOp(ast.USub(), to_ast(node.arg))
    if isinstance(node, Bin):
        return ast.BinOp(to_ast(node.left), _AST_OPS[node.op](), to_ast(node.right))
    if isinstance(node, Call):
        return ast.Call(ast.Name(node.name, ast.Load()), [to_ast(a) for a in node.args], [])
    raise TypeError(f"not an expression node: {node!r}")


def text(node) -> str:
    """The expression language's text of a tree (parsing it gives the same tree)."""
    return ast.unparse(to_ast(node))


# ----------------------------------------------------------------------------- the algebra
def num(v: float) -> Node:
    return Num(float(v)) if v >= 0 else Neg(Num(float(-v)))


def add(a, b) -> Node:
    va, vb = value(a), value(b)
    if va is not None and vb is not None:
        return num(va + vb)
    if va == 0.0:
        return b
    if vb == 0.0:
        return a
    return Bin("+", a, b)


def neg(a) -> Node:
    va = value(a)
    if va is not None:
        return num(-va)
    if isinstance(a, Neg):
        return a.arg
    return Neg(a)


def sub(a, b) -> Node:
    if value(b) is not None:
        return add(a, neg(b))
    return neg(b) if value(a) == 0.0 else Bin("-", a, b)


def mul(a, b) -> Node:
    va, vb = value(a), value(b)
    if va is not None and vb is not None:
        return num(va * vb)
    if va == 0.0 or vb == 0.0:
        return num(0.0)
    if va == 1.0:
        return b
    if vb == 1.0:
        return a
    return Bin("*", a, b)


def div(a, b) -> Node:
    if value(a) == 0.0:
        return num(0.0)
    return a if value(b) == 1.0 else Bin("/", a, b)


def power(a, k: float) -> Node:
    """``a ** k`` for a number ``k``."""
    return num(1.0) if k == 0.0 else (a if k == 1.0 else Bin("**", a, num(k)))


def call(name: str, *args) -> Node:
    return Call(name, tuple(args))


def has_symbol(node) -> bool:
    return any(isinstance(n, Sym) for n in walk(node))
