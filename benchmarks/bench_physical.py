"""A physical plant file against the same plant built in: time per step, and the first load (derive + compile).

    python benchmarks/bench_physical.py [--pairs N] [--first N] [--skip-first]

* **step**: the EHA of Sec. 4.2 built in (``eha``, plants/eha.py) against the same plant written as physics
  (docs/examples/eha_physical.toml: its chain form derived, its module generated), the paper's 30 s run,
  each controller, warm caches, interleaved A, B, A, B, ...; prints the median CPU time per step of each and
  the median of the per-pair ratios B/A.  First as shipped (eha_physical.toml compiles its friction and leakage
  expressions into the loop, ``sim.expressions = "compiled"``, as the built-in's plant code is), then, as a
  second figure, the physical plant with ``sim.expressions = "auto"`` (its expressions read by the
  expression machine, as any plant file's by default).
* **first**: the first run of a new plant in an empty cache (a fresh process: import, derive, compile, run
  0.1 s), the DC motor written as physics (docs/examples/dc_motor.toml) against the same motor in the
  canonical form (docs/examples/dc_motor_canonical.py); prints the median wall and CPU seconds of each and
  the difference, and that a second process on the same cache derives nothing (the chain form is read from
  the disk cache).

Prints one JSON object.  Not a timed test: the machine is shared and noisy.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
EXAMPLES = os.path.join(ROOT, "docs", "examples")
CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")
CANONICAL = f"""
[plant]
model = "user"
file = "{os.path.join(EXAMPLES, "dc_motor_canonical.py")}"
n = 3
x0 = [0.5, 0.0, 0.0]
mismatched_channels = [2]
[disturbance]
d1 = "0"
d2 = "-0.02/J"
d3 = "Kt*0.3*sin(0.5*t)/(J*L) + b*0.02/(J*J)"
[sim]
t_end = 0.1
dt = 1e-4
"""
FIRST = """
import json, sys, time
t0 = time.perf_counter()
from dobtsmc import load_scenario, simulate
sc = load_scenario(sys.argv[1], ["sim.t_end=0.1"])
res = simulate(sc, "dobtsmc")
origin = None
if sc.plant.derived:
    from dobtsmc.plants.physical.model import chain_of
    origin = chain_of(sc.plant).origin
print(json.dumps({"wall": time.perf_counter() - t0, "origin": origin}))
"""


def _step_times(pairs: int, physical_sets: list, short_s: float = 3.0) -> dict:
    """Median CPU time per step of each plant and the median per-pair ratio physical / built-in, two ways:
    ``*_us_per_step`` divides a whole 30 s run by its steps (the per-call cost of building the record
    included); ``marginal_*`` is (30 s run - ``short_s`` run) / (the steps between): the loop's own cost
    per step, the fixed cost of a call taken out."""
    os.environ.pop("DOBTSMC_EXPRESSIONS", None)
    from dobtsmc import load_scenario, simulate

    scenarios = {
        "built-in": load_scenario("eha"),
        "physical": load_scenario(os.path.join(EXAMPLES, "eha_physical.toml"), physical_sets),
    }
    shorts = {k: sc.with_values({"sim.t_end": short_s}) for k, sc in scenarios.items()}
    out = {}
    for c in CONTROLLERS:
        for k in scenarios:
            simulate(scenarios[k], c)  # warm: compiled and loaded
            simulate(shorts[k], c)
        whole = {k: [] for k in scenarios}
        marginal = {k: [] for k in scenarios}
        for _ in range(pairs):
            for k, sc in scenarios.items():
                t0 = time.process_time()  # CPU time: on a shared machine wall time counts the others' load
                simulate(sc, c)
                t1 = time.process_time()
                simulate(shorts[k], c)
                t2 = time.process_time()
                whole[k].append((t1 - t0) / sc.nsteps)
                marginal[k].append(((t1 - t0) - (t2 - t1)) / (sc.nsteps - shorts[k].nsteps))
        out[c] = {
            "builtin_us_per_step": round(1e6 * statistics.median(whole["built-in"]), 3),
            "physical_us_per_step": round(1e6 * statistics.median(whole["physical"]), 3),
            "median_ratio": round(statistics.median(b / a for a, b in zip(whole["built-in"], whole["physical"])), 3),
            "marginal_builtin_us_per_step": round(1e6 * statistics.median(marginal["built-in"]), 3),
            "marginal_physical_us_per_step": round(1e6 * statistics.median(marginal["physical"]), 3),
            "marginal_median_ratio": round(
                statistics.median(b / a for a, b in zip(marginal["built-in"], marginal["physical"])), 3
            ),
        }
    return out


def _first(scenario: str, cache: str) -> tuple:
    """``(wall_s, cpu_s, origin)`` of one first run in a fresh process on the cache folder ``cache``."""
    env = dict(os.environ, DOBTSMC_CACHE_DIR=cache, PYTHONPATH=os.path.join(ROOT, "src"))
    env.pop("DOBTSMC_EXPRESSIONS", None)
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    out = subprocess.run([sys.executable, "-c", FIRST, scenario], env=env, check=True, capture_output=True, text=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    cpu = (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)
    return time.perf_counter() - t0, cpu, json.loads(out.stdout.strip().splitlines()[-1])["origin"]


def _first_times(repeat: int) -> dict:
    res = {}
    with tempfile.TemporaryDirectory() as tmp:
        canonical = os.path.join(tmp, "dc_canonical.toml")
        with open(canonical, "w") as fh:
            fh.write(CANONICAL)
        cases = {"physical (dc_motor.toml)": os.path.join(EXAMPLES, "dc_motor.toml"), "canonical": canonical}
        for label, scenario in cases.items():
            cold, warm = [], []
            for r in range(repeat):
                cache = os.path.join(tmp, f"cache-{len(res)}-{r}")
                cold.append(_first(scenario, cache))
                warm.append(_first(scenario, cache))
            res[label] = {
                "first_run_wall_s": round(statistics.median(c[0] for c in cold), 2),
                "first_run_cpu_s": round(statistics.median(c[1] for c in cold), 2),
                "second_run_wall_s": round(statistics.median(w[0] for w in warm), 2),
                "second_run_chain_form": warm[0][2],
            }
    p, c = res["physical (dc_motor.toml)"], res["canonical"]
    res["first_run_physical_minus_canonical_wall_s"] = round(p["first_run_wall_s"] - c["first_run_wall_s"], 2)
    res["first_run_physical_minus_canonical_cpu_s"] = round(p["first_run_cpu_s"] - c["first_run_cpu_s"], 2)
    return res


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5, help="interleaved pairs per controller (step)")
    ap.add_argument("--first", type=int, default=1, help="first runs per plant (each in an empty cache)")
    ap.add_argument("--skip-first", action="store_true")
    args = ap.parse_args(argv)
    res = {}
    if not args.skip_first:
        res["first_load"] = _first_times(args.first)
    res["step_as_shipped"] = _step_times(args.pairs, [])
    res["step_physical_expressions_interpreted"] = _step_times(args.pairs, ["sim.expressions=auto"])
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
