"""The plant module of a derived chain form, in the restricted Python that ``export/cgen.py`` translates to C.

:func:`emit_module` writes the source of a module implementing the plant protocol of
:mod:`dobtsmc.plants.base` from a :class:`~dobtsmc.plants.physical.chain.ChainForm`, numba
functions over explicit float arrays (the signatures of :mod:`dobtsmc.plants.eha`):

* ``rhs(t, xp, u, p, w, out)``: the traced dynamics with the true parameters ``p`` and the
  disturbance inputs ``w``; at a ``LIMITS`` end stop, pushed into it, the rate's derivative is 0;
* ``canonical(xp, pn, out)``: the map ``z = Phi(x)``; ``canonical_dot(xp, dxp, pn, out)``:
  its Jacobian times ``dxp``; ``canonical_jacobian(xp, pn, out)``: the Jacobian, row-major
  ``r x N`` (the Kalman estimator's measurement model);
* ``f_nom(xc, t, pn)``, ``g_nom(xc, t, pn)``: f and g of the chain state (one branch of the
  map's inverse); ``f_phys(xp, t, pn)``, ``g_phys(xp, t, pn)``: the same of the physical state;
* ``channels(xp, u, t, pn, out)``: the disturbance coefficients, row-major ``r x M``
  (``out[k*M + j]`` multiplies ``w_j`` in channel k), and ``channels_nom(xc, u, t, pn, out)``
  the same of the chain state where the chain state gives them;
* ``project(xp, p)``: ``LIMITS`` after each substep, as the EHA's: the state clamped; a state
  whose derivative is another state (a position and its velocity) is an end stop, whose rate
  into the stop is zeroed (inelastic); any other limited state is only clamped (a relief valve).

Parameters are read by index (``p[j]``, ``pn[j]``, the order of ``ChainForm.params``), so a
changed value never compiles.  The one printer writes Python; the C is cgen's translation of it,
so both evaluate the same operations in the same order: integer powers are products in the order
numba's own ``x**n`` multiplies (binary powering from the low bit: ``x**3 = x*(x*x)``,
``x**4 = (x*x)*(x*x)``, ``x**-2 = 1.0/(x*x)``) up to ``|n| = PRODUCT_POWER_MAX`` (beyond, the products'
text grows as ``n`` and numba's typing of it does not end: ``math.pow``), ``x**(1/2)`` is ``math.sqrt``, a
half power ``x**(3/2)`` is ``x*math.sqrt(x)``, other powers ``math.pow``; numbers are printed exactly
(``repr`` of the double).  Subexpressions are shared by ``sympy.cse``, and the non-trivial base
of a power is given a name first, so a product never repeats its work.
"""

from __future__ import annotations

import itertools
import os

import sympy
from sympy.printing.precedence import PRECEDENCE
from sympy.printing.pycode import PythonCodePrinter

from ...errors import ConfigError
from .trace import KEY

__all__ = ["DECORATOR", "PRODUCT_POWER_MAX", "power_text", "float_text", "Printer", "body", "emit_module"]

DECORATOR = "@njit(cache=True, forceinline=True)"
PRODUCT_POWER_MAX = 64  # x**n with |n| above this is math.pow: x**100000 as products would be 100000 of them


def power_text(base: str, n: int) -> str:
    """``base**n`` (n >= 1) as the products numba's integer power computes (binary powering)."""
    res, val = None, base
    while n:
        if n & 1:
            res = val if res is None else f"({res} * {val})"
        n >>= 1
        if n:
            val = f"({val} * {val})"
    return res


def float_text(v: float) -> str:
    """The exact literal of a double (``repr``: the shortest text that reads back to the same bits)."""
    v = float(v)
    if v != v or v in (float("inf"), float("-inf")):
        raise ValueError(f"a non-finite constant {v!r} in a derived expression")
    text = repr(v)
    return text if ("." in text or "e" in text) else text + ".0"


