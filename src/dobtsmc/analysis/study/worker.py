"""The worker side of a sweep: run study points (one chunk) and return their table rows."""

from __future__ import annotations

import dataclasses
import json
import os
import signal
import threading
import time
import tomllib

from ...errors import ConfigError, SimulationDiverged
from ...sim.engine import simulate
from ...status import FAILED, of_error
from ..metrics import BLOCK_FIELDS, ESTIMATION_KEYS, compute_metrics, estimation_error_metrics, flat_steps
from .checks import plant_deviations
from .loading import load_study
from ..reduced import reducible, run_reduction
from .model import SERIES_SUFFIX, Study

__all__ = ["DESIGNS_KEPT", "study_from_payload", "run_one", "write_series", "run_chunk", "worker_init"]

_STUDY_CACHE = {}
_DESIGN_CACHE = {}
_CACHE_LOCK = threading.Lock()
DESIGNS_KEPT = 4  # a worker keeps the studies of this many designs (a tuning's trials come one after another)


def study_from_payload(payload: dict) -> Study:
    """The prepared study of a chunk's payload, parsed once per worker process; with a ``design`` (a tuning
    trial's values) the study of that design over the parsed one (:meth:`Study.with_design`, once per design)."""
    text = payload["study"]
    with _CACHE_LOCK:
        st = _STUDY_CACHE.get(text)
    if st is None:
        st = load_study(tomllib.loads(text), check=False)
        st = dataclasses.replace(
            st, metric_columns=tuple(payload["metric_columns"]), plant_param_names=tuple(payload["plant_param_names"])
        )
        with _CACHE_LOCK:
            _STUDY_CACHE.clear()
            _DESIGN_CACHE.clear()
            _STUDY_CACHE[text] = st
    design = payload.get("design")
    if not design:
        return st
    key = json.dumps(design)
    with _CACHE_LOCK:
        found = _DESIGN_CACHE.get(key)
    if found is None:
        found = st.with_design(design)
        with _CACHE_LOCK:
            while len(_DESIGN_CACHE) >= DESIGNS_KEPT:
                _DESIGN_CACHE.pop(next(iter(_DESIGN_CACHE)))
            _DESIGN_CACHE[key] = found
    return found


def _table_value(v):
    return json.dumps(v) if isinstance(v, (list, dict)) else v


def _flat_metrics(keep, values, counts=None):
    out = {}
    for k in keep:
        v = values.get(k)
        if v is None:
            continue
        if k in BLOCK_FIELDS:  # per step / segment: <block>_<i>_<field> (metrics.step_columns)
            out.update(flat_steps(v, (counts or {}).get(k, 0), k))
            continue
        if isinstance(v, list):
            sfx = ("_lo", "_hi") if len(v) == 2 else [f"_{i}" for i in range(len(v))]
            for s, x in zip(sfx, v):
                out[k + s] = None if x is None else float(x)
        else:
            out[k] = float(v)
    return out


