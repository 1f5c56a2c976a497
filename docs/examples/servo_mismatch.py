"""The servo arm's x1 bands: the nominal model equal to the plant, and +-10 % on every parameter.

    python docs/examples/servo_mismatch.py [--figure docs/figures/servo_mismatch.png]

prints the table of docs/user_plant.md ("A worked example") and draws its figure.  The
controller always uses the nominal model (``plant.nominal``: the declared values); the
simulated plant is the nominal one, every parameter 10 % above it (``plant.variation =
"listed"`` with ``plant.variance.* = "10%"``) or every one 10 % below (``"signs"``, all -1).
The band is ``max |x1|`` over the metrics window [5, 10] s (rad).
"""

from __future__ import annotations

import argparse
import os

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics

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


def bands(sets=()) -> dict:
    """``{case: {controller: max |x1| over the window}}``."""
    out = {}
    for case, extra in CASES.items():
        sc = load_scenario(SCENARIO, list(sets) + extra)
        out[case] = {c: compute_metrics(simulate(sc, c))["x1_peak"] for c in CONTROLLERS}
    return out


def table(b: dict) -> str:
    """The Markdown table of :func:`bands`."""
    rows = ["| simulated plant | TSMC | ESOSMC | DOBTSMC |", "|---|---|---|---|"]
    for case, v in b.items():
        rows.append(f"| {case} | " + " | ".join(f"{v[c]:.3g}" for c in CONTROLLERS) + " |")
    return "\n".join(rows)


def figure(b: dict, path: str) -> str:
    """Grouped bars of the bands (log axis), one group per case."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt
    import numpy as np

    fig, ax = plt.subplots(figsize=(7, 3.2), dpi=100)
    x = np.arange(len(b))
    colors = {"tsmc": "tab:green", "esosmc": "tab:blue", "dobtsmc": "tab:red"}
    for j, c in enumerate(CONTROLLERS):
        ax.bar(x + (j - 1) * 0.27, [v[c] for v in b.values()], 0.27, label=c.upper(), color=colors[c])
    ax.set_xticks(x, list(b), fontsize=8)
    ax.set_yscale("log")
    ax.set_ylabel("max |x1| (angle), t in [5, 10] s (rad)", fontsize=8)
    ax.set_title("servo arm: controllers on the nominal model, plant at and 10 % off it", fontsize=9)
    ax.legend(fontsize=8, frameon=False)
    ax.grid(alpha=0.3, axis="y")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
    return path


if __name__ == "__main__":
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--figure", default=None, help="PNG to draw (default: none)")
    args = ap.parse_args()
    b = bands()
    print(table(b))
    if args.figure:
        print(f"wrote {figure(b, args.figure)}")
