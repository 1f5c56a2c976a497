"""Write tests/data/kalman_reference.json: the Kalman designs of the built-in sensor sets in 50 digits.

    python benchmarks/kalman_reference.py        # needs mpmath (pip install mpmath)

For each case the inputs of ``observers.kalman.design`` (from the scenario, as ``sensors.kalman``
builds them, or given) and, computed with mpmath at 50 significant digits from those inputs taken
as exact: the zero-order hold ``Ad, Bd`` (``mpmath.expm`` of the block matrix), Van Loan's ``Qd``
(``F22^T F12`` of the exponential of ``[[-A, G Qc G^T], [0, A^T]] Ts``), the stationary prediction
covariance ``P`` (the Riccati recursion's doubling, iterated until no entry changes by 1e-40
relative to ``sqrt(P_ii P_jj)``), ``S = C P C^T + R`` and the gain ``M = P C^T S^-1``.  Each number
is stored as a decimal string of 20 digits.  tests/observers/test_kalman_design.py compares the double
precision design with it (and scipy's and python-control's with both).  Independent of dobtsmc's
own numerics: only ``chain_model`` (the matrices of eq. 33 with the disturbance states, exact
zeros and ones and the linearised row) is taken from the package.
"""

from __future__ import annotations

import json
import os

import numpy as np

HERE = os.path.dirname(os.path.abspath(__file__))
OUT = os.path.join(HERE, "..", "tests", "data", "kalman_reference.json")
# scenario cases (the design sensors.kalman makes for them) and two given designs of tests/observers/test_kalman_design.py
SCENARIOS = {
    "eha-position": ("eha-position", []),
    "eha-position, x + P1 + P2": ("eha-position", ['sensors.measured=["x", "P1", "P2"]']),
    "numerical, x1, noise-free": ("numerical", ['sensors.measured=["x1"]']),
}
GIVEN = {
    "numerical, x1, q2 = 10": dict(n=2, a=[-1.0, -1.0], b=1.0, Ts=0.01, measured=[0], R=[[5e-3]], q={1: 10.0}),
    "numerical, x1 + x2, q = 1, 5": dict(
        n=2, a=[-1.0, -1.0], b=1.0, Ts=0.01, measured=[0, 1], R=[[1e-3, 0.0], [0.0, 4e-3]], q={0: 1.0, 1: 5.0}
    ),
}


def scenario_inputs(source: str, sets: list) -> dict:
    """The arguments ``sensors.kalman`` passes to ``kalman.design`` for a scenario."""
    import dobtsmc.sensors as sensors
    from dobtsmc import load_scenario

    seen = {}
    real = sensors.design

    def spy(n, a, b, Ts, measured, R, q):
        seen.update(n=n, a=[float(x) for x in a], b=float(b), Ts=float(Ts), measured=list(measured))
        seen.update(R=np.asarray(R, dtype=float).tolist(), q={int(k): float(v) for k, v in q.items()})
        return real(n, a, b, Ts, measured, R, q)

    sensors.design = spy
    try:
        load_scenario(source, sets).spec("dobtsmc")
    finally:
        sensors.design = real
    return seen


def mp_design(case: dict, digits: int = 50) -> dict:
    """The design of ``case`` in ``digits`` significant digits (mpmath), as decimal strings."""
    import mpmath
    from mpmath import mp

    from dobtsmc.observers.kalman import chain_model

    mp.dps = digits
    chans = sorted(case["q"])
    A, B, G, _ = chain_model(case["n"], case["a"], case["b"], chans)
    size, Ts = A.shape[0], mp.mpf(case["Ts"])
    Qc = np.diag([case["q"][i] for i in chans])
    C = np.zeros((len(case["measured"]), size))
    for row, i in enumerate(case["measured"]):
        C[row, i] = 1.0
    mat = lambda x: mp.matrix(np.asarray(x, dtype=float).tolist())  # noqa: E731
    zoh = np.zeros((size + 1, size + 1))
    zoh[:size, :size], zoh[:size, size:] = A, B
    E = mpmath.expm(mat(zoh) * Ts)
    Ad, Bd = E[:size, :size], E[:size, size:]
    van = np.zeros((2 * size, 2 * size))
    van[:size, :size], van[:size, size:], van[size:, size:] = -A, G @ Qc @ G.T, A.T  # exact: 0/1 times a diagonal
    F = mpmath.expm(mat(van) * Ts)
    Qd = Ad * F[:size, size:]
    Qd = (Qd + Qd.T) / 2
    Cm, R = mat(C), mat(case["R"])
    Ak, Gk, Hk, eye = Ad.T, Cm.T * mp.inverse(R) * Cm, Qd, mp.eye(size)
    for _ in range(200):
        Wi = mp.inverse(eye + Gk * Hk)
        Hn = Hk + Ak.T * Hk * Wi * Ak
        Gk, Ak = Gk + Ak * Wi * Gk * Ak.T, Ak * Wi * Ak
        change = max(
            abs(Hn[i, j] - Hk[i, j]) / mp.sqrt(abs(Hn[i, i] * Hn[j, j])) for i in range(size) for j in range(size)
        )
        Hk = Hn
        if change < mp.mpf(10) ** (10 - digits):
            break
    else:
        raise RuntimeError("the 50-digit doubling did not converge")
    P = (Hk + Hk.T) / 2
    S = Cm * P * Cm.T + R
    M = P * Cm.T * mp.inverse(S)
    text = lambda m: [[mpmath.nstr(m[i, j], 20) for j in range(m.cols)] for i in range(m.rows)]  # noqa: E731
    return {"Ad": text(Ad), "Bd": text(Bd), "Qd": text(Qd), "P": text(P), "S": text(S), "M": text(M)}


def main() -> None:
    cases = {name: scenario_inputs(*src) | {"scenario": list(src)} for name, src in SCENARIOS.items()}
    cases.update(GIVEN)
    out = {}
    for name, case in cases.items():
        out[name] = {"inputs": case, "reference": mp_design(case)}
        print(name, "done")
    with open(OUT, "w", encoding="utf-8") as fh:
        json.dump(out, fh, indent=1)
        fh.write("\n")
    print("wrote", os.path.relpath(OUT))


if __name__ == "__main__":
    main()
