"""The servo arm's x1 bands: the nominal model equal to the plant, and +-10 % on every parameter.

    python docs/examples/servo_mismatch.py [--figure docs/figures/servo_mismatch.png] [--tuned]

prints the table of docs/user_plant.md ("A worked example") and draws its figure.  The
controller always uses the nominal model (``plant.nominal``: the declared values); the
simulated plant is the nominal one, every parameter 10 % above it (``plant.variation =
"listed"`` with ``plant.variance.* = "10%"``) or every one 10 % below (``"signs"``, all -1).
The band is ``max |x1|`` over the metrics window [5, 10] s (rad); a run that leaves a
state's divergence bound (docs/engine.md, "Divergence") is reported as "diverges at t = ...".  ``--tuned``: with the design servo-tune.toml found (:data:`TUNED`).
"""

from __future__ import annotations

import argparse
import os

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics
from dobtsmc.errors import SimulationDiverged

HERE = os.path.dirname(os.path.abspath(__file__))
SCENARIO = os.path.join(HERE, "servo.toml")
NAMES = ("J", "b", "K", "R", "L", "mgl")
TEN = [f'plant.variance.{q}="10%"' for q in NAMES]
CASES = {
    "nominal = plant": [],
    "plant +10 % (every parameter)": ["plant.variation=listed"] + TEN,
    "plant -10 % (every parameter)": ["plant.variation=signs", f"plant.variation_signs={[-1] * len(NAMES)}"] + TEN,
}
CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")
# `dobtsmc tune docs/examples/servo-tune.toml` (12 trials, seed 0): best trial 1, rounded to 4 digits
TUNED = ["controller.gain=1768", "controller.T=0.05301", "observer.dob.L=183.9"]


def bands(sets=()) -> dict:
    """``{case: {controller: max |x1| over the window, or "diverges at t = ..." }}``."""
    out = {}
    for case, extra in CASES.items():
        sc = load_scenario(SCENARIO, list(sets) + extra)
        out[case] = {c: _band(sc, c) for c in CONTROLLERS}
    return out


def _band(sc, controller):
    try:
        return compute_metrics(simulate(sc, controller))["x1_peak"]
    except SimulationDiverged as e:  # a state left its bound (docs/engine.md, "Divergence")
        return f"diverges at t = {e.t:.3g} s"


def table(b: dict) -> str:
    """The Markdown table of :func:`bands`."""
    rows = ["| simulated plant | TSMC | ESOSMC | DOBTSMC |", "|---|---|---|---|"]
    for case, v in b.items():
        rows.append(f"| {case} | " + " | ".join(_cell(v[c]) for c in CONTROLLERS) + " |")
    return "\n".join(rows)


def _cell(v: "float | str") -> str:
    return v if isinstance(v, str) else f"{v:.3g}"


def figure(b: dict, path: str, tuned: bool = False) -> str:
    """Grouped bars of the bands (log axis), one group per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=100)
    x = np.arange(len(b))
    colors = {"tsmc": "tab:green", "esosmc": "tab:blue", "dobtsmc": "tab:red"}
    for j, c in enumerate(CONTROLLERS):
        ys = [1.0 if isinstance(v[c], str) else v[c] for v in b.values()]  # a run away: drawn at 1 rad, marked
        ax.bar(x + (j - 1) * 0.27, ys, 0.27, label=c.upper(), color=colors[c])
        for i, v in enumerate(b.values()):
            if isinstance(v[c], str):
                ax.text(x[i] + (j - 1) * 0.27, 1.1, "diverges", rotation=90, ha="center", va="bottom", fontsize=7)
    ax.set_xticks(x, list(b), fontsize=8)
    ax.set_yscale("log")
    ax.set_ylim(1e-4, 30.0)
    ax.set_ylabel("max |x1| (angle), t in [5, 10] s (rad)", fontsize=8)
    design = "tuned design (servo-tune.toml)" if tuned else "first design (servo.toml)"
    ax.set_title(f"servo arm, {design}: nominal model, plant at and 10 % off it", fontsize=9)
    ax.legend(fontsize=8, frameon=False)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figure", default=None, help="PNG to draw (default: none)")
    ap.add_argument("--tuned", action="store_true", help="the tuned design (TUNED) instead of servo.toml's")
    args = ap.parse_args()
    b = bands(TUNED if args.tuned else ())
    print(table(b))
    if args.figure:
        print(f"wrote {figure(b, args.figure, args.tuned)}")
