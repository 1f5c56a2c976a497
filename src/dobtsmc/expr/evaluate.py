"""The value of an expression in Python (floats) and on a numpy grid, from its checked tree.

Python floats and the table's Python forms (glibc's functions, as the compiled code calls them)
give the bits of the compiled loop: the step API and the python-control adapter compute a
reference with :func:`value_at`, and the C export is checked against it.  :func:`on_grid`
computes an expression of ``t`` at many times at once with numpy (``dobtsmc check``'s bounds:
close to, not always equal to, the compiled bits).
"""

from __future__ import annotations

import math

import numpy as np

from ..errors import ConfigError
from . import table
from .names import Names, canonical_names, time_names
from .parse import parse
from .power import ipow, ipow_array
from .tree import Bin, Call, Const, Neg, Num, Sym, int_exponent

__all__ = ["evaluate", "value_at", "grid", "on_grid"]


def evaluate(node, values: dict) -> "float | None":
    """The value of a checked tree; ``values`` maps each argument (:data:`~dobtsmc.expr.names.SOURCES`) to
    its number or array.  ``None`` if a symbol has no value.  Python's errors propagate
    (``ZeroDivisionError``, ``OverflowError``, ``ValueError``); a complex power is returned as is."""
    if isinstance(node, (Num, Const)):
        return node.value
    if isinstance(node, Sym):
        return node.symbol.read(values)
    if isinstance(node, Neg):
        v = evaluate(node.arg, values)
        return None if v is None else -v
    if isinstance(node, Bin):
        a, b = evaluate(node.left, values), evaluate(node.right, values)
        if a is None or b is None:
            return None
        n = int_exponent(node.right) if node.op == "**" else None
        return table.OPERATORS[node.op].py(a, b) if n is None else ipow(a, n)
    if isinstance(node, Call):
        args = [evaluate(a, values) for a in node.args]
        return None if any(a is None for a in args) else table.FUNCTIONS[node.name].py(*args)
    raise TypeError(f"not an expression node: {node!r}")


def value_at(text, t: float, x=None, *, names: Names | None = None, **values) -> "float | None":
    """The value of an expression at time ``t`` (and canonical state ``x``, if given), else ``None``.

    ``names``: its name space (default ``t``, and ``x1..xn`` with ``x``); ``values``: the other
    arguments its names read (``u=``, ``p=``, ``xp=``; :data:`~dobtsmc.expr.names.SOURCES`).  Without
    a value for a name it uses, and for text the language refuses, ``None``.  The text is never
    evaluated as code.  An overflow gives ``inf``; a domain or division error gives ``None``, or
    ``nan`` when ``x`` is given (what the compiled loop computes there: ``log(-1)`` is NaN).
    """
    if names is None:
        names = time_names() if x is None else canonical_names(len(x))
    try:
        tree = parse("expression", text, names, fold=False)
    except ConfigError:
        return None
    args = {"t": float(t), "xc": None if x is None else np.asarray(x, dtype=np.float64), **values}
    domain = None if x is None else math.nan
    try:
        value = evaluate(tree, args)
    except OverflowError:
        return math.inf
    except (ArithmeticError, ValueError):
        return domain
    except (TypeError, IndexError, RecursionError):
        return None
    if isinstance(value, complex):
        return domain
    return None if value is None else float(value)


def grid(node, t: np.ndarray) -> "np.ndarray | float":
    """A checked tree of ``t`` alone at every ``t`` at once (numpy, errors as NaN/inf)."""
    if isinstance(node, (Num, Const)):
        return node.value
    if isinstance(node, Sym):
        if node.symbol.source != "t":
            raise TypeError(f"{node.name} is not t")
        return t
    if isinstance(node, Neg):
        return -grid(node.arg, t)
    if isinstance(node, Bin):
        a, b = grid(node.left, t), grid(node.right, t)
        n = int_exponent(node.right) if node.op == "**" else None
        return table.OPERATORS[node.op].numpy(a, b) if n is None else ipow_array(a, n)
    if isinstance(node, Call):
        fn = table.FUNCTIONS[node.name]
        args = [grid(a, t) for a in node.args]
        out = args[0]
        if fn.arity[1] is None:  # min/max of several: pairwise, as Python's
            for a in args[1:]:
                out = fn.numpy_form()(out, a)
            return out
        return fn.numpy_form()(*args)
    raise TypeError(f"not an expression node: {node!r}")


def on_grid(text: str, t, key: str = "reference.r") -> np.ndarray:
    """An expression of ``t`` (a reference or one of its derivatives) at every ``t`` at once: its checked
    tree computed with numpy (:func:`value_at` is the one-point form)."""
    t = np.asarray(t, dtype=np.float64)
    try:
        tree = parse(key, text, time_names(), fold=False)
    except ConfigError:
        raise ConfigError(key, text, "is not an expression of t the check can evaluate") from None
    with np.errstate(all="ignore"):
        return np.broadcast_to(np.asarray(grid(tree, t), float), t.shape)
