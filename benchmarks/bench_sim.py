#!/usr/bin/env python3
"""Speed of the compiled engine on the numerical example (Sec. 4.1) against the C yardstick.

The yardstick is ../shared/perf/closed_loop_ref.c beside the checkout (``--ref``; its README): a hand-written
C99 loop of the same closed loop in the engine's default setting, compiled here with
``gcc -std=c99 -O2``.  Where it is absent (a plain clone), the project's own hand-written C
loop benchmarks/c_ref/closed_loop.c (TSMC and DOBTSMC; an older setting of the loop, so its
ratios are not those of the shared yardstick) is the yardstick; the output says which.  The machine is shared and its speed drifts, so the comparison is
interleaved run by run: for each pair, one ``closed_loop_ref time CTRL 1 literal`` (its
``median_s`` of one timed 200 000-step run after its warm-up) then one timed
``simulate(sc, CTRL)`` in a warm worker process; the figure is the median of the per-pair
ratios engine / C, per controller (TSMC, ESOSMC, DOBTSMC).  Both sides read the same clock (``--clock``):
CPU time by default (the process's own, which the other jobs of a shared machine move least; the yardstick is
built from a copy whose timer reads CLOCK_PROCESS_CPUTIME_ID), or wall time.  The load average is printed.

Engines (``--engines``): ``new`` (this tree, defaults), ``rk4`` (this tree with
``sim.integral=rk4``, the previous default), ``old`` (``--old-src``, the pre-change
engine, run with its own ``DOBTSMC_CACHE_DIR``).  Each runs in its own worker subprocess
(PYTHONPATH = its src), so all are measured the same way.  Also the bare compiled loop
(``eng.run`` with a preallocated record) in this process.  Not a test.

    python benchmarks/bench_sim.py [--pairs 7] [--engines new,rk4,old] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(os.path.dirname(HERE), "src")
# the shared yardstick beside the main checkout (benchmarks/../../shared) or a worktree's (one folder deeper)
REFS = [os.path.join(HERE, *[".."] * k, "shared", "perf", "closed_loop_ref.c") for k in (2, 3)]
REF = next((r for r in REFS if os.path.isfile(r)), REFS[0])
OWN_REF = os.path.join(HERE, "c_ref", "closed_loop.c")  # the project's own C loop (TSMC, DOBTSMC): a clone has it
CTRLS = {"tsmc": 0, "esosmc": 1, "dobtsmc": 2}
WORKER = r"""
import sys, time
from dobtsmc import load_scenario, simulate
clock = time.process_time if sys.argv[1] == "cpu" else time.perf_counter
sc = load_scenario("numerical", sys.argv[2:])
for c in ("tsmc", "esosmc", "dobtsmc"):
    simulate(sc, c)
print("ready", flush=True)
for line in sys.stdin:
    c = line.strip()
    t = clock()
    simulate(sc, c)
    print(clock() - t, flush=True)
