#!/usr/bin/env python3
"""Cost of one controller step: exported C, the Python DiscreteController and the FMU through FMPy.

Prints, per precision (double, single):
  - C: ns per ``P_step`` call (a harness compiled with ``gcc -std=c99 -O2`` replays the
    golden vectors many times; median and min over the replays), and the replay's max
    ``|u - u_golden|``;
  - FMU: us per step through FMPy (``FMU2Slave`` loop of setReal + doStep + getReal, the
    cost a Python master pays) and ``simulate_fmu`` wall time / steps, with the replay
    check (FMPy's ``u`` shifted by one sample against the golden ``u``);
and once: us per ``DiscreteController.step`` call (numerical example, ``dobtsmc``).

The export comes from ``--dir`` / ``--dir-single``, else ``dobtsmc.export.export_controller``
if it exists, else the stand-in of tests/standin_export.py (see its "law" field: the
stand-in's C law is trivial, so its C number is the call and harness floor).  Not a test.

    python benchmarks/bench_export.py [--dir D] [--dir-single D] [--prefix P] [--json]
"""

from __future__ import annotations

import argparse
import json
import math
import os
import shutil
import statistics
import sys
import tempfile
import time

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import export_common as ec  # noqa: E402


def load_rows(e: ec.Export) -> np.ndarray:
    return np.loadtxt(e.vectors, delimiter=",", skiprows=1, ndmin=2)


def bench_c(e: ec.Export, work: str, total_steps: int) -> dict:
    exe = ec.build_harness("gcc", e, os.path.join(work, f"harness-{e.precision}"), ["-O2"])
    n = sum(1 for _ in open(e.vectors)) - 1
    repeats = max(7, math.ceil(total_steps / max(n, 1)))
    r = ec.run_harness([exe, e.vectors, str(repeats)])
    return {
        "ns_per_step_median": r["ns_per_step_median"],
        "ns_per_step_min": r["ns_per_step_min"],
        "replay_max_abs_diff": r["max_abs_diff"],
        "samples": int(r["samples"]),
        "repeats": repeats,
        "cflags": "-std=c99 -O2",
    }


def bench_python(rows: np.ndarray, steps: int, repeats: int, scenario: str = "numerical", sets: tuple = ()) -> dict:
    from dobtsmc import load_scenario
    from dobtsmc.controllers.discrete import DiscreteController

    sc = load_scenario(scenario, list(sets))
    ctl = DiscreteController(sc, "dobtsmc")
    ys = np.ascontiguousarray(np.resize(rows[:, 1:-1], (steps, rows.shape[1] - 2)))
    if ys.shape[1] != ctl.layout.ny:
        raise ValueError(f"the vectors have {ys.shape[1]} y columns, the {scenario} controller takes {ctl.layout.ny}")
    ctl.reset(ys[0])
    for k in range(min(steps, 1000)):  # warm-up
        ctl.step(k * sc.dt, ys[k])
    runs = []
    for _ in range(repeats):
        ctl.reset(ys[0])
        t0 = time.perf_counter()
        for k in range(steps):
            ctl.step(k * sc.dt, ys[k])
        runs.append((time.perf_counter() - t0) / steps * 1e6)
    return {
        "us_per_step_median": statistics.median(runs),
        "us_per_step_min": min(runs),
        "steps": steps,
        "repeats": repeats,
        "controller": f"dobtsmc ({scenario})",
    }


def _slave_loop(fmu: str, rows: np.ndarray, ts: float, repeats: int) -> list:
    import fmpy
    from fmpy.fmi2 import FMU2Slave

    unzip = fmpy.extract(fmu)
    md = fmpy.read_model_description(unzip)
    vr = {v.name: v.valueReference for v in md.modelVariables}
    vin, vu = [vr[n] for n in md_inputs(md)], [vr["u"]]
    s = FMU2Slave(
        guid=md.guid, unzipDirectory=unzip, modelIdentifier=md.coSimulation.modelIdentifier, instanceName="bench"
    )
    s.instantiate()
    ys = [list(r) for r in rows[:, 1:-1]]
    runs = []
    try:
        for _ in range(repeats):
            s.setupExperiment(startTime=0.0)
            s.enterInitializationMode()
            s.setReal(vin, ys[0])
            s.exitInitializationMode()
            t0 = time.perf_counter()
            for k, y in enumerate(ys):
                s.setReal(vin, y)
                s.doStep(currentCommunicationPoint=k * ts, communicationStepSize=ts)
                s.getReal(vu)
            runs.append((time.perf_counter() - t0) / len(ys) * 1e6)
            s.reset()
    finally:
        s.terminate()
        s.freeInstance()
        shutil.rmtree(unzip, ignore_errors=True)
    return runs


