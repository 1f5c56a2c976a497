"""The EHA sensor-set table (docs/sensing.md "Sensor sets"): one row per configuration.

Each row is a name and a list of scenario overrides (``KEY=VALUE``, as ``--set`` takes them)
applied on top of :data:`BASE_SETS`: the built-in ``eha`` scenario (Sec. 4.2: Table 4's listed
variation, the paper's noise read as standard deviations, the default DOBTSMC law), or the
row's own ``base`` (e.g. ``eha-position``), in the **deployed** mode, ``sim.observer = "discrete"`` (the observer updated at the samples from the
held measurement, as the step API, the exported C and the FMU run it), window 15-30 s.
DOBTSMC is run over noise seeds 0-9 (``noise.seed``), and optionally over random +-5 % plants
(``plant.variation = "random"``, ``plant.variation_seed`` = 0 .. P-1, every plant with every
noise seed).  A cell is ``median / worst`` over those runs of max |x1| (mm), max |x2| (mm/s)
and max |u| (V) over the window; a run that diverges is counted in ``failed`` and makes the
worst cell ``diverged``.

Every row is one study (:func:`dobtsmc.analysis.study.run_study`: the project's process pool,
``workers`` processes).  A new row is one more :class:`Row`::

    Row("Kalman, position only", ("sensors.measured=['x']", "observer.estimator=kalman"))

Command line (the script ``benchmarks/sensor_table.py`` calls :func:`main`)::

    python benchmarks/sensor_table.py --workers 2                # the rows of DEFAULT_ROWS
    python benchmarks/sensor_table.py --plants 20 --workers 2    # the same over 20 random plants
    python benchmarks/sensor_table.py --rows my_rows.toml        # [[row]] name = "...", set = ["k=v", ...]
"""

from __future__ import annotations

import argparse
import os
import sys
import tempfile
import time
import tomllib
from dataclasses import dataclass

import numpy as np

from ..errors import ConfigError
from ..scenario import parse_set

__all__ = [
    "BASE",
    "BASE_SETS",
    "NOISE_SEEDS",
    "CONTROLLER",
    "CELLS",
    "X1_LIMIT",
    "Row",
    "DEFAULT_ROWS",
    "row_study",
    "row_stats",
    "measure_rows",
    "table_markdown",
    "read_rows",
    "caption",
    "main",
]

BASE = "eha"
BASE_SETS = ("sim.observer=discrete", "metrics.window=[15.0, 30.0]")
NOISE_SEEDS = tuple(range(10))
CONTROLLER = "dobtsmc"
# (metric of compute_metrics, column header, scale to the unit shown)
CELLS = (("x1_band", "x1 (mm)", 1e3), ("x2_band", "x2 (mm/s)", 1e3), ("u_band", "u (V)", 1.0))
X1_LIMIT = (
    0.3e-3  # the paper's +-0.3 mm (Fig. 8) and the sensor-set table's bound on random plants: runs above it are counted
)


@dataclass(frozen=True)
class Row:
    """One configuration of the table: its name and its overrides (on top of :data:`BASE_SETS`)."""

    name: str
    sets: tuple = ()
    base: str = BASE  # the built-in scenario (or TOML file) the overrides apply to


_OUTPUT = ("controller.feedback=output", "controller.sign=observer")
DEFAULT_ROWS = (
    Row(
        "full state (x, true xdot, P1, P2), continuous observer (the paper's Simulink block)",
        ("sim.observer=continuous",),
    ),
    Row("full state (x, true xdot, P1, P2), discrete observer (deployed)", ()),
    Row("position only: output feedback, L = 3e4 (default), observer sign", _OUTPUT),
    Row("position only: output feedback, L = 3e3, observer sign", _OUTPUT + ("observer.output.L=3e3",)),
    Row("position + P1 + P2 (the paper's sensors): Kalman estimator", ('sensors.measured=["x", "P1", "P2"]',)),
    Row("position only: Kalman estimator", ('sensors.measured=["x"]',)),
    Row(
        "position + P1 + P2: Kalman estimator, its d2 in place of the DOB's (observer.kalman.replace_dob)",
        ('sensors.measured=["x", "P1", "P2"]', "observer.kalman.replace_dob=true"),
    ),
    Row("position only: the eha-position design (gain 25000, sign lag 8, Kalman bandwidth 16)", (), "eha-position"),
    Row(
        "position + P1 + P2: the eha-position design",
        ('sensors.measured=["x", "P1", "P2"]',),
        "eha-position",
    ),
)