def run_one(study: Study, index: int, *, series_dir=None, return_series: bool = False, reduce: bool = True) -> tuple:
    """Run one study point with every controller: the table rows (and series if asked).

    Each row's ``status`` is the run's (:mod:`dobtsmc.status`): ``ok``, ``lost tracking`` (the run finished:
    its metrics are in the row), ``diverged`` or ``singular`` (:class:`SimulationDiverged`: no metrics), or
    ``failed`` (an invalid draw's :class:`ConfigError`, a metric that cannot be computed); ``reason`` says why.
    A study that keeps only reductions and no series (:func:`~dobtsmc.analysis.reduced.reducible`) computes just
    those and the quantities of the run's status (``|e1(0)|``, ``max |e1|``, the reference's range), in one
    compiled pass over the record: the status the full record gives (``reduce=False``: every metric from the
    full series, :func:`~dobtsmc.analysis.metrics.compute_metrics`, the path the reductions are tested against).
    """
    values, sets = study.run_values(index)
    base = {"run": int(index)}
    base.update({k: _table_value(v) for k, v in values.items()})
    rows, series = [], []
    try:
        sc = study.base_scenario.with_values(dict(sets))  # the base resolved once, the run's values over it
    except ConfigError as exc:
        return [
            dict(base, controller=c, status=FAILED, reason=f"invalid draw: {exc}") for c in study.controllers
        ], series
    if study.plant_param_names:
        base.update(plant_deviations(study.plant_param_names, sc.p, sc.pn))
    need_std = any(k not in ESTIMATION_KEYS for k in study.keep)
    need_est = any(k in ESTIMATION_KEYS for k in study.keep)
    reduced = reduce and not study.save_series and not need_est and reducible(study.keep, sc.sections)
    for c in study.controllers:
        row, res, fast = dict(base, controller=c), None, None
        try:
            fast = run_reduction(sc, c, study.keep) if reduced else None  # (None: output feedback, not reductions)
            m = None if fast is None else fast[0]
            if m is None:
                res = simulate(sc, c)
                m = compute_metrics(res) if need_std else {}
            if need_est:
                m.update(estimation_error_metrics(res, **study.estimation))
        except SimulationDiverged as exc:  # diverged or singular (dobtsmc.status): the run stopped
            rows.append(dict(row, status=of_error(exc), reason=str(exc)))
            continue
        except (ConfigError, ValueError, ArithmeticError) as exc:
            rows.append(dict(row, status=FAILED, reason=f"{type(exc).__name__}: {exc}"))
            continue
        row.update(_flat_metrics(study.keep, m, study.block_counts))
        state, why = fast[1] if res is None else (res.status, res.status_reason)  # ok, or lost tracking
        rows.append(dict(row, status=state, reason=why))
        if study.save_series:
            fname = f"run{int(index):07d}-{c}.{SERIES_SUFFIX[study.series_format]}"
            if series_dir is not None:
                write_series(res, os.path.join(series_dir, fname), study.series_format)
            elif return_series:
                series.append((fname, res))
        # drop the result before the next simulation allocates its own: holding two big
        # record arrays makes the allocator hand out fresh pages (page faults, ~1 ms each)
        res = None
    return rows, series


def write_series(res, path: str, fmt: str) -> None:
    """Write one run's time series in ``fmt`` (csv, netcdf or parquet)."""
    if fmt == "netcdf":
        res.to_netcdf(path)
    elif fmt == "parquet":
        res.to_parquet(path)
    else:
        res.to_csv(path)


def run_chunk(payload: dict, indices) -> dict:
    """Worker entry point: run the study points ``indices``; returns rows, series and timing."""
    t0 = time.perf_counter()
    study = study_from_payload(payload)
    rows, series = [], []
    for i in indices:
        r, s = run_one(study, i, series_dir=payload.get("series_dir"), return_series=payload.get("return_series"))
        rows += r
        series += s
    return {
        "indices": list(indices),
        "rows": rows,
        "series": series,
        "busy_s": time.perf_counter() - t0,
        "pid": os.getpid(),
    }


def worker_init() -> None:
    """Pool workers: leave Ctrl-C to the parent; exit when the parent dies (e.g. SIGKILL).

    A forkserver worker's OS parent is the fork server, which itself waits for its
    children, so the worker watches the sweep process through multiprocessing's parent
    sentinel instead of ``getppid``.
    """
    import multiprocessing as mp
    from multiprocessing.connection import wait

    signal.signal(signal.SIGINT, signal.SIG_IGN)
    parent = mp.parent_process()
    if parent is None or parent.sentinel is None:  # pragma: no cover - not started by multiprocessing
        return

    def watch():
        wait([parent.sentinel])
        os._exit(1)

    threading.Thread(target=watch, daemon=True, name="dobtsmc-parent-watch").start()
