#!/usr/bin/env python3
"""What a study and a tuning cost beyond their kernel: fixed and marginal cost per run; prints one JSON object.

    python benchmarks/bench_sweep.py [--study FILE|NAME] [--sizes 20 50 200] [--workers 1 2] [--rounds 3]
                                     [--recipe FILE] [--trials 3 8] [--tune-workers 2] [--no-tune]

For any study (a file or a built-in name; default the held-out third-order plant's,
benchmarks/data/heldout3-sweep.toml), in rounds (interleaved: A, B, A, B ...; the median of the
per-round ratios is quoted, the machine being shared):

* ``simulate_s_per_run``: the in-process :func:`dobtsmc.simulate` of one controller run, scenarios
  built beforehand (the first ``--kernel-runs`` runs of the study, every controller), median over them;
* for each ``--workers`` count and each of the ``--sizes`` (the study's ``samples`` set to it), the wall
  time of ``dobtsmc sweep`` in a new process, report and plots included (``--no-report``: without the
  report); from the two largest sizes the **marginal** cost per controller run (start-up cancels) and
  the **fixed** cost (the smallest sweep's wall minus its runs at the marginal cost); the marginal cost
  over ``simulate_s_per_run`` (side by side, each round), and each size's wall beyond its kernel time
  (its runs x controllers x ``simulate_s_per_run``);
* a tuning (``--recipe``, default docs/examples/pendulum-tune.toml): ``dobtsmc tune`` in a new process
  with ``--trials`` of the two counts, the marginal cost per trial, and the trial's kernel: its
  robustness runs x the in-process ``simulate()`` of the base design, divided by the workers.

Every figure comes as wall time and as CPU time (``*_cpu``: the command's process and its workers against
the in-process kernel's CPU time, not divided by the workers): on a shared, loaded machine the CPU time
is the better guide to the wall time on a quiet one.

A study whose size is a grid (no ``samples`` to set) runs at its own size only (no marginal cost).
Targets (docs/engine.md, "Studies and tuning"): marginal <= 1.15 x simulate() per run; a 20-plant
sweep within 1.5 s of its kernel; a trial within 1.3 x its kernel / workers.  Not a test.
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
sys.path.insert(0, SRC)

import tomli_w  # noqa: E402

from dobtsmc.analysis.study import load_study  # noqa: E402
from dobtsmc.sim.engine import simulate  # noqa: E402

DEFAULT_STUDY = os.path.join(HERE, "data", "heldout3-sweep.toml")
DEFAULT_RECIPE = os.path.join(os.path.dirname(HERE), "docs", "examples", "pendulum-tune.toml")


def study_file(source: str, samples: "int | None", folder: str) -> str:
    """The study ``source`` resolved (its scenario written in full) with ``samples`` draws per grid point."""
    d = load_study(source).to_dict()
    if samples is not None:
        d["samples"] = samples
    if not d["random"]:
        del d["random"]
    path = os.path.join(folder, f"study-{samples}.toml")
    with open(path, "wb") as fh:
        tomli_w.dump(d, fh)
    return path


def kernel_per_run(study, runs: int) -> tuple:
    """``(wall, cpu)``: median seconds of one in-process ``simulate()`` (scenario built beforehand) over the first
    ``runs`` runs x every controller; a run that fails (diverges) is left out."""
    base = study.base_scenario
    scen = [base.with_values(dict(study.run_values(i)[1])) for i in range(min(runs, study.n_runs))]
    walls, cpus = [], []
    for sc in scen:
        for c in study.controllers:
            t0, c0 = time.perf_counter(), time.process_time()
            try:
                simulate(sc, c)
            except Exception:  # noqa: BLE001 - a diverged run is not a kernel figure
                continue
            walls.append(time.perf_counter() - t0)
            cpus.append(time.process_time() - c0)
    return statistics.median(walls), statistics.median(cpus)


def wall(cmd: list, out: str) -> tuple:
    """``(wall, cpu)`` seconds of ``dobtsmc <cmd> --out out`` in a new process (``out`` removed first, untimed):
    its wall time and the CPU time of it and its children (its workers)."""
    shutil.rmtree(out, ignore_errors=True)
    before = resource.getrusage(resource.RUSAGE_CHILDREN)
    t0 = time.perf_counter()
    subprocess.run([sys.executable, "-m", "dobtsmc.cli", *cmd, "--out", out], check=True, capture_output=True)
    t = time.perf_counter() - t0
    after = resource.getrusage(resource.RUSAGE_CHILDREN)
    return t, (after.ru_utime - before.ru_utime) + (after.ru_stime - before.ru_stime)


def sweep_round(files: dict, workers: list, tmp: str, report: bool) -> dict:
    """One round: every size on every worker count, in that order."""
    extra = [] if report else ["--no-report"]
    return {
        (w, n): wall(["sweep", path, "--workers", str(w), "--no-progress", *extra], os.path.join(tmp, f"sw{w}-{n}"))
        for w in workers
        for n, path in files.items()
    }


def tune_round(recipe: str, trials: list, w: int, tmp: str) -> dict:
    out = {
        t: wall(["tune", recipe, "--trials", str(t), "--workers", str(w), "--no-progress"], os.path.join(tmp, f"tu{t}"))
        for t in trials
    }
    with open(os.path.join(tmp, f"tu{trials[-1]}", "timing.json")) as fh:  # the tuning's own per-trial figures
        timing = json.load(fh)
    n = max(1, timing["trials"])
    out["timing"] = {k: timing[k] / n for k in ("loop_s", "eval_s", "busy_s", "ask_s", "tell_s")}
    return out


def sweep_figures(rounds: list, kernels: list, sizes: list, workers: list, n_ctl: int, cpu: bool = False) -> dict:
    """Per worker count: marginal and fixed cost, the ratio to simulate(), each size beyond its kernel (medians);
    ``cpu``: of the CPU times (the sweep's process and its workers; the kernel's in-process CPU time), where a
    worker count's kernel is not divided by the workers."""
    j = int(cpu)
    rounds = [{key: v[j] for key, v in r.items()} for r in rounds]
    kernels = [k[j] for k in kernels]
    out = {}
    for w in workers:
        fig = {"wall_s": {n: [round(r[(w, n)], 3) for r in rounds] for n in sizes}}
        if len(sizes) >= 2:
            a, b = sizes[-2], sizes[-1]
            marg = [(r[(w, b)] - r[(w, a)]) / ((b - a) * n_ctl) for r in rounds]
            fig["marginal_s_per_controller_run"] = round(statistics.median(marg), 6)
            fig["marginal_over_simulate_median"] = round(statistics.median(m / k for m, k in zip(marg, kernels)), 3)
            fig["fixed_s"] = round(
                statistics.median(r[(w, sizes[0])] - sizes[0] * n_ctl * m for r, m in zip(rounds, marg)), 3
            )
            fig["marginal_from"] = f"{b} minus {a} runs"
        fig["beyond_kernel_s"] = {
            n: round(statistics.median(r[(w, n)] - n * n_ctl * k / w for r, k in zip(rounds, kernels)), 3)
            for n in sizes
        }
        out[str(w)] = fig
    return out


