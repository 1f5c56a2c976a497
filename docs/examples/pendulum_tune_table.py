"""Regenerate the pendulum tuning numbers of docs/design.md ("Worked example: a pendulum").

    python docs/examples/pendulum_tune_table.py [--workers N] [--out DIR] [--write]

Runs ``dobtsmc tune docs/examples/pendulum-tune.toml`` (30 trials of 20 runs; the same
trials on any number of workers) and prints the Markdown block that docs/design.md holds
between ``<!-- pendulum-tune: begin -->`` and ``<!-- pendulum-tune: end -->``; ``--write``
replaces that block in docs/design.md.  tests/test_docs.py (slow) checks the block is what
this script prints, so the numbers in the docs are the numbers the code gives.
"""

from __future__ import annotations

import argparse
import os
import re
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
RECIPE = os.path.join(HERE, "pendulum-tune.toml")
DESIGN = os.path.join(HERE, "..", "design.md")
BEGIN, END = "<!-- pendulum-tune: begin -->", "<!-- pendulum-tune: end -->"


def _g(v: float) -> str:
    return f"{v:.3g}"


def _stats(values: dict) -> tuple:
    from dobtsmc.analysis.tune import selected, statistic
    from dobtsmc.analysis.tune import Term

    def st(metric, stat, q=0.5):
        t = Term(metric, stat, q, 1.0)
        return statistic(t, selected(t, values))

    band = [st("x1_band_abs", "median"), st("x1_band_abs", "quantile", 0.95), st("x1_band_abs", "max")]
    return band, st("u_tv_per_s", "median")


def block(out: str, workers: int = 2) -> str:
    """Tune the pendulum into ``out`` and return the Markdown block of docs/design.md."""
    from dobtsmc.analysis.tune import run_tune

    run_tune(RECIPE, out, workers=workers)  # what `dobtsmc tune docs/examples/pendulum-tune.toml --out OUT` runs
    return table(out)


def table(out: str) -> str:
    """The Markdown block of docs/design.md from the pendulum's finished tuning folder ``out``."""
    import pyarrow.parquet as pq

    from dobtsmc import load_scenario
    from dobtsmc.analysis.check import check_design
    from dobtsmc.analysis.tune import load_recipe, n_complete, opened_study, run_values

    import optuna

    optuna.logging.set_verbosity(optuna.logging.WARNING)
    with opened_study(out) as study:
        best_t, done = study.best_trial, n_complete(study)
    rec = load_recipe(RECIPE)
    base_sc = load_scenario(rec.scenario)
    best_sc = load_scenario(os.path.join(out, "best.toml"))
    b, t = base_sc.data, best_sc.data
    tab = pq.read_table(os.path.join(out, "trials", f"trial-{best_t.number:05d}", "results.parquet"))
    (bb, btv), (tb, ttv) = _stats(_base_values(out, rec)), _stats(run_values(tab, rec.controller))
    omega = best_t.params["controller.c:pole"]
    c = t["controller"]["c"]
    rows = [
        ("gain, T", f"{_g(b['controller']['gain'])}, {_g(b['controller']['T'])}",
         f"{_g(t['controller']['gain'])}, {_g(t['controller']['T'])}"),
        ("c", f"[{', '.join(_g(x) for x in b['controller']['c'])}]",
         f"(p + {omega:.3g})^2 = [{', '.join(_g(x) for x in c)}]"),
        ("L", _g(b["observer"]["dob"]["L"]), _g(t["observer"]["dob"]["L"])),
        ("median / 95th percentile / max of the x1 band", " / ".join(_g(x) for x in bb), " / ".join(_g(x) for x in tb)),
        ("median u total variation per s", _g(btv), _g(ttv)),
    ]  # fmt: skip
    rep = check_design(os.path.join(out, "best.toml"), [], "dobtsmc")
    lines = [
        f"Measured ({done} trials of {rec.study.n_runs} runs; `tune-pendulum/report.md`;"
        " regenerate with `python docs/examples/pendulum_tune_table.py`):",
        "",
        f"| over the {rec.study.n_runs} runs (\\|x1\\| over [5, 10] s, rad) | defaults | best (trial {best_t.number}) |",
        "|---|---|---|",
        *(f"| {a} | {x} | {y} |" for a, x, y in rows),
        "",
        f"`dobtsmc check tune-pendulum/best.toml`: {'every check passes' if rep.ok else 'a check FAILS'}"
        f" ({', '.join(f'{i.name} {i.status}' for i in rep.items if i.status != 'info')}); the control's total"
        f" variation goes up {ttv / btv:.0f}-fold against the defaults.",
    ]
    return "\n".join(lines) + "\n"


def _base_values(out: str, rec) -> dict:
    import pyarrow.parquet as pq

    from dobtsmc.analysis.tune import run_values

    return run_values(pq.read_table(os.path.join(out, "base", "results.parquet")), rec.controller)


def documented() -> str:
    """The block docs/design.md holds now."""
    text = open(DESIGN, encoding="utf-8").read()
    m = re.search(re.escape(BEGIN) + r"\n(.*?)" + re.escape(END), text, re.S)
    if m is None:
        raise SystemExit(f"{DESIGN}: no {BEGIN} ... {END} block")
    return m.group(1)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", default=None, help="tuning folder (default: a temporary one)")
    ap.add_argument("--write", action="store_true", help="replace the block in docs/design.md")
    args = ap.parse_args(argv)
    with tempfile.TemporaryDirectory() as tmp:
        text = block(args.out or os.path.join(tmp, "tune-pendulum"), args.workers)
    sys.stdout.write(text)
    if args.write:
        old = open(DESIGN, encoding="utf-8").read()
        new = old.replace(BEGIN + "\n" + documented() + END, BEGIN + "\n" + text + END)
        with open(DESIGN, "w", encoding="utf-8") as fh:
            fh.write(new)
    return 0


if __name__ == "__main__":
    sys.exit(main())