class Printer(PythonCodePrinter):
    """SymPy's Python code printer with exact numbers, powers as products and named symbols."""

    def __init__(self, names: dict):
        super().__init__({"fully_qualified_modules": True, "strict": True})
        self.names = names

    def _print_Symbol(self, s):
        return self.names[s]

    _print_Dummy = _print_Symbol

    def _print_Float(self, e):
        return float_text(float(e))

    def _print_Integer(self, e):
        return float_text(float(int(e)))

    def _print_Rational(self, e):
        return float_text(e.p / e.q)  # int / int: correctly rounded

    _print_Zero = _print_One = _print_NegativeOne = _print_Integer
    _print_Half = _print_Rational

    def _print_Exp1(self, e):
        return "math.e"

    def _print_Pi(self, e):
        return "math.pi"

    def _print_sign(self, e):
        a = self._print(e.args[0])
        return f"(1.0 if {a} > 0.0 else (-1.0 if {a} < 0.0 else 0.0))"

    def _print_Pow(self, e, rational=False):
        base = self.parenthesize(e.base, PRECEDENCE["Pow"], strict=False)
        ex = e.exp
        if ex.is_Rational and abs(ex.p) // ex.q > PRODUCT_POWER_MAX:
            return f"math.pow({self._print(e.base)}, {self._print(ex)})"
        if ex.is_Integer and ex != 0:
            n = int(ex)
            text = power_text(base, abs(n))
            return text if n > 0 else f"(1.0 / {text})"
        if ex.is_Rational and ex.q == 2:
            n = abs(ex.p) // 2
            root = f"math.sqrt({self._print(e.base)})"
            text = root if n == 0 else f"({power_text(base, n)} * {root})"
            return text if ex > 0 else f"(1.0 / {text})"
        return f"math.pow({self._print(e.base)}, {self._print(ex)})"


def _splits(e) -> bool:
    """A power the printer writes as a product or a root: its base is worth a name of its own."""
    x = e.exp
    if x.is_Rational and abs(x.p) // x.q > PRODUCT_POWER_MAX:
        return False
    return (x.is_Integer and abs(int(x)) >= 2) or (x.is_Rational and x.q == 2 and abs(x.p) >= 3)


def _name_bases(expr, new, memo, fresh):
    """``expr`` with each non-atomic base of a split power replaced by a name (assignments appended to ``new``)."""

    def visit(e):
        if e.is_Atom:
            return e
        args = tuple(visit(a) for a in e.args)
        if any(a is not b for a, b in zip(args, e.args)):
            e = e.func(*args)
        if e.is_Pow and not e.base.is_Atom and _splits(e):
            s = memo.get(e.base)
            if s is None:
                s = next(fresh)
                memo[e.base] = s
                new.append((s, e.base))
            return sympy.Pow(s, e.exp)
        return e

    return visit(expr)


def _index_key(text: str) -> tuple:
    array, index = text.rstrip("]").split("[")
    return array, int(index)


def body(exprs, names: dict, pad: str = "    ") -> tuple:
    """``(assignment lines, texts of exprs)``: the array entries read as locals (``xp_0 = xp[0]``: read before any
    write, so the compiler need not assume an output aliases an input), the shared subexpressions as locals
    ``tmpK``, then each expression."""
    cse_names = (sympy.Symbol(f"tmp{k}", real=True) for k in itertools.count())
    fresh = (sympy.Symbol(f"pw{k}", real=True) for k in itertools.count())
    exprs = [sympy.sympify(e) for e in exprs]
    reps, reduced = sympy.cse(exprs, symbols=cse_names, order="canonical")
    used = set().union(*(e.free_symbols for e in exprs)) if exprs else set()
    reads = sorted(((names[s], s) for s in used if "[" in names.get(s, "")), key=lambda r: _index_key(r[0]))
    names = dict(names)
    lines, memo = [], {}
    for text, s in reads:  # every array entry read once, into a local, before any write
        names[s] = text.replace("[", "_").rstrip("]")
        lines.append(f"{pad}{names[s]} = {text}")
    printer = Printer(names)
    for sym, e in reps:
        new = []
        e = _name_bases(e, new, memo, fresh)
        for s, b in new + [(sym, e)]:
            names[s] = str(s)
            lines.append(f"{pad}{s} = {printer.doprint(b)}")
    texts = []
    for e in reduced:
        new = []
        e = _name_bases(e, new, memo, fresh)
        for s, b in new:
            names[s] = str(s)
            lines.append(f"{pad}{s} = {printer.doprint(b)}")
        texts.append(printer.doprint(e))
    return lines, texts