def tune_figures(rounds: list, kernels: list, trials: list, n_runs: int, w: int, cpu: bool = False) -> dict:
    """The marginal cost per trial and its ratio to the trial's kernel / workers (``cpu``: CPU times, the kernel
    not divided)."""
    j = int(cpu)
    timing = [r["timing"] for r in rounds]
    rounds = [{key: v[j] for key, v in r.items() if key != "timing"} for r in rounds]
    kernels = [k[j] for k in kernels]
    w = 1 if cpu else w
    a, b = trials[0], trials[-1]
    per = [(r[b] - r[a]) / (b - a) for r in rounds]
    kernel = [n_runs * k / w for k in kernels]
    return {
        "workers": w,
        "runs_per_trial": n_runs,
        "wall_s": {t: [round(r[t], 3) for r in rounds] for t in trials},
        "marginal_s_per_trial": round(statistics.median(per), 4),
        "trial_kernel_s": round(statistics.median(kernel), 4),
        "trial_over_kernel_median": round(statistics.median(p / k for p, k in zip(per, kernel)), 3),
        # timing.json of the larger tuning, per trial: the loop's wall, run_study's, the workers' time in runs,
        # the optimiser's ask and tell (SQLite)
        "timing_per_trial_s": {k: round(statistics.median(t[k] for t in timing), 4) for k in timing[0]},
    }


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--study", default=DEFAULT_STUDY)
    ap.add_argument("--sizes", type=int, nargs="+", default=[20, 50, 200], help="samples of the sweeps")
    ap.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    ap.add_argument("--rounds", type=int, default=3)
    ap.add_argument("--kernel-runs", type=int, default=10)
    ap.add_argument("--no-report", action="store_true", help="sweeps without report.html")
    ap.add_argument("--recipe", default=DEFAULT_RECIPE)
    ap.add_argument("--trials", type=int, nargs=2, default=[3, 8])
    ap.add_argument("--tune-workers", type=int, default=2)
    ap.add_argument("--no-tune", action="store_true")
    a = ap.parse_args(argv)
    study = load_study(a.study).prepared()
    sized = bool(study.random)  # samples scale the study (a pure grid has its own size)
    sizes = sorted(a.sizes) if sized else [study.n_runs]
    recipe_study = None
    if not a.no_tune:
        from dobtsmc.analysis.tune import load_recipe

        recipe_study = load_recipe(a.recipe).study
    res = {"study": os.path.relpath(a.study) if os.path.exists(a.study) else a.study}
    with tempfile.TemporaryDirectory(prefix="bench-sweep-") as tmp:
        files = {n: study_file(a.study, n if sized else None, tmp) for n in sizes}
        wall(["sweep", files[sizes[0]], "--workers", "1", "--no-progress"], os.path.join(tmp, "warm"))  # caches
        rounds, kernels, t_rounds, t_kernels = [], [], [], []
        for _ in range(a.rounds):  # interleaved: the in-process kernel, then the sweeps, then the tuning
            kernels.append(kernel_per_run(study, a.kernel_runs))
            rounds.append(sweep_round(files, a.workers, tmp, not a.no_report))
            if recipe_study is not None:
                t_kernels.append(kernel_per_run(recipe_study, a.kernel_runs))
                t_rounds.append(tune_round(a.recipe, a.trials, a.tune_workers, tmp))
    n_ctl = len(study.controllers)
    res.update(
        {
            "controllers": list(study.controllers),
            "samples_per_run": study.base_scenario.nsteps + 1,
            "report": not a.no_report,
            "simulate_s_per_run_wall_cpu": [[round(x, 6) for x in k] for k in kernels],
            "sweep_wall": sweep_figures(rounds, kernels, sizes, a.workers, n_ctl),
            "sweep_cpu": sweep_figures(rounds, kernels, sizes, a.workers, n_ctl, cpu=True),
        }
    )
    if recipe_study is not None:
        n = recipe_study.n_runs
        res["tune_wall"] = tune_figures(t_rounds, t_kernels, a.trials, n, a.tune_workers)
        res["tune_cpu"] = tune_figures(t_rounds, t_kernels, a.trials, n, a.tune_workers, cpu=True)
        res["tune_recipe"] = os.path.relpath(a.recipe)
        res["tune_simulate_s_per_run_wall_cpu"] = [[round(x, 6) for x in k] for k in t_kernels]
    res["load_average"] = [round(x, 2) for x in os.getloadavg()]
    print(json.dumps(res, indent=1))
    return 0


if __name__ == "__main__":
    sys.exit(main())
