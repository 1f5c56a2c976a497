#!/usr/bin/env python3
"""Two or more source trees against each other on a built-in scenario (default the numerical example
of Sec. 4.1; ``--scenario eha``: Sec. 4.2), interleaved.

Each tree runs in its own warm worker process (``PYTHONPATH`` = its ``src``, its own
``DOBTSMC_CACHE_DIR``).  A round asks every worker in turn for the best of 3 timed
``simulate(SCENARIO, CTRL)`` runs (numerical: 200 000 steps; eha: 30 000), per controller; the figure is the median
over the rounds of the per-round ratio tree B / tree A (and the ratio of the best times).
Interleaving makes the machine's drift (2x within a minute on shared cores) hit both trees
alike.  Unlike ``bench_sim.py`` there is no C yardstick: it answers "did this change make the
engine faster or slower", not "how far from C".  Not a test.

    python benchmarks/bench_trees.py ROUNDS [--scenario NAME] SRC_A:CACHE_A SRC_B:CACHE_B
    e.g. git worktree add --detach /tmp/base main~3
         python benchmarks/bench_trees.py 9 /tmp/base/src:/tmp/cache-base src:/tmp/cache-new
"""

from __future__ import annotations

import os
import statistics
import subprocess
import sys

WORKER = r"""
import sys, time
from dobtsmc import load_scenario, simulate
sc = load_scenario(sys.argv[1], [])
for c in ("tsmc", "esosmc", "dobtsmc"):
    simulate(sc, c)
print("ready", flush=True)
for line in sys.stdin:
    c, best = line.strip(), float("inf")
    for _ in range(3):
        t = time.perf_counter()
        simulate(sc, c)
        best = min(best, time.perf_counter() - t)
    print(best, flush=True)
"""
CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")


def _worker(src: str, cache: str, scenario: str = "numerical") -> subprocess.Popen:
    env = dict(os.environ, PYTHONPATH=os.path.abspath(src), DOBTSMC_CACHE_DIR=os.path.abspath(cache))
    p = subprocess.Popen(
        [sys.executable, "-c", WORKER, scenario], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, env=env
    )
    if p.stdout.readline().strip() != "ready":
        raise RuntimeError(f"the worker for {src} did not start")
    return p


def main(argv=None) -> int:
    argv = list(sys.argv[1:] if argv is None else argv)
    scenario = "numerical"
    if "--scenario" in argv[:-1]:
        i = argv.index("--scenario")
        scenario = argv[i + 1]
        del argv[i : i + 2]
    if len(argv) < 3 or not argv[0].isdigit() or any(":" not in a for a in argv[1:]):
        print(__doc__.strip().splitlines()[-3], file=sys.stderr)
        return 2
    rounds, trees = int(argv[0]), [a.split(":", 1) for a in argv[1:]]
    procs = [_worker(src, cache, scenario) for src, cache in trees]
    times = {c: [[] for _ in trees] for c in CONTROLLERS}
    for _ in range(rounds):
        for c in CONTROLLERS:
            for i, p in enumerate(procs):
                p.stdin.write(c + "\n")
                p.stdin.flush()
                times[c][i].append(float(p.stdout.readline()))
    for p in procs:
        p.stdin.close()
        p.wait()
    print(f"{scenario}: best of 3 per round, {rounds} interleaved rounds; trees: " + ", ".join(src for src, _ in trees))
    for c, v in times.items():
        best = [min(x) * 1e3 for x in v]
        ratios = [
            f"{statistics.median(b / a for a, b in zip(v[0], v[i])):.3f} (best {best[i] / best[0]:.3f})"
            for i in range(1, len(v))
        ]
        print(f"{c:8s} best ms {[round(b, 1) for b in best]}  median ratio vs the first tree: {', '.join(ratios)}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