def row_study(row: Row, noise_seeds=NOISE_SEEDS, plant_seeds=None) -> dict:
    """The study (a dict for :func:`~dobtsmc.analysis.study.load_study`) that measures ``row``."""
    sets = dict(parse_set(s) for s in BASE_SETS + tuple(row.sets))
    grid = {"noise.seed": [int(s) for s in noise_seeds]}
    if plant_seeds is not None:
        sets["plant.variation"] = "random"
        grid = {"plant.variation_seed": [int(s) for s in plant_seeds], **grid}
    if not grid["noise.seed"] or (plant_seeds is not None and not grid["plant.variation_seed"]):
        raise ConfigError("seeds", [], "need at least one noise seed (and one plant seed with --plants)")
    return {
        "name": "sensor-table",
        "description": row.name,
        "base": row.base,
        "controllers": [CONTROLLER],
        "set": sets,
        "grid": grid,
        "metrics": {"keep": [m for m, _, _ in CELLS]},
        "plots": {"enabled": False},
    }


def row_stats(cols: dict) -> dict:
    """``{metric: (median, worst)}`` of the half-widths max(|lo|, |hi|) over the ok runs; ``n`` runs, ``failed``
    (diverged or refused) and ``above`` (failed, or x1 beyond :data:`X1_LIMIT`)."""
    ok = [i for i, s in enumerate(cols["status"]) if s == "ok"]
    out = {"n": len(cols["status"]), "failed": len(cols["status"]) - len(ok)}
    for m, _, _ in CELLS:
        hw = np.array([max(abs(cols[f"{m}_lo"][i]), abs(cols[f"{m}_hi"][i])) for i in ok], dtype=float)
        out[m] = (float(np.median(hw)), float(np.max(hw))) if hw.size else (float("nan"), float("nan"))
        if m == "x1_band":
            out["above"] = int(np.sum(hw > X1_LIMIT)) + out["failed"]
    return out


def measure_rows(
    rows, out: str, *, noise_seeds=NOISE_SEEDS, plant_seeds=None, workers=None, progress=None
) -> list[dict]:
    """Run every row's study into ``out/row<k>`` (new folders); ``[{"name", "sets", ...row_stats}, ...]``."""
    from ..analysis.study import run_study

    say = progress or (lambda msg: None)
    results = []
    for k, row in enumerate(rows):
        t0 = time.perf_counter()
        study = row_study(row, noise_seeds, plant_seeds)
        res = run_study(study, os.path.join(out, f"row{k}"), workers=workers, progress=False, report=False)
        stats = row_stats(res.table.to_pydict())
        results.append({"name": row.name, "sets": list(row.sets), **stats})
        say(f"row {k + 1}/{len(rows)}: {row.name} ({stats['n']} runs, {time.perf_counter() - t0:.1f} s)")
    return results


def table_markdown(results: list[dict]) -> str:
    """The markdown table: one line per row, ``median / worst`` per cell (``diverged`` if a run failed)."""
    head = "| sensors and estimator | " + " | ".join(h for _, h, _ in CELLS) + f" | x1 > {X1_LIMIT * 1e3:g} mm | runs |"
    lines = [head, "|---|" + "---|" * len(CELLS) + "---|---|"]
    for r in results:
        cells = []
        for m, _, scale in CELLS:
            med, worst = r[m]
            cells.append(f"{med * scale:.3g} / " + ("diverged" if r["failed"] else f"{worst * scale:.3g}"))
        runs = f"{r['n']}" + (f" ({r['failed']} failed)" if r["failed"] else "")
        lines.append(f"| {r['name']} | " + " | ".join(cells) + f" | {r['above']} | {runs} |")
    return "\n".join(lines)


