"""A study's kept metrics as reductions: one compiled pass over a run's record (:mod:`dobtsmc.sim.reduce`)
instead of :func:`~dobtsmc.analysis.metrics.compute_metrics` on the full series, for the metrics that are
reductions -- bands and ranges (min, max), peaks (max ``|.|``), the total variation per second, the root
mean square, the settle time (reach and stay) and the sign agreement -- with the definitions of
:mod:`.metrics` (the window, the settle check's end and dwell, the first observed channel's estimate).

:func:`reducible` says whether a study's kept metrics are all reductions (and the run has no steps
reference, no output-feedback observer); :func:`run_metrics` runs a controller keeping just them (the loop's
record reduced piece by piece, one piece long), :func:`reduced_metrics` reduces a result's record; both give the dict
:func:`~dobtsmc.analysis.metrics.compute_metrics` gives for those keys: bands, peaks, ranges, settle times
and the sign agreement the same numbers, the total variation and the rms the same to the last bits of a sum
in another order (tests/analysis/test_reduced.py).
"""

from __future__ import annotations

import functools
import math

import numpy as np

from ..sim import reduce as R
from .metrics import default_window, matched_label, settle_dwell, settle_until

__all__ = ["BANDS", "REDUCIBLE", "reducible", "reduced_metrics", "run_metrics", "reduction", "finish"]

BANDS = {"x1_band": "x1", "x2_band": "x2", "sigma_band": "sigma", "u_band": "u"}
REDUCIBLE = (*BANDS, "d1_error_band", "dn_error_band", "x1_peak", "u_peak", "u_tv_per_s", "settle_time_s")
REDUCIBLE += ("sign_agreement", "e1_band", "e1_rms", "e1_settle_time_s", "window_s")


def reducible(keep, sections) -> bool:
    """Whether every kept metric is a reduction (:data:`REDUCIBLE`, or a physical state's ``<state>_range``) and
    the run's metrics need nothing else (no steps reference: its per-step metrics come with ``e1``; no physical
    plant file: whether its run went through ``g = 0`` is read from the whole record)."""
    return (
        bool(keep)
        and sections.reference.kind != "steps"
        and sections.plant.model != "physical"
        and all(k in REDUCIBLE or (k.endswith("_range") and k != "_range") for k in keep)
    )


@functools.lru_cache(maxsize=64)
def _plan(keep: tuple, names: tuple) -> tuple:
    """``(ops, kinds, metrics)``: the operations of the kept metrics on a record of columns ``t, *names`` and, per
    metric, ``(key, operation index)`` (``None``: the metric is ``None`` for this run; absent: not computed)."""
    if "Dhat" in names:
        raise ValueError("an output-feedback run's metrics are not reductions")
    col = {n: 1 + i for i, n in enumerate(names)}
    ops, metrics = [[R.SUMSQ, 0, -1, 0, R.WINDOW]], []  # op 0 counts the window's samples (the window check)

    def op(kind, a, b=None, rows=R.WINDOW):
        slot = ops[-1][3] + R.WIDTH[ops[-1][0]]
        ops.append([kind, col[a], -1 if b is None else col[b], slot, rows])
        return len(ops) - 1

    hats = [n for n in names if n.endswith("_hat")]
    zn = [n for n in names if n.startswith("z5_ch")]
    for k in keep:
        if k in BANDS:
            metrics.append((k, op(R.MINMAX, BANDS[k])))
        elif k == "d1_error_band":
            metrics.append((k, op(R.MINMAX, hats[0], hats[0][:-4]) if hats else None))
        elif k == "dn_error_band" and zn:
            metrics.append((k, op(R.MINMAX, zn[0], matched_label(names))))
        elif k == "x1_peak":
            metrics.append((k, op(R.ABSMAX, "x1")))
        elif k == "u_peak":
            metrics.append((k, op(R.ABSMAX, "u", rows=R.RUN)))
        elif k == "u_tv_per_s":
            metrics.append((k, op(R.TV, "u")))
        elif k == "settle_time_s":
            metrics.append((k, op(R.SETTLE, "x1", rows=R.UNTIL)))
        elif k == "sign_agreement" and "sgn_used" in names:
            metrics.append((k, op(R.AGREE, "sgn_used", "sigma")))
        elif k.startswith("e1_") and "e1" in names:
            kind, rows = {"e1_band": (R.MINMAX, R.WINDOW), "e1_rms": (R.SUMSQ, R.WINDOW)}.get(k, (R.SETTLE, R.UNTIL))
            metrics.append((k, op(kind, "x1", "r", rows=rows)))  # e1 = x1 - r, as the record's post column
        elif k.endswith("_range") and f"plant_{k[:-6]}" in names:
            metrics.append((k, op(R.MINMAX, f"plant_{k[:-6]}", rows=R.RUN)))
        elif k == "window_s":
            metrics.append((k, -1))
    return np.array(ops, dtype=np.int64), tuple(metrics)