"""


class Worker:
    """A warm Python process running ``simulate`` on request (one engine version)."""

    def __init__(self, src: str, sets: list, cache: str | None, clock: str = "cpu"):
        env = dict(os.environ, PYTHONPATH=src)
        if cache:
            env["DOBTSMC_CACHE_DIR"] = cache
        self.p = subprocess.Popen(
            [sys.executable, "-c", WORKER, clock, *sets],
            stdin=subprocess.PIPE,
            stdout=subprocess.PIPE,
            text=True,
            env=env,
        )
        line = self.p.stdout.readline().strip()
        if line != "ready":
            raise RuntimeError(f"worker ({src}) did not start: {line!r}")

    def time(self, ctrl: str) -> float:
        self.p.stdin.write(ctrl + "\n")
        self.p.stdin.flush()
        return float(self.p.stdout.readline())

    def close(self) -> None:
        self.p.stdin.close()
        self.p.wait(timeout=60)


def build_ref(ref: str, work: str, clock: str = "cpu") -> str:
    """The yardstick built with gcc -std=c99 -O2; with ``clock`` "cpu" its timer reads the process's CPU time
    (a copy of the file with CLOCK_MONOTONIC replaced by CLOCK_PROCESS_CPUTIME_ID: the loop's code is the same)."""
    exe = os.path.join(work, "closed_loop_ref")
    if clock == "cpu":
        with open(ref) as f:
            text = f.read()
        if "CLOCK_MONOTONIC" not in text:
            raise RuntimeError(f"{ref}: no CLOCK_MONOTONIC timer to switch to CPU time")
        ref = os.path.join(work, "closed_loop_ref_cpu.c")
        with open(ref, "w") as f:
            f.write(text.replace("CLOCK_MONOTONIC", "CLOCK_PROCESS_CPUTIME_ID"))
    subprocess.run(["gcc", "-std=c99", "-O2", ref, "-o", exe, "-lm"], check=True, capture_output=True)
    return exe


def c_time(exe: str, ctrl: str) -> float:
    """Seconds of one timed 200 000-step run of the C loop ``exe`` (either yardstick)."""
    if os.path.basename(exe) == "closed_loop_own":  # benchmarks/c_ref/closed_loop.c: CONTROLLER [REPEATS]
        out = subprocess.run([exe, ctrl, "1"], check=True, capture_output=True, text=True)
        return float(json.loads(out.stdout)["ns_per_step"]) * 200_000 * 1e-9
    out = subprocess.run([exe, "time", str(CTRLS[ctrl]), "1", "literal"], check=True, capture_output=True, text=True)
    return float(json.loads(out.stdout)["median_s"])


def choose_yardstick(ref: str, work: str, clock: str = "cpu") -> tuple:
    """``(exe, label, controllers)``: the shared yardstick if present, else the project's own C loop."""
    if os.path.isfile(ref):
        return build_ref(ref, work, clock), f"{os.path.abspath(ref)} (the shared yardstick)", list(CTRLS)
    exe = os.path.join(work, "closed_loop_own")
    subprocess.run(["gcc", "-std=c99", "-O2", OWN_REF, "-o", exe, "-lm"], check=True, capture_output=True)
    label = f"benchmarks/c_ref/closed_loop.c (the project's own C loop; {ref} is absent; TSMC and DOBTSMC only; its own wall-time timer)"
    return exe, label, ["tsmc", "dobtsmc"]


def interleaved(exe: str, workers: dict, pairs: int, ctrls=tuple(CTRLS)) -> dict:
    """Per engine and controller: C and engine seconds of each pair, and the median ratio."""
    out = {e: {c: {"c_s": [], "engine_s": []} for c in ctrls} for e in workers}
    for _ in range(pairs):
        for c in ctrls:
            for e, w in workers.items():
                out[e][c]["c_s"].append(c_time(exe, c))
                out[e][c]["engine_s"].append(w.time(c))
    for e in out:
        for r in out[e].values():
            ratios = [a / b for a, b in zip(r["engine_s"], r["c_s"])]
            r["ratio_median"] = round(statistics.median(ratios), 3)
            r["ratios"] = [round(x, 3) for x in ratios]
            r["engine_ns_per_step_median"] = round(statistics.median(r["engine_s"]) / 200_000 * 1e9, 1)
            r["c_ns_per_step_median"] = round(statistics.median(r["c_s"]) / 200_000 * 1e9, 1)
    return out


def bare_loop(repeats: int, ctrls=tuple(CTRLS)) -> dict:
    """ns per step of the compiled loop alone (preallocated record), this tree, in this process."""
    import numpy as np

    from dobtsmc import load_scenario
    from dobtsmc.sim.codegen import load_engine
    from dobtsmc.sim.engine import initial_state, make_noise, record_arrays

    sc = load_scenario("numerical")
    sim = sc.data["sim"]
    out = {}
    for c in ctrls:
        spec = sc.spec(c)
        eng, dc = load_engine(sc, spec.layout)
        pc, pn, noise = spec.params(), np.ascontiguousarray(sc.pn, dtype=np.float64), make_noise(sc)
        s0 = initial_state(eng, pc, pn, spec.layout, sc.x0 + noise[0])
        record = record_arrays(sc, spec, sc.nsteps + 1, 1)
        quant = np.ascontiguousarray(sc.quantum)
        delay = int(sim["delay"])
        runs = []
        for _ in range(repeats + 1):
            state = eng.new_state(sc.x0, s0, len(sc.switch_on), delay)
            t = time.perf_counter()
            eng.run(
                state,
                (sc.p, pn, sc.switch_on, dc),
                (noise, quant),
                pc,
                (sc.dt, sc.nsteps, int(sim["substeps"]), delay),
                (False, sim["integral"] == "rk4"),
                record,
                0,
                sc.nsteps + 1,
                0,
            )  # one piece: the loop alone
            runs.append((time.perf_counter() - t) / sc.nsteps * 1e9)
        out[c] = round(statistics.median(runs[1:]), 1)
    return out


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--pairs", type=int, default=7)
    ap.add_argument("--engines", default="new,rk4,old")
    ap.add_argument("--ref", default=REF)
    ap.add_argument("--old-src", default="/work/wt-old/src")
    ap.add_argument("--old-cache", default=None, help="DOBTSMC_CACHE_DIR of the old engine (default: a temp dir)")
    ap.add_argument(
        "--clock",
        choices=("cpu", "wall"),
        default="cpu",
        help="CPU time (default: the shared machine's load moves it least) or wall time, the same for both sides",
    )
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    if shutil.which("gcc") is None:
        print("gcc is missing: nothing to compare with")
        return 0
    engines = [e for e in a.engines.split(",") if e]
    if "old" in engines and not os.path.isdir(a.old_src):
        print(f"engine 'old' skipped: --old-src {a.old_src} is not a folder", file=sys.stderr)
        engines.remove("old")
    with tempfile.TemporaryDirectory(prefix="bench-sim-") as work:
        exe, label, ctrls = choose_yardstick(a.ref, work, a.clock)
        if os.path.basename(exe) == "closed_loop_own":
            a.clock = "wall"  # the project's own C loop times itself in wall time: the engine the same
        print(f"yardstick: {label}", file=sys.stderr)
        specs = {
            "new": (SRC, [], None),
            "rk4": (SRC, ["sim.integral=rk4"], None),
            "old": (a.old_src, [], a.old_cache or os.path.join(work, "old-cache")),
        }
        workers = {e: Worker(*specs[e], clock=a.clock) for e in engines}
        load = os.getloadavg()[0]
        try:
            res = {
                "pairs": a.pairs,
                "ref": label,
                "clock": a.clock,
                "interleaved": interleaved(exe, workers, a.pairs, ctrls),
            }
            res["load"] = [round(load, 1), round(os.getloadavg()[0], 1)]
        finally:
            for w in workers.values():
                w.close()
    res["bare_loop_ns_per_step"] = bare_loop(a.pairs, ctrls)
    if a.json:
        print(json.dumps(res, indent=2))
    else:
        report(res)
    return 0


def report(res: dict) -> None:
    print(
        f"engine / C yardstick ({res['ref']}, gcc -std=c99 -O2, literal), median of {res['pairs']} "
        f"interleaved pairs; simulate() of 200 000 steps; {res['clock']} time; load average "
        f"{res['load'][0]} at the start, {res['load'][1]} at the end ({os.cpu_count()} cores)"
    )
    print(f"{'engine':8} {'controller':10} {'ratio':>7} {'engine ns/step':>15} {'C ns/step':>10}")
    for e, per in res["interleaved"].items():
        for c, r in per.items():
            print(
                f"{e:8} {c:10} {r['ratio_median']:7.3f} {r['engine_ns_per_step_median']:15.1f} "
                f"{r['c_ns_per_step_median']:10.1f}   ratios {r['ratios']}"
            )
    print(f"bare compiled loop (this tree, preallocated record), ns/step: {res['bare_loop_ns_per_step']}")


if __name__ == "__main__":
    sys.exit(main())