def md_inputs(md: object) -> list:
    return [v.name for v in md.modelVariables if v.causality == "input"]


def bench_fmu(e: ec.Export, rows: np.ndarray, work: str, repeats: int) -> dict:
    import fmpy
    from fmpy.validation import validate_fmu

    from dobtsmc.export.fmu import build_fmu

    d = shutil.copytree(e.dir, os.path.join(work, f"fmu-{e.precision}"))
    fmu = build_fmu(d, e.prefix, e.names, e.ts, f"{e.law}, {e.precision}")
    sig = np.zeros(len(rows), dtype=[("time", np.float64)] + [(n, np.float64) for n in e.names])
    sig["time"] = rows[:, 0]
    for j, n in enumerate(e.names):
        sig[n] = rows[:, 1 + j]
    t0 = time.perf_counter()
    res = fmpy.simulate_fmu(
        fmu, start_time=0.0, stop_time=len(rows) * e.ts, step_size=e.ts, output_interval=e.ts, input=sig, output=["u"]
    )
    wall = time.perf_counter() - t0
    g = rows[:, -1]
    runs = _slave_loop(fmu, rows, e.ts, repeats)
    return {
        "validate_problems": validate_fmu(fmu),
        "loop_us_per_step_median": statistics.median(runs),
        "loop_us_per_step_min": min(runs),
        "simulate_fmu_us_per_step": wall / len(rows) * 1e6,
        "replay_max_rel_diff_shifted": float(np.max(np.abs(res["u"][1:] - g)) / np.max(np.abs(g))),
        "replay_max_rel_diff_naive": float(np.max(np.abs(res["u"][:-1] - g)) / np.max(np.abs(g))),
        "steps": len(rows),
    }


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ec.add_export_arguments(ap)
    ap.add_argument("--c-steps", type=int, default=5_000_000, help="C steps timed in all (>= 7 replays)")
    ap.add_argument("--py-steps", type=int, default=20_000)
    ap.add_argument("--repeats", type=int, default=5, help="Python and FMU loop repeats")
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    with tempfile.TemporaryDirectory(prefix="bench-export-") as work:
        ex = ec.prepare(work, a.prefix, {"double": a.dir, "single": a.dir_single}, a.t_end, a.scenario, tuple(a.set))
        out = {"law": ex["double"].law, "ts": ex["double"].ts, "c": {}, "fmu": {}}
        for p, e in ex.items():
            rows = load_rows(e)
            out["c"][p] = bench_c(e, work, a.c_steps)
            out["fmu"][p] = bench_fmu(e, rows, work, a.repeats)
        d = ex["double"]
        out["python"] = bench_python(load_rows(d), a.py_steps, a.repeats, d.scenario, d.sets)
    if a.json:
        print(json.dumps(out, indent=2))
    else:
        report(out)
    return 0


def report(out: dict) -> None:
    print(f"law: {out['law']}   Ts = {out['ts']:g} s")
    print(
        "(the golden u is the double Python kernel's: a single export replayed open loop drifts from it,\n"
        " as float32 flips Remark-3 signs of a sigma near 0 and u_n integrates them with no feedback;\n"
        " check single precision in closed loop: dobtsmc.export.cloop.run_c_in_loop)"
    )
    for p in ("double", "single"):
        c, f = out["c"][p], out["fmu"][p]
        print(
            f"C P_step ({p}, -O2)          {c['ns_per_step_median']:10.2f} ns/call  (min {c['ns_per_step_min']:.2f}; "
            f"{c['samples']} samples x {c['repeats']}; replay max |du| = {c['replay_max_abs_diff']:.3g})"
        )
        print(
            f"FMU via FMPy ({p}) loop      {f['loop_us_per_step_median']:10.2f} us/step  (setReal+doStep+getReal; "
            f"min {f['loop_us_per_step_min']:.2f})"
        )
        print(
            f"FMU via FMPy ({p}) simulate  {f['simulate_fmu_us_per_step']:10.2f} us/step  (simulate_fmu wall / "
            f"{f['steps']} steps)"
        )
        print(
            f"  validate_fmu problems: {len(f['validate_problems'])}; replay max rel diff: shifted "
            f"{f['replay_max_rel_diff_shifted']:.3g}, naive {f['replay_max_rel_diff_naive']:.3g}"
        )
    py = out["python"]
    print(
        f"Python DiscreteController.step {py['us_per_step_median']:8.2f} us/call  (min {py['us_per_step_min']:.2f}; "
        f"{py['controller']}, {py['steps']} steps x {py['repeats']})"
    )


if __name__ == "__main__":
    sys.exit(main())
