"""The SymPy form of a checked tree (SymPy is imported only when this is called).

Each function is its table row's SymPy form (a name in ``sympy``, or a dotted path such as
``sympy.codegen.cfunctions.log10``); numbers are exact SymPy floats, an exponent written as an
integer a SymPy integer; a name is the SymPy symbol the caller gives for it (default a symbol of
that name).  The tests hold the derivative rules of the table to SymPy's ``diff`` with it.
"""

from __future__ import annotations

import importlib

from . import table
from .tree import Bin, Call, Const, Neg, Num, Sym, int_exponent

__all__ = ["sympy_function", "to_sympy", "from_sympy"]


def clip(a, lo, hi) -> object:
    """The SymPy form of the expression language's ``clip(a, lo, hi)``: ``Min(Max(a, lo), hi)``."""
    import sympy

    return sympy.Min(sympy.Max(a, lo), hi)


def sympy_function(path: str) -> object:
    """The SymPy object of a row's form: ``"sin"`` is ``sympy.sin``, ``"a.b.c"`` is ``c`` of module ``a.b``."""
    import sympy

    if "." not in path:
        return getattr(sympy, path)
    module, name = path.rsplit(".", 1)
    return getattr(importlib.import_module(module), name)


def to_sympy(node, symbols: dict | None = None) -> object:
    """The SymPy expression of a checked tree; ``symbols`` maps names to SymPy symbols."""
    import sympy

    symbols = symbols or {}
    if isinstance(node, Num):
        return sympy.Float(node.value, 17)
    if isinstance(node, Const):
        return getattr(sympy, table.SYMPY_CONSTANTS[node.name])
    if isinstance(node, Sym):
        return symbols.get(node.name) or sympy.Symbol(node.name, real=True)
    if isinstance(node, Neg):
        return -to_sympy(node.arg, symbols)
    if isinstance(node, Bin):
        a = to_sympy(node.left, symbols)
        n = int_exponent(node.right) if node.op == "**" else None
        b = sympy.Integer(n) if n is not None else to_sympy(node.right, symbols)
        return {
            "+": lambda: a + b,
            "-": lambda: a - b,
            "*": lambda: a * b,
            "/": lambda: a / b,
            "%": lambda: sympy.Mod(a, b),
            "**": lambda: a**b,
        }[node.op]()
    if isinstance(node, Call):
        fn = sympy_function(table.FUNCTIONS[node.name].sympy)
        return fn(*(to_sympy(a, symbols) for a in node.args))
    raise TypeError(f"not an expression node: {node!r}")


def from_sympy(expr, names) -> object:
    """The checked tree of a SymPy expression, its symbols named in ``names`` (a
    :class:`~dobtsmc.expr.names.Names`): the way a derived formula (a chain form traced with SymPy)
    becomes an expression of the language, compiled, interpreted and written in C like any other.

    Sums and products are folded left in SymPy's order; ``x**(1/2)`` is ``sqrt(x)``, an integer power
    stays an integer power (a product), a rational number ``p/q`` is ``p / q``.  Raises ``ValueError``
    for a symbol ``names`` lacks or a SymPy function the table has no row for.
    """
    import sympy

    from .tree import Sym, num

    def number(v):
        if isinstance(v, sympy.Rational) and not isinstance(v, sympy.Integer):
            return Bin("/", num(float(v.p)), num(float(v.q)))
        return num(float(v))

    def fold(op, args):
        out = tree(args[0])
        for a in args[1:]:
            out = Bin(op, out, tree(a))
        return out

    reverse = {table.FUNCTIONS[n].sympy.rsplit(".", 1)[-1]: n for n in table.FUNCTIONS}
    constants = {v: k for k, v in table.SYMPY_CONSTANTS.items()}

    def tree(e):
        if e.is_Number:
            return number(e)
        if e.is_Symbol:
            sym = names.get(e.name)
            if sym is None:
                raise ValueError(f"the symbol {e.name!r} is not one of {', '.join(names.names)}")
            return Sym(sym)
        if isinstance(e, sympy.NumberSymbol) and type(e).__name__ in ("Pi", "Exp1"):
            name = constants["pi" if type(e).__name__ == "Pi" else "E"]
            return Const(name, table.CONSTANTS[name])
        if e.is_Add:
            return fold("+", e.args)
        if e.is_Mul:
            if e.args[0] == -1:
                return Neg(fold("*", e.args[1:]) if len(e.args) > 2 else tree(e.args[1]))
            return fold("*", e.args)
        if e.is_Pow:
            base, exp = e.args
            if exp == sympy.Rational(1, 2):
                return Call("sqrt", (tree(base),))
            return Bin("**", tree(base), number(exp) if exp.is_Integer else tree(exp))
        if isinstance(e, sympy.Mod):
            return Bin("%", tree(e.args[0]), tree(e.args[1]))
        name = reverse.get(type(e).__name__)
        if name is None:
            raise ValueError(f"{type(e).__name__} has no row in the function table")
        return Call(name, tuple(tree(a) for a in e.args))

    return tree(sympy.sympify(expr))
