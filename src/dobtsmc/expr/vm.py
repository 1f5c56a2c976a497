"""Expressions as data: a small stack machine inside the compiled loop.

A new *structure* of disturbance expressions would otherwise compile a new loop (a few
seconds).  An engine built with :func:`vm_disturbances` as its ``disturbances`` reads the
expressions from its ``dc`` array instead, so one compiled loop per plant and controller
serves every structure.  The machine does the very operations the compiled text does, in the
same order (the postfix of the same checked tree, the table's numba forms), so the numbers are
the same bit for bit (a test checks it); it is slower, so the structures of the built-in
scenarios keep their compiled text (:mod:`dobtsmc.sim.codegen`).

``dc`` of such an engine: ``[K, S, c_0 .. c_{K-1}, program, stack]`` (``S`` the index of the
stack); the program is pairs ``(op, arg)``: for each channel ``BEGIN`` (its argument the number
of pairs up to the channel's ``STORE``), its postfix code, ``STORE i``; ``END`` after the last.
A function is ``FUNC + k`` (``k`` its row in :data:`dobtsmc.expr.table.FUNCTIONS`, the argument
its number of arguments); the block ``# <functions>`` below is generated from the table
(:func:`dispatch_source`; a test checks it), the engine imports a module generated from this
file when the table differs (a function added at run time).
"""

import math

import numpy as np
from numba import njit

from dobtsmc.expr import table
from dobtsmc.expr.names import SOURCES
from dobtsmc.expr.tree import Bin, Call, Const, Neg, Num, Sym, int_exponent

__all__ = [
    "END",
    "BEGIN",
    "STORE",
    "CONST",
    "LIT",
    "NEG",
    "IPOW",
    "ADD",
    "SUB",
    "MUL",
    "DIV",
    "MOD",
    "POW",
    "TIME",
    "PHYS",
    "STATE",
    "INPUT",
    "PARAM",
    "FUNC",
    "program",
    "dispatch_source",
    "vm_disturbances",
]

END, BEGIN, STORE, CONST, LIT, NEG, IPOW = 0, 1, 2, 3, 4, 5, 6
ADD, SUB, MUL, DIV, MOD, POW = 10, 11, 12, 13, 14, 15
TIME, PHYS, STATE, INPUT, PARAM = 20, 21, 22, 23, 24  # the arguments of names.SOURCES, in order
FUNC = 32
_BIN = {"+": ADD, "-": SUB, "*": MUL, "/": DIV, "%": MOD, "**": POW}
_LOAD = dict(zip(SOURCES, (TIME, PHYS, STATE, INPUT, PARAM)))


def _postfix(node, out: list, consts: list) -> int:
    """Append the code of one checked tree to ``out`` (its numbers to ``consts``); returns its stack depth."""
    if isinstance(node, Num):
        consts.append(float(node.value))
        out += [CONST, float(len(consts) - 1)]
        return 1
    if isinstance(node, Const):
        out += [LIT, float(node.value)]
        return 1
    if isinstance(node, Sym):
        out += [_LOAD[node.symbol.source], float(node.symbol.index or 0)]
        return 1
    if isinstance(node, Neg):
        d = _postfix(node.arg, out, consts)
        out += [NEG, 0.0]
        return d
    if isinstance(node, Bin):
        d = _postfix(node.left, out, consts)
        n = int_exponent(node.right) if node.op == "**" else None
        if n is not None:
            out += [IPOW, float(n)]
            return d
        d = max(d, 1 + _postfix(node.right, out, consts))
        out += [_BIN[node.op], 0.0]
        return d
    if isinstance(node, Call):
        op = FUNC + list(table.FUNCTIONS).index(node.name)
        fixed = table.FUNCTIONS[node.name].arity[1] is not None
        d = 0
        for i, a in enumerate(node.args):
            below = i if fixed else min(i, 1)  # values already on the stack
            d = max(d, below + _postfix(a, out, consts))
            if not fixed and i > 0:  # min/max of several: pairwise, as Python's
                out += [op, 2.0]
        if fixed:
            out += [op, float(len(node.args))]
        return d
    raise TypeError(f"not an expression node: {node!r}")  # pragma: no cover


