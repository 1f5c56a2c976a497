"""Run by tests/sim/test_cpu_independence.py in a subprocess: print, as JSON, hashes of what a run computes.

    python tests/cpu_probe.py records [CASE ...]  # one short DOBTSMC run of every case (or those named): the
                                                  # record, the kernel parameters
    python tests/cpu_probe.py designs    # the Kalman designs of tests/data/kalman_reference.json, prefilters,
                                         # and the linear algebra of dobtsmc.linalg (no engine is compiled)

Beside them, ``witness``: hashes of computations that do depend on the BLAS kernel (a dot product and
a matrix product through numpy), on numpy's SIMD dispatch (its tanh, arctan, exp) and on libm (Python's
math.exp, math.sin), so the test can see that the environment it set changed the machine's numerics.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
import sys

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
# the built-in scenarios, shortened (eha-steps: its first step is at 1 s), and two sensor sets
CASES = {
    "numerical": ("numerical", ["sim.t_end=0.2"]),
    "numerical-tracking": ("numerical-tracking", ["sim.t_end=0.2"]),
    "eha": ("eha", ["sim.t_end=0.3"]),
    "eha-position": ("eha-position", ["sim.t_end=0.3"]),
    "eha-steps": ("eha-steps", ["sim.t_end=1.2"]),
    "eha-tracking": ("eha-tracking", ["sim.t_end=0.3"]),
    "eha-position, x + P1 + P2": ("eha-position", ["sim.t_end=0.3", 'sensors.measured=["x", "P1", "P2"]']),
    "numerical, x1": ("numerical", ["sim.t_end=0.2", 'sensors.measured=["x1"]']),
}


def _h(*arrays) -> str:
    sha = hashlib.sha256()
    for a in arrays:
        sha.update(np.ascontiguousarray(a, dtype=np.float64).tobytes())
    return sha.hexdigest()[:16]


def witness() -> dict:
    rng = np.random.default_rng(5)
    x, A = rng.standard_normal(100_000), rng.standard_normal((64, 64))
    y = rng.uniform(-20.0, 20.0, 20_000)
    return {
        "blas": _h(x @ x, A @ A, np.linalg.norm(x)),
        "numpy_simd": _h(np.tanh(y), np.arctan(y), np.exp(y)),
        "libm": _h([math.exp(v) for v in y], [math.sin(v) for v in y]),
    }


def records(names=()) -> dict:
    """The hashes of the cases ``names`` (default every case)."""
    from dobtsmc import load_scenario, simulate

    out = {}
    for name in names or CASES:
        source, sets = CASES[name]
        sc = load_scenario(source, sets)
        res = simulate(sc, "dobtsmc")
        out[name] = {"record": _h(res.data), "params": _h(sc.spec("dobtsmc").params())}
    return out


def designs() -> dict:
    from dobtsmc import linalg as la
    from dobtsmc.controllers import prefilter
    from dobtsmc.observers import kalman

    with open(os.path.join(HERE, "data", "kalman_reference.json"), encoding="utf-8") as fh:
        cases = json.load(fh)
    out = {}
    for name, case in cases.items():
        i = case["inputs"]
        kd = kalman.design(
            i["n"], i["a"], i["b"], i["Ts"], i["measured"], i["R"], {int(k): v for k, v in i["q"].items()}
        )
        out[f"kalman {name}"] = _h(kd.Ad, kd.Bd, kd.Qd, kd.P, kd.M)
    for n, w, Ts in ((2, 4.0, 1e-4), (3, 5.0, 1e-3), (3, 300.0, 1e-3), (5, 50.0, 1e-2)):
        out[f"prefilter {n} {w} {Ts}"] = _h(*prefilter.design(n, w, Ts))
    rng = np.random.default_rng(11)
    A, B, Gq = rng.standard_normal((6, 6)), rng.standard_normal((6, 2)), rng.standard_normal((6, 6))
    out["linalg"] = _h(
        la.expm(A * 3.0),
        la.noise_integral(A, Gq @ Gq.T, 0.7),
        la.dare(0.4 * A, B, Gq @ Gq.T, np.eye(2)),
        la.solve(A, B),
        la.null_space(B.T, 1e-9),
    )
    return out


def main() -> None:
    mode, names = sys.argv[1], sys.argv[2:]  # records: the cases to run, by name (default every one)
    body = records(names) if mode == "records" else designs()
    print(json.dumps({"witness": witness(), mode: body}))


if __name__ == "__main__":
    main()
