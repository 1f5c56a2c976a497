"""A tuning's objective as a recipe writes it: the ``[objective]`` table's terms and constraints
(:class:`Term`: a statistic of one metric over the robustness set) and the penalty; what a
design scores is :mod:`.score`."""

from __future__ import annotations

from dataclasses import dataclass

from ...errors import ConfigError
from ...validate import finite

__all__ = [
    "BOUND_KEYS",
    "DEFAULT_PENALTY",
    "STATS",
    "TERM_KEYS",
    "Term",
    "metric_names",
    "objective",
    "term",
    "term_dict",
]

STATS = ("quantile", "median", "mean", "max", "min")
TERM_KEYS = ("metric", "stat", "q", "weight", "where")
BOUND_KEYS = ("le", "ge", "le_base", "ge_base")
DEFAULT_PENALTY = 1e6  # choice: value of an infeasible trial (beyond any feasible objective; scaled by the violation)


def _number(where, v):
    return float(finite(where, v))


@dataclass(frozen=True)
class Term:
    """A statistic of one metric over the robustness set; ``bound`` for constraints.

    ``bound`` is ``(op, value)`` with op ``le``/``ge`` (absolute) or ``le_base``/``ge_base``
    (a factor times the base design's statistic on the same runs).
    """

    metric: str
    stat: str
    q: float
    weight: float
    bound: tuple = ()
    where: tuple = ()  # ((parameter column, value), ...): only the runs with these values

    @property
    def label(self) -> str:
        s = f"q{self.q:g}" if self.stat == "quantile" else self.stat
        cond = "".join(f" | {k} = {v}" for k, v in self.where)
        return f"{s}({self.metric}{cond})"


def term(where: str, t: object, constraint: bool) -> Term:
    """One entry ``t`` of ``objective.terms`` (``constraint``: of ``objective.constraints``, with its bound)."""
    if not isinstance(t, dict):
        raise ConfigError(where, t, "must be a table {metric = ..., stat = ...}")
    allowed = TERM_KEYS + (BOUND_KEYS if constraint else ())
    for k in t:
        if k not in allowed or (constraint and k == "weight"):
            raise ConfigError(f"{where}.{k}", t[k], f"is not allowed here; allowed: {', '.join(allowed)}")
    metric = t.get("metric")
    if not isinstance(metric, str):
        raise ConfigError(f"{where}.metric", metric, "is required: a metric column name")
    stat = t.get("stat", "median")
    if stat not in STATS:
        raise ConfigError(f"{where}.stat", stat, f"must be one of {', '.join(STATS)}")
    q = _number(f"{where}.q", t.get("q", 0.5))
    if not 0 <= q <= 1:
        raise ConfigError(f"{where}.q", q, "must lie in [0, 1]")
    weight = _number(f"{where}.weight", t.get("weight", 1.0))
    bound = ()
    if constraint:
        ops = [k for k in BOUND_KEYS if k in t]
        if len(ops) != 1:
            raise ConfigError(where, t, f"a constraint needs exactly one of {', '.join(BOUND_KEYS)}")
        bound = (ops[0], _number(f"{where}.{ops[0]}", t[ops[0]]))
    cond = t.get("where", {})
    if not isinstance(cond, dict) or not all(isinstance(v, (str, int, float, bool)) for v in cond.values()):
        raise ConfigError(f"{where}.where", cond, "must be a table {parameter = value} of varied parameters")
    return Term(metric, stat, q, weight, bound, tuple(sorted(cond.items())))


def metric_names(columns) -> list:
    """Metric columns plus the derived ``<m>_width = hi - lo`` and ``<m>_abs = max(|lo|, |hi|)``."""
    cols = list(columns)
    for c in columns:
        if c.endswith("_lo") and c[:-3] + "_hi" in columns:
            cols += [c[:-3] + "_width", c[:-3] + "_abs"]
    return cols


def term_dict(t: Term) -> dict:
    """``t`` as the table a recipe writes it (round-trips through :func:`term`)."""
    d = {"metric": t.metric, "stat": t.stat, "q": t.q, "weight": t.weight}
    if t.where:
        d["where"] = dict(t.where)
    if t.bound:
        d[t.bound[0]] = t.bound[1]
    return d


def objective(obj: object, study) -> tuple:
    """``(terms, constraints, penalty)`` of a recipe's ``[objective]``, its metrics checked against the
    robustness set's metric columns and its ``where`` against the set's varied parameters."""
    if not isinstance(obj, dict) or not obj.get("terms"):
        raise ConfigError("objective", obj, "must be a table with terms = [{metric = ..., stat = ...}, ...]")
    for k in obj:
        if k not in ("terms", "constraints", "penalty"):
            raise ConfigError(f"objective.{k}", obj[k], "is not an objective key; allowed: terms, constraints, penalty")
    known = metric_names(study.metric_columns)
    out = []
    for part, constraint in (("terms", False), ("constraints", True)):
        lst = obj.get(part, [])
        if not isinstance(lst, list):
            raise ConfigError(f"objective.{part}", lst, "must be an array of tables")
        terms = tuple(term(f"objective.{part}[{j}]", t, constraint) for j, t in enumerate(lst))
        for j, t in enumerate(terms):
            if t.metric not in known:
                raise ConfigError(f"objective.{part}[{j}].metric", t.metric, f"must be one of {', '.join(known)}")
            for k, _ in t.where:
                if k not in study.param_labels:
                    raise ConfigError(
                        f"objective.{part}[{j}].where",
                        k,
                        f"must name a varied parameter of the set ({', '.join(study.param_labels) or 'none'})",
                    )
        out.append(terms)
    penalty = _number("objective.penalty", obj.get("penalty", DEFAULT_PENALTY))
    if not penalty > 0:
        raise ConfigError("objective.penalty", penalty, "must be > 0")
    return out[0], out[1], penalty