def read_rows(path: str) -> tuple:
    """Rows from a TOML file: ``[[row]]`` tables with ``name`` (string) and ``set`` (list of ``KEY=VALUE``)."""
    try:
        with open(path, "rb") as fh:
            raw = tomllib.load(fh)
    except OSError as exc:
        raise ConfigError("--rows", path, f"cannot be read ({exc.strerror})") from None
    except tomllib.TOMLDecodeError as exc:
        raise ConfigError("--rows", path, f"is not valid TOML ({exc})") from None
    rows = raw.get("row")
    if not isinstance(rows, list) or not rows:
        raise ConfigError("--rows", path, "must hold [[row]] tables with name = '...' and set = ['KEY=VALUE', ...]")
    out = []
    for i, r in enumerate(rows):
        name, sets, base = r.get("name"), r.get("set", []), r.get("base", BASE)
        if not isinstance(name, str) or not name:
            raise ConfigError(f"row[{i}].name", name, "must be a non-empty string")
        if not isinstance(sets, list) or not all(isinstance(s, str) for s in sets):
            raise ConfigError(f"row[{i}].set", sets, "must be a list of 'KEY=VALUE' strings")
        if not isinstance(base, str) or not base:
            raise ConfigError(f"row[{i}].base", base, "must be a built-in scenario's name or a TOML file")
        for s in sets:
            parse_set(s)
        out.append(Row(name, tuple(sets), base))
    return tuple(out)


def caption(noise_seeds, plant_seeds) -> str:
    """What the table's numbers are, in one paragraph (the generator prints it above the table)."""
    seeds = (
        f"noise seeds {min(noise_seeds)}-{max(noise_seeds)}" if len(noise_seeds) > 1 else f"noise seed {noise_seeds[0]}"
    )
    over = seeds
    if plant_seeds is not None:
        over = f"{len(plant_seeds)} random +-5 % plants (plant.variation_seed {min(plant_seeds)}-{max(plant_seeds)}) x {seeds}"
    return (
        f"EHA, DOBTSMC (default law), {' '.join('--set ' + s for s in BASE_SETS)} unless a row says otherwise, "
        f"the paper's noise (std 0.5 mm, 3500 Pa, 3500 Pa); max |.| over 15-30 s, median / worst over {over}."
    )


def main(argv=None) -> int:
    """``python benchmarks/sensor_table.py [--plants P] [--rows FILE] [--workers N] [--out DIR]``."""
    ap = argparse.ArgumentParser(prog="sensor_table", description=__doc__.split("\n")[0])
    ap.add_argument("--workers", type=int, default=None, help="pool processes (default: the usable cores)")
    ap.add_argument("--plants", type=int, default=0, help="random +-5 %% plants, plant seeds 0 .. P-1 (default: none)")
    ap.add_argument("--seeds", type=int, default=len(NOISE_SEEDS), help="noise seeds 0 .. S-1 (default 10)")
    ap.add_argument("--rows", help="a TOML file of [[row]] name/set tables (default: the built-in rows)")
    ap.add_argument("--out", help="keep every row's sweep (results.parquet) and table.md here (a new folder)")
    args = ap.parse_args(argv)
    try:
        if args.plants < 0 or args.seeds < 1:
            raise ConfigError("--plants/--seeds", (args.plants, args.seeds), "must be >= 0 and >= 1")
        rows = read_rows(args.rows) if args.rows else DEFAULT_ROWS
        noise, plants = tuple(range(args.seeds)), (tuple(range(args.plants)) if args.plants else None)
        say = lambda msg: print(msg, file=sys.stderr, flush=True)  # noqa: E731
        if args.out:
            os.makedirs(args.out, exist_ok=True)
            results = measure_rows(
                rows, args.out, noise_seeds=noise, plant_seeds=plants, workers=args.workers, progress=say
            )
        else:
            with tempfile.TemporaryDirectory(prefix="sensor_table_") as tmp:
                results = measure_rows(
                    rows, tmp, noise_seeds=noise, plant_seeds=plants, workers=args.workers, progress=say
                )
    except ConfigError as exc:
        print(f"error: {exc}", file=sys.stderr)
        return 2
    text = caption(noise, plants) + "\n\n" + table_markdown(results)
    if args.out:
        with open(os.path.join(args.out, "table.md"), "w") as fh:
            fh.write(text + "\n")
    print(text)
    return 0
