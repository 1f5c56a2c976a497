"""Wall and CPU time of the everyday command, ``dobtsmc simulate numerical --no-plots --no-report``, warm caches.

    python benchmarks/bench_cli.py [--rounds 7] [--other /work/baseline/src --other-cache DIR] [--phases]
                                   [--overwrite] [--outputs]

``--outputs``: the command with its plots and report.html (``dobtsmc simulate numerical``), as a user types it.

Each round runs the command once per tree in a fresh process (this tree, then ``--other``
if given: interleaved A, B, A, B ...), each with its own warm ``DOBTSMC_CACHE_DIR`` (a
first, untimed run fills it), into a new ``--out`` folder (removed, untimed, before each
run: the command as a user types it; ``--overwrite`` instead reruns into the previous
folder with ``--overwrite``, which adds the check of the old folder's files).
``--no-report`` is passed to a tree that has it (older trees write no report).  Prints the
median wall time, the median CPU time of the process and its children
(``resource.getrusage``; on a shared, loaded machine the CPU time is the better guide to
the wall time on a quiet one), the median ratio this / other per round, and the size of
what was written.  ``--phases`` adds an in-process breakdown of this tree (wall and CPU of
the imports, scenario, engine load, first and further runs, metrics, Parquet), the profile
the CLI is held to.  Not a test.
"""

from __future__ import annotations

import argparse
import json
import os
import resource
import shutil
import statistics
import subprocess
import sys
import tempfile
import time

HERE = os.path.dirname(os.path.abspath(__file__))
SRC = os.path.join(os.path.dirname(HERE), "src")
CMD = ["simulate", "numerical", "--no-plots"]
PHASES = r"""
import sys, time
marks = [("start", time.perf_counter(), time.process_time())]
def mark(name):
    marks.append((name, time.perf_counter(), time.process_time()))
import numpy
mark("import numpy")
import numba
mark("import numba")
from dobtsmc.scenario import load_scenario
from dobtsmc.sim.engine import simulate
from dobtsmc.sim.codegen import load_engine
from dobtsmc.analysis.metrics import compute_metrics, explain_metrics
mark("import dobtsmc")
sc = load_scenario("numerical")
mark("load_scenario")
load_engine(sc, sc.spec("tsmc").layout)
mark("load_engine (generated modules)")
runs = [simulate(sc, "tsmc")]
mark("first simulate (loads the cached machine code)")
runs += [simulate(sc, c) for c in ("esosmc", "dobtsmc")]
mark("two more simulate")
for r in runs:
    explain_metrics(r, compute_metrics(r))
mark("metrics x3")
import pyarrow.parquet
mark("import pyarrow.parquet")
for i, r in enumerate(runs):
    r.to_parquet(f"{sys.argv[1]}/{i}.parquet")
mark("to_parquet x3 (serial)")
print({b[0]: (b[1] - a[1], b[2] - a[2]) for a, b in zip(marks, marks[1:])})
"""


PYC = tempfile.mkdtemp(prefix="bench-cli-pyc-")  # .pyc files of the runs (removed at the end)


def _env(src: str, cache: str) -> dict:
    """The child's environment: its tree, its cache, and byte-code caching as in an installed package
    (``PYTHONDONTWRITEBYTECODE`` dropped; the .pyc files go to a temporary folder, never into a tree)."""
    pyc = os.path.join(PYC, str(abs(hash(src))))
    env = dict(os.environ, PYTHONPATH=src, DOBTSMC_CACHE_DIR=cache, PYTHONPYCACHEPREFIX=pyc)
    env.pop("PYTHONDONTWRITEBYTECODE", None)
    return env


OUTPUTS = False  # --outputs: with the plots and report.html


def command(src: str) -> list:
    """The command for a tree: ``--no-report`` where the tree has it (none of the two with ``--outputs``)."""
    if OUTPUTS:
        return CMD[:2]
    with open(os.path.join(src, "dobtsmc", "cli.py")) as fh:
        return CMD + (["--no-report"] if "--no-report" in fh.read() else [])


