"""First-run compile time of the engine: a built-in plant and a user plant, each in an empty cache.

    python benchmarks/bench_compile.py [--repeat N]

Each case runs ``dobtsmc simulate SCENARIO --controller dobtsmc --format none --no-plots``
in a fresh process with ``DOBTSMC_CACHE_DIR`` an empty temporary folder (so numba compiles
the controller kernel and the loop), then once more with the cache warm; the compile time
is the difference (wall and CPU time: on a loaded machine the CPU time is the guide to a
quiet one).  Prints one JSON object (seconds, median over ``--repeat``).  This is
the figure the docs and the CLI's "compiling" message quote.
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
CASES = {
    "built-in plant (numerical)": "numerical",
    "user plant (tests/data/myplant.toml)": os.path.join(ROOT, "tests", "data", "myplant.toml"),
}


def _run(scenario: str, cache: str, out: str) -> tuple:
    """``(wall_s, cpu_s)`` of one run in a fresh process (CPU: user + system of the child)."""
    env = dict(os.environ, DOBTSMC_CACHE_DIR=cache, PYTHONPATH=os.path.join(ROOT, "src"))
    cmd = [sys.executable, "-m", "dobtsmc.cli", "simulate", scenario, "--controller", "dobtsmc"]
    cmd += ["--format", "none", "--no-plots", "--out", out, "--overwrite"]
    r0 = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run(cmd, env=env, check=True, capture_output=True)
    r1 = resource.getrusage(resource.RUSAGE_CHILDREN)
    return time.perf_counter() - t0, (r1.ru_utime - r0.ru_utime) + (r1.ru_stime - r0.ru_stime)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--repeat", type=int, default=1)
    args = ap.parse_args(argv)
    res = {}
    for label, scenario in CASES.items():
        cold, warm = [], []
        for _ in range(args.repeat):
            with tempfile.TemporaryDirectory() as cache, tempfile.TemporaryDirectory() as tmp:
                cold.append(_run(scenario, cache, os.path.join(tmp, "o")))
                warm.append(_run(scenario, cache, os.path.join(tmp, "o")))
        res[label] = {
            "first_run_wall_s": round(statistics.median(c[0] for c in cold), 2),
            "warm_run_wall_s": round(statistics.median(w[0] for w in warm), 2),
            "compile_wall_s": round(statistics.median(c[0] - w[0] for c, w in zip(cold, warm)), 2),
            "compile_cpu_s": round(statistics.median(c[1] - w[1] for c, w in zip(cold, warm)), 2),
        }
    res["load_average"] = os.getloadavg()
    print(json.dumps(res, indent=2))
    return 0


if __name__ == "__main__":
    sys.exit(main())
