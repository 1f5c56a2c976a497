"""Numbers from the derivation's expressions: evaluation, random sample points, "is it zero".

A derived expression is decided to vanish when it is structurally ``0`` or, failing that, when it
evaluates to zero (to round-off of its own terms) at random points: a state in its ``LIMITS`` (or
within ``STATE_SCALE``, or +-1), parameters within 10 % of their nominal values, the input and the
disturbances in +-1.  No ``simplify`` is run (it can take minutes on rational expressions such as
the EHA's); a non-zero expression is found non-zero at the first point.
"""

from __future__ import annotations

import math
import warnings
from collections.abc import Callable

import numpy as np
import sympy

__all__ = ["SAMPLES", "REL_ZERO", "evaluator", "values", "sample_points", "ZeroTest"]

SAMPLES = 6
REL_ZERO = 1e-10  # |value| below this times the magnitude of its terms: round-off of a zero


def evaluator(args, exprs) -> Callable:
    """A Python function of ``args`` (symbols) returning the tuple of ``exprs`` (math module, SymPy's lambdify)."""
    return sympy.lambdify(args, list(exprs), modules="math", dummify=True, cse=True)


_EVALUATORS: dict = {}


def cached_evaluator(args, exprs) -> Callable:
    """:func:`evaluator`, built once per ``(args, exprs)`` in this process: for the checks every scenario load runs on
    the derived chain form (its expressions are the same objects from the chain form's cache; lambdify costs about
    0.1 s on the EHA's)."""
    key = (tuple(args), tuple(exprs))
    fn = _EVALUATORS.get(key)
    if fn is None:
        fn = _EVALUATORS[key] = evaluator(args, exprs)
    return fn


def values(fn, point) -> list | None:
    """``fn(*point)`` as floats, or None where the point is outside the expressions' domain."""
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            out = [float(v) for v in fn(*point)]
    except (ZeroDivisionError, ValueError, OverflowError, TypeError):
        return None
    return out if all(math.isfinite(v) for v in out) else None


def sample_points(tr, count: int = SAMPLES, seed: int = 0) -> tuple:
    """``(args, points)``: the symbols ``(x, u, w, t, p)`` flattened and ``count`` random points for them."""
    rng = np.random.default_rng(seed)
    lim = {i: (lo, hi) for i, lo, hi in tr.limits}
    points = []
    for _ in range(count):
        xs = []
        for i in range(len(tr.x)):
            lo, hi = lim.get(i, (None, None))
            s = tr.scale[i] if tr.scale else 1.0
            if lo is not None and hi is not None:
                xs.append(lo + (hi - lo) * rng.uniform(0.05, 0.95))
            elif lo is not None:
                xs.append(lo + s * rng.uniform(0.05, 2.0))
            elif hi is not None:
                xs.append(hi - s * rng.uniform(0.05, 2.0))
            else:
                xs.append(s * rng.uniform(0.1, 1.0) * rng.choice((-1.0, 1.0)))
        u = [rng.uniform(-1.0, 1.0)]
        w = list(rng.uniform(-1.0, 1.0, len(tr.w)))
        t = [rng.uniform(0.0, 1.0)]
        p = [q.value * rng.uniform(0.9, 1.1) if q.value != 0.0 else rng.uniform(-0.1, 0.1) for q in tr.params]
        points.append(tuple(xs + u + w + t + p))
    return (*tr.x, tr.u, *tr.w, tr.t, *tr.p), points


class ZeroTest:
    """Decides whether expressions of ``(x, u, w, t, p)`` vanish (structurally, else at the sample points)."""

    def __init__(self, tr, count: int = SAMPLES):
        self.args, self.points = sample_points(tr, count)

    def vanishes(self, expr) -> bool:
        expr = sympy.sympify(expr)
        if expr == 0:
            return True
        if not expr.free_symbols:
            return False
        terms = sympy.Add.make_args(expr)
        fn = evaluator(self.args, [expr, *terms])
        seen = 0
        for pt in self.points:
            v = values(fn, pt)
            if v is None:
                continue
            seen += 1
            if abs(v[0]) > REL_ZERO * sum(abs(x) for x in v[1:]):
                return False
        return seen > 0
