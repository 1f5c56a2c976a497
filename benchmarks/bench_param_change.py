"""A changed plant parameter costs no compile: `dobtsmc simulate` of a user plant (tests/data/arm.toml,
three controllers, no plots) as is (A) and with `--set plant.params.m=...` (B, a new value each
time), interleaved A, B, A, B... after one warm-up run; prints each time, the medians, their
difference and their ratio.

    python benchmarks/bench_param_change.py [--pairs 5]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
ARM = os.path.join(ROOT, "tests", "data", "arm.toml")


def run(out: str, sets: list) -> float:
    """Wall time (s) of one `dobtsmc simulate` in a fresh process."""
    cmd = [sys.executable, "-m", "dobtsmc.cli", "simulate", ARM, "--out", out, "--overwrite", "--no-plots"]
    t0 = time.perf_counter()
    subprocess.run(cmd + [a for s in sets for a in ("--set", s)], check=True, capture_output=True)
    return time.perf_counter() - t0


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5)
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        out = os.path.join(tmp, "r")
        print(f"warm-up (compiles if the plant is new): {run(out, []):.2f} s")
        a, b = [], []
        for k in range(args.pairs):
            a.append(run(out, []))
            b.append(run(out, [f"plant.params.m={0.6 + 0.01 * k}"]))
            print(f"pair {k + 1}: A {a[-1]:.2f} s  B {b[-1]:.2f} s")
    ma, mb = statistics.median(a), statistics.median(b)
    ratios = statistics.median(y / x for x, y in zip(a, b))
    print(f"median A {ma:.2f} s, B {mb:.2f} s, B - A {mb - ma:+.2f} s, median ratio B/A {ratios:.3f}")


if __name__ == "__main__":
    main()
