"""Records of this tree against another tree's, bit for bit: a change that must not move a number.

    python benchmarks/compare_records.py /path/to/other/src [--cache DIR]

``/path/to/other/src`` is the ``src`` folder of the tree to compare with (e.g. ``git worktree add /tmp/base
<rev>`` then ``/tmp/base/src``). Both built-in scenarios x three controllers x each sign source, matched
compensation, noise and quantisation, a delay, output feedback and the plant-parameter mechanism, each in both
observer modes, plus the step API's golden vectors (the exportable cases), run in each tree; the script prints
one line per case (equal or the largest difference) and exits 1 when any differs. Not a test: the other tree
is compiled too (a few minutes of CPU), and changes that move numbers on purpose (a recorded signal defined
anew) differ by design.
"""

import argparse
import json
import os
import subprocess
import sys
import tempfile
from pathlib import Path

import numpy as np

# both built-in scenarios x three controllers x each sign source (exact, remark3, observer), matched
# compensation, noise and quantisation, a computation delay, output feedback; each in both observer modes
_N5, _E = ["sim.t_end=5"], ["sim.t_end=0.5"]
_ROOT = Path(__file__).resolve().parents[1]
_USER = ("docs/examples/pendulum.toml", "docs/examples/servo.toml", "tests/data/plant3.toml")
CASES = [
    *(("numerical", [], c) for c in ("tsmc", "esosmc", "dobtsmc")),
    *(("numerical", ["controller.sign=exact", *_N5], c) for c in ("tsmc", "esosmc", "dobtsmc")),
    *(("numerical", ["controller.sign=observer", *_N5], c) for c in ("tsmc", "esosmc", "dobtsmc")),
    ("numerical", ["controller.compensate_matched=true", *_N5], "dobtsmc"),
    ("numerical", ["noise.level=[0.001, 0.002]", *_N5], "esosmc"),
    ("numerical", ["noise.level=[0.001, 0.001]", "noise.quantum=[0.001, 0.0]", *_N5], "dobtsmc"),
    ("numerical", ["sim.delay=2", *_N5], "dobtsmc"),
    ("numerical", ["controller.feedback=output"], "dobtsmc"),
    ("numerical", ["controller.feedback=output", "controller.sign=observer", *_N5], "dobtsmc"),
    ("numerical", ["controller.feedback=output", *_N5], "esosmc"),
    *(("eha", _E, c) for c in ("tsmc", "esosmc", "dobtsmc")),
    *(("eha", ["controller.sign=observer", *_E], c) for c in ("tsmc", "esosmc", "dobtsmc")),
    ("eha", ["controller.sign=exact", *_E], "dobtsmc"),
    ("eha", ["controller.feedback=output", *_E], "dobtsmc"),
    ("eha", ["controller.feedback=output", *_E], "esosmc"),
    # the EHA on the plant-parameter mechanism: random and signed variations, a nominal change
    ("eha", ["plant.variation=random", "plant.variation_seed=7", *_E], "dobtsmc"),
    ("eha", ["plant.variation=signs", "plant.variation_signs=[1,-1,0,1,-1,0,0,1,0,0,0,0,-1]", *_E], "esosmc"),
    ("eha", ["plant.nominal.m=9.5", "plant.variation=nominal", *_E], "tsmc"),
    # tracking (the reference in the disturbances' body), the other built-in scenarios, user plants (their
    # expressions read by the stack machine) of second and third order
    *(("numerical-tracking", _N5, c) for c in ("tsmc", "esosmc", "dobtsmc")),
    *((name, _E, "dobtsmc") for name in ("eha-tracking", "eha-position", "eha-steps")),
    *((str(_ROOT / f), [*_E, "metrics.window=[0.2, 0.5]"], c) for f in _USER for c in ("tsmc", "dobtsmc")),
]
# the step API's golden vectors for the exportable cases
EXPORT = [i for i, (_, sets, _) in enumerate(CASES) if "controller.sign=exact" not in sets]
_WRITER = r"""
import json, sys
import numpy as np
from dobtsmc import load_scenario, simulate
from dobtsmc.export.cexport import golden_vectors
out, cases, export = sys.argv[1], json.loads(sys.argv[2]), set(json.loads(sys.argv[3]))
for i, (name, sets, ctrl) in enumerate(cases):
    sc = load_scenario(name, sets)
    for obs in ("continuous", "discrete"):
        res = simulate(sc, ctrl, observer=obs)
        np.save(f"{out}/{i}-{obs}.npy", res.data)
        with open(f"{out}/{i}-{obs}.json", "w") as fh:
            json.dump(list(res.names), fh)
    if i in export:
        try:
            t, y, u = golden_vectors(sc, ctrl, 3000)
            np.save(f"{out}/{i}-golden.npy", np.column_stack([t, y, u]))
        except Exception:  # an older tree may refuse some (then "missing in one tree")
            pass
"""


def _write(src: str, out: Path, cache: Path) -> None:
    env = dict(os.environ, PYTHONPATH=src, DOBTSMC_CACHE_DIR=str(cache))
    args = [str(out), json.dumps(CASES), json.dumps(EXPORT)]
    subprocess.run([sys.executable, "-c", _WRITER, *args], check=True, env=env)


def _compare(a: Path, b: Path, key: str) -> str:
    fa, fb = a / f"{key}.npy", b / f"{key}.npy"
    if not (fa.exists() and fb.exists()):
        return "missing in one tree"
    x, y = np.load(fa), np.load(fb)
    if key.endswith(("continuous", "discrete")):
        na, nb = json.loads((a / f"{key}.json").read_text()), json.loads((b / f"{key}.json").read_text())
        if na != nb:
            return f"columns differ: {sorted(set(na) ^ set(nb))}"
    if x.shape != y.shape:
        return f"shape {x.shape} vs {y.shape}"
    return "equal" if np.array_equal(x, y) else f"max |diff| {np.nanmax(np.abs(x - y)):.3g}"


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("other_src", help="the src folder of the tree to compare with")
    ap.add_argument("--cache", default=None, help="the other tree's engine cache (default: a temporary folder)")
    args = ap.parse_args(argv)
    here = str(Path(__file__).resolve().parents[1] / "src")
    with tempfile.TemporaryDirectory() as tmp:
        mine, other = Path(tmp, "this"), Path(tmp, "other")
        mine.mkdir(), other.mkdir()
        _write(here, mine, Path(os.environ.get("DOBTSMC_CACHE_DIR", Path(tmp, "cache-this"))))
        _write(args.other_src, other, Path(args.cache or Path(tmp, "cache-other")))
        differ = 0
        for i, (name, sets, ctrl) in enumerate(CASES):
            keys = [f"{i}-continuous", f"{i}-discrete"] + ([f"{i}-golden"] if i in EXPORT else [])
            for key in keys:
                verdict = _compare(mine, other, key)
                differ += verdict != "equal"
                print(f"{Path(name).name:18s} {ctrl:8s} {key.split('-')[1]:10s} {' '.join(sets):60s} {verdict}")
    print(f"{differ} of the records differ")
    return 1 if differ else 0


if __name__ == "__main__":
    sys.exit(main())