def _names(chain, state="xp", params="p", chainstate=None) -> dict:
    out = {s: f"{state}[{i}]" for i, s in enumerate(chain.x)}
    out.update({s: f"{params}[{j}]" for j, s in enumerate(chain.p)})
    out.update({s: f"w[{j}]" for j, s in enumerate(chain.w)})
    out[chain.u], out[chain.t] = "u", "t"
    if chainstate:
        out.update({s: f"{chainstate}[{k}]" for k, s in enumerate(chain.z)})
    return out


def _function(head: str, doc: str, exprs, names, targets=None, extra=()) -> str:
    """One function: ``targets`` (``out[...]``) assigned, or the single expression returned."""
    lines, texts = body(exprs, names)
    out = [DECORATOR, f"def {head}:", f'    """{doc}"""', *lines]
    if targets is None:
        out.append(f"    return {texts[0]}")
    else:
        out += [f"    {tgt} = {txt}" for tgt, txt in zip(targets, texts)]
        out += list(extra)
        if not targets and not extra:
            out.append("    return")
    return "\n".join(out) + "\n"


def _stops(chain) -> list:
    """``(i, j, lo, hi)`` per limit, ``j`` the rate state (its derivative ``F_i`` is ``x_j``) or None."""
    out = []
    for i, lo, hi in chain.limits:
        f = chain.F[i]
        j = chain.x.index(f) if f in chain.x and f != chain.x[i] else None
        out.append((i, j, lo, hi))
    return out


def _rhs(chain) -> str:
    gate = []
    for i, j, lo, hi in _stops(chain):
        if j is None:
            continue
        sides = []
        if hi is not None:
            sides.append(f"(xp[{i}] >= LIM_HI_{i} and xp[{j}] >= 0.0 and out[{j}] > 0.0)")
        if lo is not None:
            sides.append(f"(xp[{i}] <= LIM_LO_{i} and xp[{j}] <= 0.0 and out[{j}] < 0.0)")
        gate += [
            f"    if {' or '.join(sides)}:",
            f"        out[{j}] = 0.0  # an end stop: its reaction cancels the push",
        ]
    targets = [f"out[{i}]" for i in range(len(chain.x))]
    doc = "The traced dynamics x' = F(x, u, w, t; p), true parameters p, disturbance inputs w."
    return _function("rhs(t, xp, u, p, w, out) -> None", doc, chain.F, _names(chain), targets, gate)


def _project(chain) -> str:
    lines = [
        DECORATOR,
        "def project(xp, p) -> None:",
        '    """LIMITS after a substep: clamp; an end stop zeroes the rate into it."""',
    ]
    for i, j, lo, hi in _stops(chain):
        branches = [("if", ">", hi, "HI"), ("elif" if hi is not None else "if", "<", lo, "LO")]
        for kw, op, bound, tag in branches:
            if bound is None:
                continue
            lines += [f"    {kw} xp[{i}] {op} LIM_{tag}_{i}:", f"        xp[{i}] = LIM_{tag}_{i}"]
            if j is not None:
                lines += [f"        if xp[{j}] {op} 0.0:", f"            xp[{j}] = 0.0"]
    if len(lines) == 3:
        lines.append("    return")
    return "\n".join(lines) + "\n"