def reduced_metrics(keep, result) -> dict:
    """The kept metrics of ``result`` (a :class:`~dobtsmc.SimulationResult`) by one compiled pass over its record:
    what :func:`~dobtsmc.analysis.metrics.compute_metrics` gives for the keys of ``keep`` (:func:`reducible`)."""
    sec, rec = result.sections, result.data
    red = reduction(keep, result.names, sec, float(rec[-1, 0]))
    R.reduce_rows(rec, 0, rec.shape[0], *red)
    return finish(keep, result.names, sec, float(rec[-1, 0]), red[3])


def run_metrics(scenario, controller: str, keep) -> "dict | None":
    """The kept metrics of one run that records no series: the loop's record reduced piece by piece as the run
    goes (:func:`dobtsmc.sim.engine.run_reduced`); ``None`` for a run whose metrics are not reductions (output
    feedback).  The same numbers as :func:`reduced_metrics` of :func:`~dobtsmc.simulate`'s result."""
    from ..sim.engine import simulate_reduced

    done = {}

    def plan_reduction(plan):
        if "Dhat" in plan.names:
            return None
        done["names"], done["t_end"] = plan.names, (plan.nsteps // plan.every * plan.every) * plan.dt  # the loop's t
        return reduction(keep, plan.names, plan.sections, done["t_end"])

    acc = simulate_reduced(scenario, controller, plan_reduction)
    return None if acc is None else finish(keep, done["names"], scenario.sections, done["t_end"], acc)


def reduction(keep, names, sec, t_end: float) -> tuple:
    """``(ops, opf, prm, acc)`` of :func:`dobtsmc.sim.reduce.reduce_rows` for the kept metrics of a run whose record
    has the columns ``t, *names`` and ends at ``t_end``, ``sec`` its scenario's sections."""
    ops, _ = _plan(tuple(keep), tuple(names))
    win = default_window(sec, t_end)
    prm = np.array([win[0], win[1], settle_until(sec, t_end)])
    return ops, np.full(ops.shape[0], float(sec.metrics.settle_band)), prm, R.new_accumulators(ops)


def finish(keep, names, sec, t_end: float, acc: np.ndarray) -> dict:
    """The metrics from the accumulators of :func:`reduction` after every row (the rules of :mod:`.metrics`)."""
    ops, metrics = _plan(tuple(keep), tuple(names))
    win = default_window(sec, t_end)
    if acc[1] == 0:  # compute_metrics' own check, in its words
        raise ValueError(f"metrics.window = {win} holds no sample of the run [0, {t_end}]")
    dwell = settle_dwell(sec)
    out = {}
    for key, i in metrics:
        out[key] = win if i == -1 else (None if i is None else _value(int(ops[i, 0]), acc, int(ops[i, 3]), dwell))
    return out


def _value(kind: int, acc: np.ndarray, s: int, dwell: float) -> object:
    """One metric from its operation's accumulators (the rules of :mod:`.metrics`)."""
    if kind == R.MINMAX:
        return [math.nan, math.nan] if acc[s + 2] else [float(acc[s]), float(acc[s + 1])]
    if kind == R.ABSMAX:
        return math.nan if acc[s + 1] else float(acc[s])
    if kind == R.TV:
        dur = float(acc[s + 4] - acc[s + 3]) if acc[s + 2] > 1 else math.nan
        return float(acc[s]) / dur
    if kind == R.SUMSQ:
        return float(np.sqrt(acc[s] / acc[s + 1]))
    if kind == R.SETTLE:
        ts = float(acc[s]) if acc[s + 1] else float(acc[s + 4])  # never outside: the first sample's time
        if ts == ts and float(acc[s + 3]) - ts < dwell * (1.0 - 1e-12):
            return math.nan
        return ts
    return float(acc[s] / acc[s + 1])  # AGREE
