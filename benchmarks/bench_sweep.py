#!/usr/bin/env python3
"""Throughput of ``dobtsmc sweep`` on a subset of the eha-montecarlo study; prints one JSON object.

Measures, on the first ``--runs`` run indices of eha-montecarlo (each run = the three
controllers on one random Table-4 plant and noise seed):

* ``bare``: ``simulate`` + ``compute_metrics`` for every controller of every run, scenarios
  built beforehand (the simulation itself);
* ``overhead``: :func:`dobtsmc.analysis.study.run_one` on the same runs in the same
  process (scenario load with the run's draws, simulate, metrics, row building) minus
  ``bare`` -- as the median of back-to-back paired differences, and directly (run_one
  with the simulation replaced by a cached result);
* ``steady``: runs per second of :func:`run_study` on a warmed process pool of 1 and of 2
  workers (engine already loaded; passed as a map-like ``workers``), alternated
  ``--repeats`` times, best of each, and the ratio ``rate(2) / (2 * rate(1))``;
* ``end_to_end``: ``run_study(workers=1)`` (in-process) and ``run_study(workers=2)`` from
  cold (probe, pool start-up, Parquet parts, summary; plots off), and the whole-sweep
  overhead per run beyond ``bare``.

Targets: ratio >= 0.90 on an idle machine; overhead < 5 % of a run.  Falls back
to the numerical scenario (and says so) when the "eha" scenario is not available.

    python benchmarks/bench_sweep.py [--runs 60] [--repeats 3]
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import tempfile
import time
from concurrent.futures import ProcessPoolExecutor

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(os.path.dirname(HERE), "src"))

from dobtsmc.analysis.metrics import compute_metrics  # noqa: E402
from dobtsmc.analysis.study import cores, load_study, mp_context, read_study_data, run_one, run_study  # noqa: E402
from dobtsmc.scenario import builtin_names, load_scenario  # noqa: E402
from dobtsmc.sim.engine import simulate  # noqa: E402


def study_subset(runs):
    """eha-montecarlo with ``runs`` samples (plots off); the numerical fallback if eha is missing."""
    if "eha" in builtin_names():
        raw, _ = read_study_data("eha-montecarlo")
        note = "eha-montecarlo (first runs)"
    else:
        raw = {
            "name": "numerical-montecarlo",
            "base": "numerical",
            "controllers": ["tsmc", "esosmc", "dobtsmc"],
            "set": {"noise.level": [1e-3, 1e-3], "sim.t_end": 5.0},
            "random": [{"key": "noise.seed", "distribution": "uniform", "low": 0, "high": 2**31 - 1, "integer": True}],
        }
        note = "FALLBACK: the eha scenario is not available; numerical scenario with random noise seeds, t_end 5 s"
    raw["samples"] = runs
    raw["plots"] = {"enabled": False}
    raw.pop("chunk", None)
    return load_study(raw).prepared(), note


def _warm(study_toml):
    """Load the engine in a pool worker (and hold it a moment so every worker gets one)."""
    import tomllib

    st = load_study(tomllib.loads(study_toml), check=False)
    sc = load_scenario(st.scenario, [("sim.t_end", 20 * float(st.scenario["sim"]["dt"]))])
    for c in st.controllers:
        simulate(sc, c)
    time.sleep(0.3)
    return os.getpid()


def in_process(study, repeats=3):
    """Bare simulate+metrics vs the machinery's run_one on the same runs, same process.

    Returns seconds per run: ``bare`` (median over runs and repeats), ``paired`` (median of
    the per-run difference run_one - bare, measured back to back in alternating order) and
    ``direct`` (run_one with simulate/compute_metrics replaced by cached results: the
    machinery's own work -- scenario load with the run's draws, draws, rows -- without the
    timing noise of a simulation on a shared machine).
    """
    import statistics

    import dobtsmc.analysis.study.worker as S

    scen = [load_scenario(study.scenario, study.run_values(i)[1]) for i in range(study.n_runs)]
    for c in study.controllers:  # warm
        compute_metrics(simulate(scen[0], c))
    run_one(study, 0)

    def bare_run(i):
        for c in study.controllers:
            compute_metrics(simulate(scen[i], c))

    bare, diff = [], []
    for rep in range(repeats):
        for i in range(study.n_runs):
            t = {}
            for which in ("b", "m") if (i + rep) % 2 == 0 else ("m", "b"):
                t0 = time.perf_counter()
                bare_run(i) if which == "b" else run_one(study, i)
                t[which] = time.perf_counter() - t0
            bare.append(t["b"])
            diff.append(t["m"] - t["b"])
    cached = {c: simulate(scen[0], c) for c in study.controllers}
    cached_m = {c: compute_metrics(r) for c, r in cached.items()}
    sim, met = S.simulate, S.compute_metrics
    S.simulate = lambda sc, c: cached[c]
    S.compute_metrics = lambda r: dict(cached_m[r.controller])
    try:
        t0 = time.perf_counter()
        for i in range(study.n_runs):
            run_one(study, i)
        direct = (time.perf_counter() - t0) / study.n_runs
    finally:
        S.simulate, S.compute_metrics = sim, met
    return statistics.median(bare), statistics.median(diff), direct


def steady_rates(study, tmp, repeats):
    """Runs per second on warmed pools of 1 and 2 workers, alternated ``repeats`` times.

    The best of the repeats is reported (the figure of an idle machine: other load only
    ever slows a repeat down); every repeat is returned too.
    """
    rates = {1: [], 2: []}
    tables = {}
    pools = {n: ProcessPoolExecutor(n, mp_context=mp_context()) for n in (1, 2)}
    try:
        seen = {n: len(set(ex.map(_warm, [study.to_toml()] * (2 * n)))) for n, ex in pools.items()}
        for rep in range(repeats):
            for n in (1, 2):
                t0 = time.perf_counter()
                r = run_study(study, os.path.join(tmp, f"steady{n}-{rep}"), workers=pools[n].map, progress=False)
                rates[n].append(study.n_runs / (time.perf_counter() - t0))
                tables[n] = r
    finally:
        for ex in pools.values():
            ex.shutdown()
    return rates, seen, tables


def same_table(a, b):
    """Identical values (NaN == NaN, null == null)."""
    import numpy as np

    if not a.schema.equals(b.schema) or a.num_rows != b.num_rows:
        return False
    for name in a.column_names:
        x, y = a.column(name), b.column(name)
        if not x.is_null().equals(y.is_null()):
            return False
        if x.type == "double":
            if not np.array_equal(x.to_numpy(zero_copy_only=False), y.to_numpy(zero_copy_only=False), equal_nan=True):
                return False
        elif not x.equals(y):
            return False
    return True


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--runs", type=int, default=60)
    ap.add_argument("--repeats", type=int, default=3, help="steady-rate repeats (best reported)")
    args = ap.parse_args()
    study, note = study_subset(args.runs)
    import pyarrow as pa

    pa.array([0.0])  # pyarrow imports pandas on first use (~0.6 s): not part of any timed sweep
    bare, paired, direct = in_process(study)
    with tempfile.TemporaryDirectory() as tmp:
        rates, seen, tabs = steady_rates(study, tmp, args.repeats)
        r1, r2 = max(rates[1]), max(rates[2])
        res1, res2 = tabs[1], tabs[2]
        t0 = time.perf_counter()
        e1 = run_study(study, os.path.join(tmp, "e2e1"), workers=1, progress=False)
        t_e1 = time.perf_counter() - t0
        t0 = time.perf_counter()
        e2 = run_study(study, os.path.join(tmp, "e2e2"), workers=2, progress=False)
        t_e2 = time.perf_counter() - t0
    same = all(same_table(x.table, e1.table) for x in (res1, res2, e2))
    ratio = r2 / (2 * r1)
    n = study.n_runs
    out = {
        "benchmark": "sweep throughput",
        "study": note,
        "runs": n,
        "controllers": list(study.controllers),
        "simulations": n * len(study.controllers),
        "cores": cores(),
        "bare_s_per_run": round(bare, 5),
        "overhead_direct_s_per_run": round(direct, 6),
        "overhead_direct_pct": round(100 * direct / bare, 2),
        "overhead_paired_median_s_per_run": round(paired, 6),
        "overhead_paired_median_pct": round(100 * paired / bare, 2),
        "steady": {
            "runs_per_s_1_worker": round(r1, 3),
            "runs_per_s_2_workers": round(r2, 3),
            "ratio_2_over_2x1": round(ratio, 3),
            "repeats_1_worker": [round(x, 2) for x in rates[1]],
            "repeats_2_workers": [round(x, 2) for x in rates[2]],
            "workers_seen": [seen[1], seen[2]],
            "overhead_1_worker_pct": round(100 * (1 / r1 - bare) / bare, 2),
        },
        "end_to_end": {
            "wall_s_1_worker_in_process": round(t_e1, 3),
            "wall_s_2_workers_cold_pool": round(t_e2, 3),
            "runs_per_s_1_worker": round(n / t_e1, 3),
            "runs_per_s_2_workers": round(n / t_e2, 3),
            "ratio_2_over_2x1": round(t_e1 / (2 * t_e2), 3),
            "overhead_1_worker_pct": round(100 * (t_e1 / n - bare) / bare, 2),
        },
        "identical_tables": same,
        "failed_rows": e1.n_failed,
        "targets": {
            "ratio_min": 0.9,
            "overhead_max_pct": 5.0,
            "ratio_met": ratio >= 0.9,
            "overhead_met": max(direct, paired) / bare < 0.05,
        },
        "note": (
            "steady = warmed pool (start-up excluded), best of the repeats; end_to_end includes the probe, worker start-up "
            "(~0.5 s) and writing parts/results/summary; on a 2-core machine the sweep's parent "
            "process shares the cores with the 2 workers"
        ),
    }
    print(json.dumps(out, indent=1))


if __name__ == "__main__":
    main()
