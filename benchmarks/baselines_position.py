"""The three controllers measured in position only: the table of docs/sensing.md ("What the estimator's
states are in position only, and the baselines").

    python benchmarks/baselines_position.py

EHA: the built-in ``eha-position`` scenario (discrete observer, the paper's noise), position only and
position + P1 + P2, noise seeds 0-9, max abs over 15-30 s, median / worst, with the rms over the
window of what the estimator's x3 estimates (``kf_x3 - x3`` and ``kf_x3 - (x3 + d1)``, d1 the
mismatched disturbance of eq. (46)).  Numerical example: full state against position only, without
noise and with the Fig. 6 noise (variance 5e-3, Ts = 0.01 s; seeds 0-9), max abs x1 over [10, 20] s.
Not a test (about 40 s warm; the first run compiles the position-only kernels).
"""

import numpy as np

from dobtsmc import load_scenario, simulate

CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")
EHA_SETS = {"position only": '["x"]', "position + P1 + P2": '["x", "P1", "P2"]'}
FIG6 = ["noise.level=[5e-3, 5e-3]", "noise.kind=variance", "sim.dt=0.01"]
NUM_SETS = {
    "full state": [],
    "position only": ['sensors.measured=["x1"]'],
    "position only, keep = matched": ['sensors.measured=["x1"]', "observer.kalman.keep=matched"],
}


def _window(r, lo: float, hi: float) -> np.ndarray:
    return (r["t"] >= lo) & (r["t"] <= hi)


def _rms(a: np.ndarray) -> float:
    return float(np.sqrt(np.mean(a**2)))


def eha_row(sensors: str, controller: str) -> str:
    x1, u, est = [], [], None
    for seed in range(10):
        r = simulate(load_scenario("eha-position", [f"sensors.measured={sensors}", f"noise.seed={seed}"]), controller)
        w = _window(r, 15.0, 30.0)
        x1.append(np.max(np.abs(r["x1"][w])) * 1e3)
        u.append(np.max(np.abs(r["u"][w])))
        if seed == 0:
            k, x3, d1 = r["kf_x3"][w], r["x3"][w], r["d1"][w]
            est = (_rms(k - x3), _rms(k - x3 - d1), _rms(d1))
    return (
        f"| {controller} | {np.median(x1):.3g} / {max(x1):.3g} | {np.median(u):.3g} / {max(u):.3g} "
        f"| {est[0]:.3g} | {est[1]:.3g} | {est[2]:.3g} |"
    )


def numerical_row(controller: str, name: str, sets: list) -> str:
    def peak(extra: list) -> float:
        r = simulate(load_scenario("numerical", sets + extra), controller)
        return float(np.max(np.abs(r["x1"][_window(r, 10.0, 20.0)])))

    noisy = [peak(FIG6 + [f"noise.seed={k}"]) for k in range(10)]
    return f"| {controller} | {name} | {peak([]):.2g} | {np.median(noisy):.3g} / {max(noisy):.3g} |"


def main() -> None:
    for label, sensors in EHA_SETS.items():
        print(f"\nEHA, {label} (eha-position, discrete, seeds 0-9, 15-30 s)\n")
        print("| controller | max abs x1 mm | max abs u V | rms kf_x3 - x3 | rms kf_x3 - (x3 + d1) | rms d1 |")
        print("|---|---|---|---|---|---|")
        for c in CONTROLLERS:
            print(eha_row(sensors, c), flush=True)
    print("\nNumerical example, max abs x1 over [10, 20] s\n")
    print("| controller | sensors | no noise | Fig. 6 noise, median / worst |\n|---|---|---|---|")
    for c in CONTROLLERS:
        for name, sets in NUM_SETS.items():
            print(numerical_row(c, name, sets), flush=True)


if __name__ == "__main__":
    main()
