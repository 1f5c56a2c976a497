"""Regenerate the validation numbers of docs/design.md ("eha-sensors").

    python docs/examples/eha_sensors_table.py [--write]

The EHA measured in position only (``sensors.measured = ["x"]``, the Kalman estimator of
docs/sensing.md), judged as deployed (``sim.observer = "discrete"``), DOBTSMC only: the
untuned default (eha.toml's values) and the tuned design ``docs/examples/eha-sensors-tuned.toml``
(``dobtsmc tune eha-sensors``'s best.toml), each on

* the listed plant (``plant.variation = "listed"``, eha.toml's) under noise seeds 0-9, and
* 20 random +-5 % Table-4 plants (``plant.variation = "random"``, ``plant.variation_seed = k``,
  ``noise.seed = k``, k = 0..19),

the sensor-set table's numbers: max |x1| (mm), max |x2| (mm/s) and max |u| (V) over the window
[15, 30] s of each run, median / worst over the runs.  Neither set is the tuning's training
set (its study seed 19 draws other plants and noise seeds).  A second table is the floor the
estimator sets: the error of its position estimate, e = kf_x1 - x1, on the listed plant under
noise seeds 0-9 at three bandwidths (``observer.kalman.bandwidth``), for both designs; a
third, the probes behind the recipe's ranges (:data:`PROBES`, one change each).  Prints the Markdown block that
docs/design.md holds between ``<!-- eha-sensors: begin -->`` and ``<!-- eha-sensors: end -->``;
``--write`` replaces that block.  tests/report/test_eha_sensors.py (slow) checks the block is what
this script prints, so the numbers in the docs are the numbers the code gives.
"""

from __future__ import annotations

import argparse
import os
import re

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
TUNED = os.path.join(HERE, "eha-sensors-tuned.toml")
DESIGN = os.path.join(HERE, "..", "design.md")
BEGIN, END = "<!-- eha-sensors: begin -->", "<!-- eha-sensors: end -->"
# the untuned position-only default: eha.toml's DOBTSMC, judged as deployed, measured in position only
DEFAULT = [("controller.run", ["dobtsmc"]), ("sim.observer", "discrete"), ("sensors.measured", ["x"])]
WINDOW = (15.0, 30.0)
BANDWIDTHS = (14.0, 18.0, 22.0)
SETS = {
    "listed plant, noise seeds 0-9": [[("noise.seed", k)] for k in range(10)],
    "20 random +-5 % plants (variation_seed = noise.seed = k, k = 0-19)": [
        [("plant.variation", "random"), ("plant.variation_seed", k), ("noise.seed", k)] for k in range(20)
    ],
}


def peaks(source, sets) -> tuple:
    """``(max|x1| m, max|x2| m/s, max|u| V)`` of DOBTSMC over :data:`WINDOW` for one run."""
    from dobtsmc import load_scenario, simulate

    sc = load_scenario(source, sets)
    res = simulate(sc, "dobtsmc")
    w = (res.t >= WINDOW[0]) & (res.t <= WINDOW[1])
    col = {name: res.data[:, 1 + res.names.index(name)] for name in ("x1", "x2", "u")}
    return tuple(float(np.abs(col[name][w]).max()) for name in ("x1", "x2", "u"))


def floor(source, sets) -> tuple:
    """``(max|x1|, max|e|, std e)`` (m) and the correlation of ``x1`` with ``-e`` over :data:`WINDOW`, with
    ``e = kf_x1 - x1`` the estimator's position error."""
    from dobtsmc import load_scenario, simulate

    res = simulate(load_scenario(source, sets), "dobtsmc")
    w = (res.t >= WINDOW[0]) & (res.t <= WINDOW[1])
    x1 = res.data[w, 1 + res.names.index("x1")]
    e = res.data[w, 1 + res.names.index("kf_x1")] - x1
    return float(np.abs(x1).max()), float(np.abs(e).max()), float(np.std(e)), float(np.corrcoef(x1, -e)[0, 1])


def floor_rows() -> list:
    """Markdown rows of the estimator's floor table."""
    rows = [
        "| design | bandwidth (rad/s) | x1 mm (median / worst) | \\|e\\| mm (median / worst) | std e mm | corr(x1, -e) |",
        "|---|---|---|---|---|---|",
    ]
    for name, (source, base) in _designs().items():
        for bw in BANDWIDTHS:
            sets = base + [("observer.kalman.bandwidth", bw)]
            a = np.array([floor(source, sets + [("noise.seed", k)]) for k in range(10)]) * [1e3, 1e3, 1e3, 1.0]
            med, worst = np.median(a, axis=0), a.max(axis=0)
            rows.append(
                f"| {name} | {bw:g} | {med[0]:.3f} / {worst[0]:.3f} | {med[1]:.3f} / {worst[1]:.3f} "
                f"| {med[2]:.3f} | {med[3]:.2f} |"
            )
    return rows


