"""Disturbance expressions as data: a tiny stack machine inside the compiled loop.

A new *structure* of disturbance expressions would otherwise compile a new loop (a few
seconds).  An engine built with :func:`vm_disturbances` as its ``disturbances`` reads the
expressions from its ``dc`` array instead, so one compiled loop per plant and controller
serves every structure.  The machine does the very operations the compiled text does,
in the same order (postfix of the same syntax tree, the same numba functions), so the
numbers are the same bit for bit (a test checks it); it is slower, so the structures of
the built-in scenarios keep their compiled text (:mod:`dobtsmc.sim.codegen`).

``dc`` of such an engine: ``[K, S, c_0 .. c_{K-1}, program, stack]`` (``S`` the index of the
stack); the program is pairs ``(op, arg)``: for each channel ``BEGIN`` (its argument the
number of pairs up to the channel's ``STORE``), its postfix code, ``STORE i``; ``END``
after the last.  Only the checked output of :func:`dobtsmc.expr.compile_expression`
is translated (numbers, ``t``, ``xc[j]``, ``dc[j]``, arithmetic, the allowed functions).
"""

from __future__ import annotations

import ast
import math

import numpy as np
from numba import njit

from .._math import sgn

END, BEGIN, STORE, CONST, STATE, TIME, LIT = 0, 1, 2, 3, 4, 5, 6
ADD, SUB, MUL, DIV, POW, MOD, NEG = 10, 11, 12, 13, 14, 15, 16
_BIN = {ast.Add: ADD, ast.Sub: SUB, ast.Mult: MUL, ast.Div: DIV, ast.Pow: POW, ast.Mod: MOD}
_FUNCS = {
    "math.sin": 20,
    "math.cos": 21,
    "math.tan": 22,
    "math.exp": 23,
    "math.log": 24,
    "math.sqrt": 25,
    "math.tanh": 26,
    "math.sinh": 27,
    "math.cosh": 28,
    "math.atan": 29,
    "math.asin": 30,
    "math.acos": 31,
    "math.floor": 32,
    "math.ceil": 33,
    "abs": 34,
    "sgn": 35,
    "math.atan2": 40,
    "min": 41,
    "max": 42,
}


def _postfix(node, out: list) -> int:
    """Append the code of one checked expression node to ``out``; returns its stack depth."""
    if isinstance(node, ast.Constant):
        out += [LIT, float(node.value)]
        return 1
    if isinstance(node, ast.Name):  # only t survives compile_expression
        out += [TIME, 0.0]
        return 1
    if isinstance(node, ast.Subscript):
        out += [CONST if node.value.id == "dc" else STATE, float(node.slice.value)]
        return 1
    if isinstance(node, ast.UnaryOp):
        d = _postfix(node.operand, out)
        if isinstance(node.op, ast.USub):
            out += [NEG, 0.0]
        return d
    if isinstance(node, ast.BinOp):
        d = max(_postfix(node.left, out), 1 + _postfix(node.right, out))
        out += [_BIN[type(node.op)], 0.0]
        return d
    if isinstance(node, ast.Call):
        op = _FUNCS[ast.unparse(node.func)]
        d = _postfix(node.args[0], out)
        if len(node.args) == 1:
            out += [op, 0.0]
        for a in node.args[1:]:  # atan2(a, b); min/max of several pairwise, as numba's min/max does
            d = max(d, 1 + _postfix(a, out))
            out += [op, 0.0]
        return d
    raise ValueError(f"not a checked expression node: {ast.dump(node)}")  # pragma: no cover


def program(sources: list, consts: list) -> np.ndarray:
    """The ``dc`` of an engine with :func:`vm_disturbances`: constants, program and stack space."""
    code: list = []
    depth = 1
    for i, src in enumerate(sources):
        body: list = []
        depth = max(depth, _postfix(ast.parse(src, mode="eval").body, body))
        code += [BEGIN, float(len(body) // 2)] + body + [STORE, float(i)]
    code += [END, 0.0]
    head = [float(len(consts)), float(2 + len(consts) + len(code))]
    return np.array(head + list(consts) + code + [0.0] * depth, dtype=np.float64)


@njit(cache=True, forceinline=True)
def _call(op, a):
    if op == 20:
        return math.sin(a)
    if op == 21:
        return math.cos(a)
    if op == 22:
        return math.tan(a)
    if op == 23:
        return math.exp(a)
    if op == 24:
        return math.log(a)
    if op == 25:
        return math.sqrt(a)
    if op == 26:
        return math.tanh(a)
    if op == 27:
        return math.sinh(a)
    if op == 28:
        return math.cosh(a)
    if op == 29:
        return math.atan(a)
    if op == 30:
        return math.asin(a)
    if op == 31:
        return math.acos(a)
    if op == 32:
        return float(math.floor(a))
    if op == 33:
        return float(math.ceil(a))
    if op == 34:
        return abs(a)
    return sgn(a)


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
    if op == MOD:
        return a % b
    if op == 40:
        return math.atan2(a, b)
    if op == 41:
        return min(a, b)
    return max(a, b)


@njit(cache=True, forceinline=True)
def vm_disturbances(t, xc, on, dc, w) -> None:
    """``w[i]`` = expression ``i`` at ``(t, xc)`` if ``t >= on[i]``, else 0 (the program in ``dc``)."""
    pc = 2 + int(dc[0])
    sp = int(dc[1])
    while True:
        op = int(dc[pc])
        arg = dc[pc + 1]
        pc += 2
        if op == CONST:
            dc[sp] = dc[2 + int(arg)]
            sp += 1
        elif op == TIME:
            dc[sp] = t
            sp += 1
        elif op == STATE:
            dc[sp] = xc[int(arg)]
            sp += 1
        elif op == LIT:
            dc[sp] = arg
            sp += 1
        elif op == NEG:
            dc[sp - 1] = -dc[sp - 1]
        elif op == BEGIN:
            if not t >= on[int(dc[pc + 2 * int(arg) + 1])]:  # switched off: w = 0, on to the next channel
                pc += 2 * int(arg)
                w[int(dc[pc + 1])] = 0.0
                pc += 2
        elif op == STORE:
            sp -= 1
            w[int(arg)] = dc[sp]
        elif op == END:
            return
        elif op < 20 or op >= 40:
            sp -= 1
            dc[sp - 1] = _binary(op, dc[sp - 1], dc[sp])
        else:
            dc[sp - 1] = _call(op, dc[sp - 1])