def program(trees, consts) -> np.ndarray:
    """The ``dc`` of an engine with :func:`vm_disturbances`: constants, program and stack space.

    ``trees``: the checked trees of the loop's expressions in order (:attr:`LoopCode.trees`);
    ``consts``: their numbers as the compiled text reads them (:attr:`LoopCode.consts`, checked)."""
    code: list = []
    numbers: list = []
    depth = 1
    for i, tree in enumerate(trees):
        body: list = []
        depth = max(depth, _postfix(tree, body, numbers))
        code += [BEGIN, float(len(body) // 2)] + body + [STORE, float(i)]
    code += [END, 0.0]
    if numbers != list(consts):
        raise RuntimeError("the interpreter's numbers are not the compiled text's")  # pragma: no cover
    head = [float(len(numbers)), float(2 + len(numbers) + len(code))]
    return np.array(head + numbers + code + [0.0] * depth, dtype=np.float64)


def dispatch_source() -> str:
    """The ``# <functions>`` block: ``_call1``/``_call2``/``_call3`` over the table's functions."""
    lines = [table.numba_imports()]
    for k in range(1, table.MAX_ARGS + 1):
        params = ", ".join("abc"[:k])
        lines.append(f"\n\n@njit(cache=True, forceinline=True)\ndef _call{k}(op, {params}):\n")
        for j, fn in enumerate(table.FUNCTIONS.values()):
            lo, hi = fn.arity
            if lo <= k <= (hi if hi is not None else 2) and (hi is not None or k == 2):
                lines.append(f"    if op == {FUNC + j}:\n        return {fn.numba}({params})\n")
        lines.append("    return math.nan\n")
    return "".join(lines).lstrip("\n")


# the block below is generated from the table, byte for byte: not formatted
# fmt: off
# <functions>
from dobtsmc._math import clip  # noqa: E402, F401
from dobtsmc._math import sgn  # noqa: E402, F401


@njit(cache=True, forceinline=True)
def _call1(op, a):
    if op == 32:
        return math.sin(a)
    if op == 33:
        return math.cos(a)
    if op == 34:
        return math.tan(a)
    if op == 35:
        return math.exp(a)
    if op == 36:
        return math.log(a)
    if op == 37:
        return math.sqrt(a)
    if op == 38:
        return math.tanh(a)
    if op == 39:
        return math.sinh(a)
    if op == 40:
        return math.cosh(a)
    if op == 41:
        return math.atan(a)
    if op == 42:
        return math.asin(a)
    if op == 43:
        return math.acos(a)
    if op == 45:
        return math.log10(a)
    if op == 46:
        return math.log1p(a)
    if op == 47:
        return math.expm1(a)
    if op == 49:
        return abs(a)
    if op == 53:
        return sgn(a)
    if op == 54:
        return np.floor(a)
    if op == 55:
        return np.ceil(a)
    return math.nan


@njit(cache=True, forceinline=True)
def _call2(op, a, b):
    if op == 44:
        return math.atan2(a, b)
    if op == 48:
        return math.hypot(a, b)
    if op == 50:
        return min(a, b)
    if op == 51:
        return max(a, b)
    return math.nan


@njit(cache=True, forceinline=True)
def _call3(op, a, b, c):
    if op == 52:
        return clip(a, b, c)
    return math.nan
# </functions>
# fmt: on


@njit(cache=True, forceinline=True)
def _binary(op, a, b):
    if op == ADD:
        return a + b
    if op == SUB:
        return a - b
    if op == MUL:
        return a * b
    if op == DIV:
        return a / b
    if op == POW:
        return a**b
    return a % b


@njit(cache=True, forceinline=True)
def _load(op, arg, t, xp, xc, u, p, dc):
    if op == CONST:
        return dc[2 + int(arg)]
    if op == LIT:
        return arg
    if op == TIME:
        return t
    if op == STATE:
        return xc[int(arg)]
    if op == PARAM:
        return p[int(arg)]
    if op == INPUT:
        return u
    return xp[int(arg)]


@njit(cache=True, forceinline=True)
def vm_disturbances(t, xp, xc, u, p, on, dc, w) -> None:
    """``w[i]`` = expression ``i`` at ``(t, xp, xc, u, p)`` if ``t >= on[i]``, else 0 (the program in ``dc``)."""
    pc = 2 + int(dc[0])
    sp = int(dc[1])
    while True:
        op = int(dc[pc])
        arg = dc[pc + 1]
        pc += 2
        if op == CONST or op == LIT or op >= TIME and op < FUNC:
            dc[sp] = _load(op, arg, t, xp, xc, u, p, dc)
            sp += 1
        elif op >= FUNC:
            if arg == 1.0:
                dc[sp - 1] = _call1(op, dc[sp - 1])
            elif arg == 2.0:
                sp -= 1
                dc[sp - 1] = _call2(op, dc[sp - 1], dc[sp])
            else:
                sp -= 2
                dc[sp - 1] = _call3(op, dc[sp - 1], dc[sp], dc[sp + 1])
        elif op >= ADD:
            sp -= 1
            dc[sp - 1] = _binary(op, dc[sp - 1], dc[sp])
        elif op == NEG:
            dc[sp - 1] = -dc[sp - 1]
        elif op == IPOW:
            dc[sp - 1] = dc[sp - 1] ** int(arg)
        elif op == BEGIN:
            if not t >= on[int(dc[pc + 2 * int(arg) + 1])]:  # switched off: w = 0, on to the next channel
                pc += 2 * int(arg)
                w[int(dc[pc + 1])] = 0.0
                pc += 2
        elif op == STORE:
            sp -= 1
            w[int(arg)] = dc[sp]
        else:
            return
