#!/usr/bin/env python3
"""Cost of the EHA closed loop (Sec. 4.2) per simulated second, next to the numerical example's.

For each controller and both built-in scenarios: one warm-up run (compile / cache
load), then the median of ``--repeats`` (>= 5) timed runs of :func:`dobtsmc.simulate`
with recording on.  Prints JSON:

``ms_per_sim_s``   wall milliseconds per simulated second (what a study pays),
``ns_per_step``    wall nanoseconds per controller sample (what the loop costs),
``steps_per_sim_s`` samples per simulated second (1000 for the EHA at 1 ms, 10000
for the numerical example at 0.1 ms), and the ratio EHA / numerical of both.

The machines are shared and noisy: quote medians and compare numbers measured in
the same run.

    python benchmarks/bench_eha.py [--repeats 7] [--t-end 30]
"""

from __future__ import annotations

import argparse
import json
import statistics
import time

CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")


def measure(name, t_end, repeats):
    from dobtsmc import load_scenario, simulate

    sc = load_scenario(name, [f"sim.t_end={t_end}"])
    t0 = time.perf_counter()
    simulate(sc, CONTROLLERS[0])  # compile or load the cached engine
    load_s = time.perf_counter() - t0
    out = {
        "scenario": name,
        "dt": sc.dt,
        "t_end": sc.t_end,
        "steps": sc.nsteps,
        "steps_per_sim_s": round(1.0 / sc.dt),
        "first_run_s": round(load_s, 3),
        "ms_per_sim_s": {},
        "ns_per_step": {},
        "runs_s": {},
    }
    for c in CONTROLLERS:
        simulate(sc, c)  # warm-up
        runs = []
        for _ in range(repeats):
            t = time.perf_counter()
            simulate(sc, c)
            runs.append(time.perf_counter() - t)
        med = statistics.median(runs)
        out["ms_per_sim_s"][c] = round(med / sc.t_end * 1e3, 4)
        out["ns_per_step"][c] = round(med / sc.nsteps * 1e9, 1)
        out["runs_s"][c] = [round(r, 5) for r in runs]
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per controller (>= 5)")
    ap.add_argument("--t-end", type=float, default=30.0, help="simulated seconds per run (both scenarios)")
    a = ap.parse_args()
    if a.repeats < 5:
        ap.error("--repeats must be >= 5")
    eha = measure("eha", a.t_end, a.repeats)
    num = measure("numerical", a.t_end, a.repeats)
    out = {
        "repeats": a.repeats,
        "eha": eha,
        "numerical": num,
        "ratio_eha_to_numerical": {
            "ms_per_sim_s": {c: round(eha["ms_per_sim_s"][c] / num["ms_per_sim_s"][c], 3) for c in CONTROLLERS},
            "ns_per_step": {c: round(eha["ns_per_step"][c] / num["ns_per_step"][c], 3) for c in CONTROLLERS},
        },
    }
    print(json.dumps(out, indent=2))


if __name__ == "__main__":
    main()
