#!/usr/bin/env python3
"""Speed of the compiled engine on the numerical example (Sec. 4.1), next to a hand-written C loop.

Prints ns per step per controller (recording on, after warm-up, median of N runs),
the compile / cold-start seconds and the ratio to the C reference measured in the
same run (benchmarks/c_ref).  Not a test: the machines are shared and noisy, so
compare ratios measured together, and quote medians.

    python benchmarks/bench_sim.py [--json] [--repeats 7] [--no-c] [--no-compile]
"""
from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.dirname(HERE))


def cold_start(env_extra=None):
    """Seconds for a new process to import, load the engine and run 3 controllers x 20 s."""
    code = ("import time; t=time.perf_counter();"
            "from dobtsmc import load_scenario, simulate;"
            "sc=load_scenario('numerical');[simulate(sc,c) for c in sc.controllers];"
            "print(time.perf_counter()-t)")
    env = dict(os.environ, **(env_extra or {}))
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, check=True)
    return float(out.stdout.strip())


def cli_wall(args):
    t = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        subprocess.run([sys.executable, "-m", "dobtsmc.cli", "simulate", "numerical", "--out", d] + args,
                       check=True, capture_output=True)
    return time.perf_counter() - t


def main():
    ap = argparse.ArgumentParser()
    ap.add_argument("--json", action="store_true")
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--no-c", action="store_true")
    ap.add_argument("--no-compile", action="store_true", help="skip the compile from an empty cache (~20 s)")
    a = ap.parse_args()

    from dobtsmc import load_scenario, simulate

    sc = load_scenario("numerical")
    out = {"scenario": "numerical", "steps": sc.nsteps, "repeats": a.repeats, "ns_per_step": {}, "runs_ns_per_step": {}}
    for c in ("tsmc", "esosmc", "dobtsmc"):
        simulate(sc, c)  # warm-up
        runs = []
        for _ in range(a.repeats):
            t = time.perf_counter()
            res = simulate(sc, c)
            runs.append((time.perf_counter() - t) / sc.nsteps * 1e9)
        out["ns_per_step"][c] = round(statistics.median(runs), 1)
        out["runs_ns_per_step"][c] = [round(x, 1) for x in runs]
        out.setdefault("signals_recorded", {})[c] = 1 + len(res.names)
    # the bare compiled loop with a preallocated, already-touched record (what the C loop times)
    import numpy as np
    from dobtsmc.sim.codegen import load_engine
    from dobtsmc.sim.engine import make_noise, signal_names
    eng = load_engine(sc.plant, sc.expressions)
    out["loop_ns_per_step"] = {}
    for c in ("tsmc", "esosmc", "dobtsmc"):
        spec = sc.spec(c)
        ci, cp, chan = spec.arrays()
        cs0, mem0 = spec.initial_state(sc.x0.copy())
        noise = make_noise(sc)
        rec = np.zeros((sc.nsteps + 1, 1 + len(signal_names(sc, spec))))
        runs = []
        for _ in range(a.repeats):
            t = time.perf_counter()
            eng.run(sc.x0, sc.p, sc.pn, sc.switch_on, ci, cp, chan, cs0, mem0, sc.dt, sc.nsteps, 1, noise,
                    False, rec, 1)
            runs.append((time.perf_counter() - t) / sc.nsteps * 1e9)
        out["loop_ns_per_step"][c] = round(statistics.median(runs), 1)
    if not a.no_c:
        try:
            from benchmarks.c_ref.build_and_run import run_c_reference
            ref = run_c_reference(repeats=a.repeats)
        except Exception as exc:  # gcc missing etc.
            ref = None
            out["c_reference_error"] = str(exc)
        if ref:
            out["c_ns_per_step"] = {k: v["ns_per_step"] for k, v in ref.items()}
            out["ratio_to_c"] = {k: round(out["ns_per_step"][k] / v["ns_per_step"], 3) for k, v in ref.items()}
            out["loop_ratio_to_c"] = {k: round(out["loop_ns_per_step"][k] / v["ns_per_step"], 3)
                                      for k, v in ref.items()}
    out["cold_start_s_warm_cache"] = round(statistics.median(cold_start() for _ in range(3)), 3)
    out["cli_simulate_numerical_wall_s"] = round(statistics.median(cli_wall([]) for _ in range(3)), 3)
    out["cli_simulate_numerical_no_plots_wall_s"] = round(statistics.median(cli_wall(["--no-plots"]) for _ in range(3)), 3)
    if not a.no_compile:
        with tempfile.TemporaryDirectory() as d:
            out["compile_cold_cache_s"] = round(cold_start({"DOBTSMC_CACHE_DIR": d, "NUMBA_CACHE_DIR": d}), 2)
    if a.json:
        print(json.dumps(out))
    else:
        for k, v in out.items():
            print(f"{k}: {v}")


if __name__ == "__main__":
    main()