ROBUST = os.path.join(HERE, "eha-tuned.toml")
LAMBDA = [30.0, 65.0, 7.5, 5.5]  # eha.toml's observer.dob.lambda
PROBES = {  # one change each, noise seeds 0-9 on the listed plant (docs/design.md: why the recipe's ranges)
    "default, c1 = 150": ("eha", DEFAULT + [("controller.dobtsmc.c", [150.0, 500.0, 270.0])]),
    "default, c2 = 1000": ("eha", DEFAULT + [("controller.dobtsmc.c", [315.6, 1000.0, 270.0])]),
    "default, T = 3": ("eha", DEFAULT + [("controller.dobtsmc.T", 3.0)]),
    "default, T = 0.3": ("eha", DEFAULT + [("controller.dobtsmc.T", 0.3)]),
    "default, L = 250": ("eha", DEFAULT + [("observer.dob.L", 250.0)]),
    "default, L = 1000": ("eha", DEFAULT + [("observer.dob.L", 1000.0)]),
    "eha-robust's tuned law (eha-tuned.toml), position only": (ROBUST, DEFAULT),
    "tuned, lambda x 0.12": (TUNED, [("observer.dob.lambda", [0.12 * x for x in LAMBDA])]),
    "tuned, lambda x 0.06": (TUNED, [("observer.dob.lambda", [0.06 * x for x in LAMBDA])]),
}


def probe_rows() -> list:
    """Markdown rows of the probes (:data:`PROBES`)."""
    rows = ["| probe (seeds 0-9) | x1 mm (median / worst) | x2 mm/s | u V |", "|---|---|---|---|"]
    for name, (source, sets) in PROBES.items():
        a = np.array([peaks(source, sets + [("noise.seed", k)]) for k in range(10)])
        med, worst = np.median(a, axis=0), a.max(axis=0)
        rows.append(
            f"| {name} | {1e3 * med[0]:.3f} / {1e3 * worst[0]:.3f} | {1e3 * med[1]:.2f} / {1e3 * worst[1]:.2f} "
            f"| {med[2]:.3f} / {worst[2]:.3f} |"
        )
    return rows


def _designs() -> dict:
    return {"untuned default": ("eha", DEFAULT), "tuned (eha-sensors-tuned.toml)": (TUNED, [])}


def table() -> dict:
    """``{(design, set): array (runs, 3)}`` of :func:`peaks`."""
    out = {}
    for name, (source, base) in _designs().items():
        for label, runs in SETS.items():
            out[name, label] = np.array([peaks(source, base + extra) for extra in runs])
    return out


def block() -> str:
    """The Markdown block of docs/design.md."""
    rows = [
        "| design | runs | x1 mm (median / worst) | x2 mm/s | u V |",
        "|---|---|---|---|---|",
    ]
    for (name, label), a in table().items():
        med, worst = np.median(a, axis=0), a.max(axis=0)
        cells = [f"{1e3 * med[0]:.3f} / {1e3 * worst[0]:.3f}", f"{1e3 * med[1]:.2f} / {1e3 * worst[1]:.2f}"]
        cells.append(f"{med[2]:.3f} / {worst[2]:.3f}")
        rows.append(f"| {name} | {label} | " + " | ".join(cells) + " |")
    return "\n".join([BEGIN, *rows, "", *floor_rows(), "", *probe_rows(), END])


def documented() -> str:
    """The block docs/design.md holds now."""
    text = open(DESIGN, encoding="utf-8").read()
    m = re.search(re.escape(BEGIN) + ".*?" + re.escape(END), text, re.S)
    return m.group(0) if m else ""


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--write", action="store_true", help="replace the block in docs/design.md")
    args = ap.parse_args()
    text = block()
    print(text)
    if args.write:
        doc = open(DESIGN, encoding="utf-8").read()
        if BEGIN not in doc:
            raise SystemExit(f"docs/design.md has no {BEGIN} ... {END} block")
        doc = re.sub(re.escape(BEGIN) + ".*?" + re.escape(END), lambda _m: text, doc, flags=re.S)
        with open(DESIGN, "w", encoding="utf-8") as fh:
            fh.write(doc)


if __name__ == "__main__":
    main()
