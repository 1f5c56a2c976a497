"""The compiled form: a checked tree as numba source, and the loop's ``disturbances`` function.

The text is fully parenthesised (the tree's order of operations, so the bits are those of
:func:`~dobtsmc.expr.evaluate.evaluate`); a name is the argument it reads (``x1 -> xc[0]``,
``L -> p[2]``, ``u``), a function its numba form (``sin -> math.sin``).  Numbers are read from
the runtime array ``dc`` when a list ``consts`` is given, so the compiled code depends on the
expression's structure only and a changed number never compiles.  An exponent written as an
integer stays in the text as an integer literal (``x1 ** 3``: numba's integer power, the
product, :mod:`.power`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from . import table
from .names import Names, canonical_names, time_names
from .parse import parse
from .tree import Bin, Call, Const, Neg, Num, Sym, int_exponent

__all__ = [
    "ARGUMENTS",
    "numba_source",
    "compile_expression",
    "LoopCode",
    "loop_code",
    "expression_code",
    "disturbances_source",
]

ARGUMENTS = "t, xp, xc, u, p, on, dc, w"  # of the loop's disturbances(): names.SOURCES, then on, dc, w


def numba_source(node, consts: list | None = None) -> str:
    """Numba-ready Python source of a checked tree (``consts``: numbers become ``dc[i]``, appended)."""
    if isinstance(node, Num):
        if consts is None:
            return repr(float(node.value))
        consts.append(float(node.value))
        return f"dc[{len(consts) - 1}]"
    if isinstance(node, Const):
        return repr(float(node.value))
    if isinstance(node, Sym):
        sym = node.symbol
        return sym.source if sym.index is None else f"{sym.source}[{sym.index}]"
    if isinstance(node, Neg):
        return f"(-{numba_source(node.arg, consts)})"
    if isinstance(node, Bin):
        left = numba_source(node.left, consts)
        n = int_exponent(node.right) if node.op == "**" else None
        right = numba_source(node.right, consts) if n is None else str(n)
        return f"({left} {node.op} {right})"
    if isinstance(node, Call):
        fn = table.FUNCTIONS[node.name]
        return f"{fn.numba}({', '.join(numba_source(a, consts) for a in node.args)})"
    raise TypeError(f"not an expression node: {node!r}")


def compile_expression(key, text, n: int | None = None, consts=None, *, names: Names | None = None) -> str:
    """Check ``text`` and return numba-ready Python source for it.

    Parameters
    ----------
    key : str
        Scenario key (for the error message), e.g. ``"disturbance.d1"``.
    text : str or number
        The expression.
    n : int, optional
        Number of canonical states: the name space ``t, x1..xn`` (when ``names`` is not given).
    consts : list, optional
        If given, every numeric literal is appended to it and written as ``dc[i]`` (its
        index in the list): the compiled code then depends on the expression's structure
        only, and changing a number never recompiles.
    names : Names, optional
        The name space (:mod:`dobtsmc.expr.names`), e.g. a plant's ``expression_names()``.

    Raises
    ------
    ConfigError
        Naming the key, the text and what is allowed.
    """
    if names is None:
        names = canonical_names(int(n or 0))
    return numba_source(parse(key, text, names), consts)


@dataclass(frozen=True)
class LoopCode:
    """The expressions of one run: the ``disturbances`` body, the numbers ``dc``, the checked trees."""

    body: str
    dc: np.ndarray
    trees: tuple
    consts: tuple
    sources: tuple  # each expression's numba source


def loop_code(plant, expressions: dict, reference: tuple = (), names: Names | None = None) -> LoopCode:
    """The loop's expressions: each disturbance input of ``plant`` (``expressions[name]``, default ``"0"``)
    in the name space ``names`` (default the plant's, ``plant.expression_names()``), then the reference
    texts ``r, r', ..., r^(n)`` (functions of ``t``), written ``w[i] = ... if t >= on[i] else 0.0``."""
    names = plant.expression_names() if names is None else names
    items = [(f"disturbance.{name}", expressions.get(name, "0"), names) for name in plant.input_names]
    items += [("reference.r", text, time_names()) for text in reference]
    consts: list = []
    trees = [parse(key, text, space) for key, text, space in items]
    sources = [numba_source(tree, consts) for tree in trees]
    lines = [f"    w[{i}] = {src} if t >= on[{i}] else 0.0" for i, src in enumerate(sources)]
    dc = np.array(consts or [0.0], dtype=np.float64)
    return LoopCode("\n".join(lines or ["    pass"]), dc, tuple(trees), tuple(consts), tuple(sources))


def expression_code(plant, expressions: dict, sources: list | None = None, reference: tuple = ()) -> tuple:
    """``(body, constants)``: the engine's ``disturbances`` body and the numbers it reads from ``dc``;
    ``sources``, if given, receives each expression's checked source.

    ``reference``: the texts of ``r, r', ..., r^(n)`` (:func:`dobtsmc.expr.derivatives`),
    written after the disturbances (``w[len(plant.input_names) + k]``, their switch-on times ``-inf``).
    """
    code = loop_code(plant, expressions, reference)
    if sources is not None:
        sources += code.sources
    return code.body, code.dc


def disturbances_source(body: str) -> str:
    """The loop's compiled ``disturbances`` function around a body (:attr:`LoopCode.body`), with the imports
    the table's numba forms need."""
    return f"{table.numba_imports()}\n\n@inner\ndef disturbances({ARGUMENTS}):\n{body}\n"
