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
