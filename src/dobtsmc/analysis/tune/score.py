"""The objective of a tuning: statistics of a robustness set's per-run metrics, and the score of a design.

Shared by the optimiser (:mod:`.run`) and its report (:mod:`.output`), so neither imports the other.
"""

from __future__ import annotations

import math
from typing import TYPE_CHECKING

import numpy as np

from .objective import metric_names

if TYPE_CHECKING:
    from .recipe import Recipe

__all__ = ["VIOLATION_CAP", "run_values", "score", "selected", "statistic"]

VIOLATION_CAP = 1e3  # a constraint violation counts at most this much (relative); a failed design 2x it


def run_values(table, controller: str) -> dict:
    """Per-run metric values of one controller (``None`` for failed rows), derived columns included."""
    cols = table.to_pydict()
    idx = [i for i, c in enumerate(cols["controller"]) if c == controller]
    ok = [cols["status"][i] == "ok" for i in idx]
    out = {}
    names = [k for k in cols if k not in ("run", "controller", "status", "reason")]
    for m in metric_names(names):
        if m in cols:
            v = [cols[m][i] for i in idx]
        else:
            base = m.rsplit("_", 1)[0]
            lo, hi = [cols[f"{base}_lo"][i] for i in idx], [cols[f"{base}_hi"][i] for i in idx]
            v = [
                None if a is None or b is None else (b - a if m.endswith("_width") else max(abs(a), abs(b)))
                for a, b in zip(lo, hi)
            ]
        out[m] = [x if good else None for x, good in zip(v, ok)]
    out["_params"] = {k: [cols[k][i] for i in idx] for k in names}  # every column, for Term.where
    out["_n"] = len(idx)
    out["_failed"] = sum(not g for g in ok)
    return out


def selected(term, values: dict) -> list:
    """The per-run values of ``term.metric``, only the runs matching ``term.where``."""
    v = values[term.metric]
    keep = [True] * len(v)
    for k, want in term.where:
        col = values["_params"].get(k, [None] * len(v))
        keep = [a and c == want for a, c in zip(keep, col)]
    return [x for x, a in zip(v, keep) if a]


def statistic(term, values: list, worst: float = math.inf) -> float:
    """``term.stat`` of the values, a failed run or NaN counting as ``worst``."""
    v = np.array([worst if x is None or (isinstance(x, float) and math.isnan(x)) else x for x in values], float)
    if v.size == 0:
        return worst
    if term.stat == "quantile":
        return float(np.quantile(v, term.q, method="inverted_cdf"))
    if term.stat == "median":
        return float(np.quantile(v, 0.5, method="inverted_cdf"))
    return float({"mean": np.mean, "max": np.max, "min": np.min}[term.stat](v))


def score(recipe: Recipe, values: dict, base_values: dict | None = None) -> dict:
    """Objective value, feasibility and every term / constraint statistic of one design."""
    terms = {t.label: statistic(t, selected(t, values)) for t in recipe.terms}
    obj = sum(t.weight * terms[t.label] for t in recipe.terms)
    viol, cons = 0.0, {}
    finite = math.isfinite(obj)
    for t in recipe.constraints:
        op, b = t.bound
        s = statistic(t, selected(t, values), -math.inf if op.startswith("ge") else math.inf)
        if op.endswith("_base"):
            bs = statistic(t, selected(t, base_values or values), -math.inf if op.startswith("ge") else math.inf)
            b = b * bs
        cons[f"{t.label} {op.split('_')[0]} {b:.4g}"] = s
        over = (s - b) if op.startswith("le") else (b - s)
        if over > 0 or math.isnan(over):
            rel = over / abs(b) if b not in (0, math.inf, -math.inf) and math.isfinite(over) else VIOLATION_CAP
            viol += min(VIOLATION_CAP, rel)
    feasible = finite and viol == 0
    value = obj if feasible else recipe.penalty * (1.0 + viol + (0 if finite else VIOLATION_CAP))
    return {
        "value": float(value),
        "objective": float(obj),
        "feasible": bool(feasible),
        "terms": terms,
        "constraints": cons,
        "n_runs": values["_n"],
        "n_failed": values["_failed"],
    }
