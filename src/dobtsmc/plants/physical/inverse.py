"""The physical states the chain state gives back, and f, g and the coefficients written in it.

The equations ``z_k = Phi_k(x)`` are solved one state at a time: an equation with a single
unknown state is solved for it (in closed form when it is linear in it, else by
``sympy.solve`` on a small expression, one branch per real root: the maglev's
``i = +-x sqrt(m (g0 - z3)/k)``), then substituted in the others; equations that are jointly
linear in the states left form a square linear system, solved at once.  An expression that
still depends on an unrecovered state is tried once more with those states eliminated through
an equation linear in them (an internal state that cancels, as a sum ``A1 P1 - A2 P2`` that z
gives while it gives neither pressure); if a state remains, the expression is not available
in z (an internal state it depends on), and :class:`~dobtsmc.plants.physical.chain.InChain`
says so.
"""

from __future__ import annotations

import itertools

import sympy

from ...errors import ConfigError
from .numeric import cached_evaluator, values

__all__ = ["MAX_SOLVE_OPS", "MAX_BRANCHES", "MAX_TIDY_OPS", "solve_states", "in_z", "choose_branch"]

MAX_SOLVE_OPS = 200  # sympy.solve only on an equation this small (it can be slow on large ones)
MAX_BRANCHES = 8
MAX_TIDY_OPS = 60  # a small linear root over one denominator (i = (J x3 + b x2)/Kt): cheap, and reads as by hand


def solve_states(x, z, phi) -> list:
    """Branches of the inverse: a list of ``{state symbol: expression of z, t, p}``."""
    eqs = [p - zk for p, zk in zip(phi, z)]
    return _branches(eqs, list(x), {})[:MAX_BRANCHES]


def _branches(eqs, x, known) -> list:
    pending = [e.xreplace(known) for e in eqs]
    for e in pending:
        unknown = [s for s in x if s not in known and s in e.free_symbols]
        if len(unknown) != 1:
            continue
        roots = _roots(e, unknown[0])
        if not roots:
            continue
        out = []
        for root in roots:
            out += _branches(eqs, x, {**known, unknown[0]: root})
        return out
    solved = _linear_block(pending, [s for s in x if s not in known])
    if solved:
        return _branches(eqs, x, {**known, **solved})
    return [known]


def _roots(e, s) -> list:
    d = sympy.diff(e, s)
    if s not in d.free_symbols:  # linear in s: e = d*s + rest
        rest = e.xreplace({s: 0})
        if d == 0 or s in rest.free_symbols:
            return []
        root = -rest / d
        return [sympy.together(root) if sympy.count_ops(root) <= MAX_TIDY_OPS else root]
    if sympy.count_ops(e) > MAX_SOLVE_OPS:
        return []
    try:
        roots = sympy.solve(e, s, dict=False)
    except (NotImplementedError, ValueError, TypeError):
        return []
    return [r for r in roots if isinstance(r, sympy.Expr) and s not in r.free_symbols and not r.has(sympy.I)]


def _linear_block(eqs, unknown) -> dict:
    """States of ``unknown`` from a square block of equations jointly linear in them (``{}`` if none)."""
    lin = []
    for e in eqs:
        us = [s for s in unknown if s in e.free_symbols]
        if len(us) < 2:
            continue
        grads = [sympy.diff(e, s) for s in us]
        if all(not (g.free_symbols & set(unknown)) for g in grads):
            lin.append((e, us))
    if not lin:
        return {}
    cols = sorted({s for _, us in lin for s in us}, key=unknown.index)
    for rows in itertools.combinations(lin, min(len(cols), len(lin))):
        used = sorted({s for _, us in rows for s in us}, key=unknown.index)
        if len(used) != len(rows):
            continue
        A = sympy.Matrix([[sympy.diff(e, s) for s in used] for e, _ in rows])
        rhs = sympy.Matrix([-e.xreplace({s: 0 for s in used}) for e, _ in rows])
        if A.det() == 0:
            continue
        sol = A.LUsolve(rhs)
        return dict(zip(used, list(sol)))
    return {}


def in_z(expr, known, eqs, x) -> sympy.Expr | None:
    """``expr`` written with the recovered states (and eliminations through linear equations), or None."""
    e = expr.xreplace(known)
    left = [s for s in x if s in e.free_symbols]
    if not left:
        return e
    rest = [q.xreplace(known) for q in eqs]
    for q in rest:
        for s in [s for s in left if s in q.free_symbols]:
            d = sympy.diff(q, s)
            if d.free_symbols & set(left):
                continue
            sol = -q.xreplace({s: 0}) / d
            if s in sol.free_symbols:
                continue
            trial = e.xreplace({s: sol})
            if sympy.count_ops(trial) < 400:
                trial = sympy.cancel(sympy.expand(trial))
            if not any(v in trial.free_symbols for v in left):
                return trial
    return None


def choose_branch(chain, x0, pn, t: float = 0.0) -> int:
    """Index of the :class:`InChain` branch whose recovered states equal ``x0`` (nominal ``pn``).

    One branch: 0.  Several (a map solved through a root): the one that gives ``x0`` back from
    ``z0 = Phi(x0)`` to 1e-9 relative; none does: a ConfigError naming ``plant.x0``.
    """
    if len(chain.in_chain) == 1:
        return 0
    x0 = [float(v) for v in x0]
    pn = [float(v) for v in pn]
    z0 = values(cached_evaluator((*chain.x, chain.t, *chain.p), chain.map), (*x0, t, *pn))
    best = None
    for k, br in enumerate(chain.in_chain):
        if z0 is None:
            break
        idx = [i for i, _ in br.recovered]
        got = values(cached_evaluator((*chain.z, chain.t, *chain.p), [e for _, e in br.recovered]), (*z0, t, *pn))
        if got is None:
            continue
        err = max((abs(g - x0[i]) / (1.0 + abs(x0[i])) for g, i in zip(got, idx)), default=0.0)
        if best is None or err < best[0]:
            best = (err, k)
    if best is None or not best[0] <= 1e-9:
        raise ConfigError(
            "plant.x0", x0, "no branch of the chain form's inverse map gives this state back (singular map there)"
        )
    return best[1]