def run_once(src: str, cache: str, out: str, overwrite: bool = False) -> tuple:
    """``(wall_s, cpu_s)`` of one CLI run in a fresh process (into a new ``out``, or over it with ``overwrite``)."""
    env = _env(src, cache)
    if not overwrite:
        shutil.rmtree(out, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t = time.perf_counter()
    subprocess.run(
        [sys.executable, "-m", "dobtsmc.cli", *command(src), "--out", out, *(["--overwrite"] if overwrite else [])],
        env=env,
        check=True,
        capture_output=True,
    )
    wall = time.perf_counter() - t
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return wall, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def _size(folder: str) -> float:
    return sum(os.path.getsize(os.path.join(folder, f)) for f in os.listdir(folder)) / 1e6


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--rounds", type=int, default=7)
    ap.add_argument("--cache", default=os.environ.get("DOBTSMC_CACHE_DIR"), help="this tree's DOBTSMC_CACHE_DIR")
    ap.add_argument("--other", default=None, help="another tree's src (e.g. /work/baseline/src)")
    ap.add_argument("--other-cache", default=None, help="its DOBTSMC_CACHE_DIR")
    ap.add_argument("--phases", action="store_true", help="also an in-process breakdown of this tree")
    ap.add_argument("--overwrite", action="store_true", help="rerun into the previous folder with --overwrite")
    ap.add_argument("--outputs", action="store_true", help="with the plots and report.html")
    a = ap.parse_args(argv)
    global OUTPUTS
    OUTPUTS = a.outputs
    trees = {"this": (SRC, a.cache)}
    if a.other:
        trees["other"] = (a.other, a.other_cache)
    res = {name: {"wall_s": [], "cpu_s": []} for name in trees}
    with tempfile.TemporaryDirectory(prefix="bench-cli-") as tmp:
        for name, (src, cache) in trees.items():
            trees[name] = (src, cache or os.path.join(tmp, f"cache-{name}"))
            run_once(*trees[name], os.path.join(tmp, name))  # warm the cache (untimed)
            res[name]["written_MB"] = round(_size(os.path.join(tmp, name)), 1)
        for _ in range(a.rounds):  # interleaved
            for name, (src, cache) in trees.items():
                w, c = run_once(src, cache, os.path.join(tmp, name), a.overwrite)
                res[name]["wall_s"].append(round(w, 3))
                res[name]["cpu_s"].append(round(c, 3))
        if a.phases:
            out = subprocess.run(
                [sys.executable, "-c", PHASES, tmp],
                env=_env(SRC, trees["this"][1]),
                check=True,
                capture_output=True,
                text=True,
            )
            res["phases_wall_cpu_s"] = {k: [round(w, 3), round(c, 3)] for k, (w, c) in eval_dict(out.stdout).items()}
    for name in trees:
        r = res[name]
        r["wall_median_s"], r["cpu_median_s"] = statistics.median(r["wall_s"]), statistics.median(r["cpu_s"])
    if "other" in res:
        res["ratio_this_other_wall_median"] = round(
            statistics.median(a / b for a, b in zip(res["this"]["wall_s"], res["other"]["wall_s"])), 3
        )
        res["ratio_this_other_cpu_median"] = round(
            statistics.median(a / b for a, b in zip(res["this"]["cpu_s"], res["other"]["cpu_s"])), 3
        )
    res["load_average"] = os.getloadavg()
    shutil.rmtree(PYC, ignore_errors=True)
    print(json.dumps(res, indent=2))
    return 0


def eval_dict(text: str) -> dict:
    """The phases dict the helper printed (a Python literal of str -> (wall, cpu); parsed, never evaluated)."""
    import ast

    return ast.literal_eval(text.strip())


if __name__ == "__main__":
    sys.exit(main())
