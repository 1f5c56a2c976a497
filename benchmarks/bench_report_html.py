#!/usr/bin/env python3
"""report.html of the large runs in headless Chromium: file size, load time, requests, console errors.

Runs, through the command line, ``simulate numerical`` (three 200,001-sample runs), the same
with ``--report-full-rate``, ``simulate eha``, a 300-run sweep (``eha-montecarlo`` with
``samples = 300``: 900 simulations), ``tune numerical-noise`` (40 trials) and ``reproduce all``,
then opens each report.html from ``file://`` with the network blocked (tests/browser_probe.py)
``ROUNDS`` times and prints the median load time (navigation start until every Bokeh document is
idle, i.e. drawn), the size, the requests beyond the file itself and the console errors.

``--libs`` instead compares the candidate libraries on the same data: the numerical example's 45
traces as 2,000-point envelopes, one page with Bokeh (BokehJS inlined) and one with Plotly
(plotly.js inlined), size and time to first paint / to drawn.  Not a test.

    python benchmarks/bench_report_html.py [--work DIR] [--rounds 3] [--reuse] [--only NAME ...]
    python benchmarks/bench_report_html.py --libs
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import time

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, os.path.join(HERE, "..", "tests"))
from browser_probe import browser_missing, probe  # noqa: E402


def _study_300(work):
    from importlib import resources

    text = (resources.files("dobtsmc.studies") / "eha-montecarlo.toml").read_text()
    path = os.path.join(work, "eha-mc-300.toml")
    with open(path, "w") as fh:
        fh.write(
            text.replace("samples = 1000", "samples = 300").replace('name = "eha-montecarlo"', 'name = "eha-mc-300"')
        )
    return path


def cases(work: str) -> dict:
    """name -> (command line arguments, report.html)."""
    d = lambda n: os.path.join(work, n)  # noqa: E731
    return {
        "simulate numerical": (["simulate", "numerical", "--out", d("num"), "--overwrite"], d("num")),
        "simulate numerical --report-full-rate": (
            ["simulate", "numerical", "--out", d("num-full"), "--overwrite", "--report-full-rate", "--format", "none"],
            d("num-full"),
        ),
        "simulate eha": (["simulate", "eha", "--out", d("eha"), "--overwrite"], d("eha")),
        "sweep (300 runs)": (["sweep", _study_300(work), "--out", d("sweep"), "--no-progress"], d("sweep")),
        "tune numerical-noise": (["tune", "numerical-noise", "--out", d("tune"), "--no-progress"], d("tune")),
        "reproduce all": (["reproduce", "all", "--out", d("repro"), "--overwrite"], d("repro")),
    }


def run(work: str, rounds: int, reuse: bool, only) -> None:
    os.makedirs(work, exist_ok=True)
    print(
        f"{'report':40s} {'make (s)':>9s} {'size (MB)':>10s} {'load (s)':>9s} {'min/max':>12s} requests errors figures"
    )
    for name, (args, folder) in cases(work).items():
        if only and not any(o in name for o in only):
            continue
        path = os.path.join(folder, "report.html")
        made = float("nan")
        if not (reuse and os.path.exists(path)):
            if name.startswith(("sweep", "tune")) and os.path.exists(folder):
                subprocess.run(["rm", "-rf", folder], check=True)
            t = time.perf_counter()
            subprocess.run([sys.executable, "-m", "dobtsmc.cli", *args], check=True, stdout=subprocess.DEVNULL)
            made = time.perf_counter() - t
        res = [probe(path) for _ in range(rounds)]
        loads = [r["load_s"] for r in res]
        print(
            f"{name:40s} {made:9.1f} {os.path.getsize(path) / 1e6:10.2f} {statistics.median(loads):9.2f} "
            f"{min(loads):5.2f}/{max(loads):5.2f} {max(len(r['requests']) for r in res):8d} "
            f"{max(len(r['errors']) for r in res):6d} {len(res[0]['figures']):7d}",
            flush=True,
        )


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--work", default="/tmp/dobtsmc-bench-report")
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--reuse", action="store_true", help="measure existing report.html files, do not re-run")
    ap.add_argument("--only", nargs="*", default=None, help="substrings of the case names to run")
    ap.add_argument("--libs", action="store_true", help="compare Bokeh and Plotly on the same traces")
    a = ap.parse_args()
    why = browser_missing()
    if why:
        sys.exit(f"bench_report_html: {why}")
    if a.libs:
        from bench_report_libs import compare

        compare(a.work, a.rounds)
    else:
        run(a.work, a.rounds, a.reuse, a.only)


if __name__ == "__main__":
    main()