def _map_functions(chain) -> list:
    n, r = len(chain.x), chain.r
    nom = _names(chain, params="pn")
    dx = [sympy.Symbol(f"dxp_{i}", real=True) for i in range(n)]
    dnames = {**nom, **{s: f"dxp[{i}]" for i, s in enumerate(dx)}}
    dot = [sum((chain.jacobian[k][i] * dx[i] for i in range(n)), sympy.Integer(0)) for k in range(r)]
    flat = [chain.jacobian[k][i] for k in range(r) for i in range(n)]
    return [
        _function("canonical(xp, pn, out) -> None", "The chain state z = Phi(x) (nominal pn).", chain.map, nom,
                  [f"out[{k}]" for k in range(r)]),
        _function("canonical_dot(xp, dxp, pn, out) -> None", "d Phi/dx times dxp: the chain state's rate.", dot,
                  dnames, [f"out[{k}]" for k in range(r)]),
        _function("canonical_jacobian(xp, pn, out) -> None", f"d Phi/dx, row-major {r} x {n}.", flat, nom,
                  [f"out[{m}]" for m in range(r * n)]),
    ]  # fmt: skip


def _model_functions(chain, branch) -> list:
    nom, m, r = _names(chain, params="pn"), len(chain.w), chain.r
    br = chain.in_chain[branch]
    flat = [chain.channels[k][j] for k in range(r) for j in range(m)]
    outs = [f"out[{q}]" for q in range(r * m)]
    fns = [
        _function("f_phys(xp, t, pn) -> float", "f of eq. (33) at the physical state.", [chain.f], nom),
        _function("g_phys(xp, t, pn) -> float", "g of eq. (33) at the physical state.", [chain.g], nom),
        _function(
            "channels(xp, u, t, pn, out) -> None", f"Disturbance coefficients, row-major {r} x {m}.", flat, nom, outs
        ),
    ]
    zn = _names(chain, params="pn", chainstate="xc")
    if br.f is not None:
        fns.append(_function("f_nom(xc, t, pn) -> float", "f of eq. (33) at the chain state.", [br.f], zn))
    if br.g is not None:
        fns.append(_function("g_nom(xc, t, pn) -> float", "g of eq. (33) at the chain state.", [br.g], zn))
    zflat = [br.channels[k][j] for k in range(r) for j in range(m)]
    if all(c is not None for c in zflat):
        doc = "Disturbance coefficients at the chain state."
        fns.append(_function("channels_nom(xc, u, t, pn, out) -> None", doc, zflat, zn, outs))
    return fns


def emit_module(chain, branch: int = 0, strict: bool = True) -> str:
    """Source of the plant module of ``chain`` (numba; cgen translates it to C).

    ``branch``: the branch of the map's inverse f_nom and g_nom use
    (:func:`~dobtsmc.plants.physical.inverse.choose_branch`).  ``strict``: refuse (ConfigError)
    a chain form the kernel cannot run: a map that depends on t (the protocol's ``canonical``
    has no time) or f, g that the chain state does not give; ``strict=False`` leaves those
    functions out.
    """
    br = chain.in_chain[branch]
    if strict and chain.time_varying:
        raise ConfigError(KEY, chain.where("output"), "the chain map depends on t (the output or the dynamics do): "
                          "the plant protocol's canonical(xp, pn, out) has no time")  # fmt: skip
    if strict and not br.available:
        raise ConfigError(
            KEY, chain.where("dynamics"), f"f and g cannot be computed from the chain state: {br.missing}"
        )
    head = [
        f'"""Generated by dobtsmc from {os.path.basename(chain.file)} (sha256 {chain.digest[:16]}): the plant protocol of',
        "dobtsmc.plants.base for its derived chain form. Do not edit; the restricted Python of export/cgen.py.",
        '"""',
        "",
        "import math  # noqa: F401",
        "",
        "from numba import njit",
        "",
        f"PLANT_N_X = {len(chain.x)}  # physical states",
        f"PLANT_N_C = {chain.r}  # chain states (r)",
        f"PLANT_N_W = {len(chain.w)}  # disturbance inputs",
        f"PLANT_N_P = {len(chain.p)}  # parameters",
    ]
    for i, lo, hi in chain.limits:
        head += [f"LIM_LO_{i} = {float_text(lo)}"] if lo is not None else []
        head += [f"LIM_HI_{i} = {float_text(hi)}"] if hi is not None else []
    fns = [_rhs(chain)]
    if not chain.time_varying:
        fns += _map_functions(chain)
    fns += _model_functions(chain, branch)
    fns.append(_project(chain))
    return "\n".join(head) + "\n\n\n" + "\n\n".join(fns)
