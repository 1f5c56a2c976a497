"""The numerical example's position-only table of docs/sensing.md ("Sensor sets and the Kalman estimator").

    python benchmarks/kalman_numerical.py

Fig. 6 noise (variance 5e-3 on both signals; only the measured ones are used), Ts = 0.01 s,
noise seeds 0-9, window [10, 20] s: x1's band width and max abs x1, median / worst, DOBTSMC;
then the noise-free max abs x1.  Not a test (about a minute).
"""

import numpy as np

from dobtsmc import load_scenario, simulate

FIG6 = ["noise.level=[5e-3, 5e-3]", "noise.kind=variance", "sim.dt=0.01"]
ROWS = (
    ("Kalman, position only (default, continuous mode)", ['sensors.measured=["x1"]']),
    ("Kalman, position only, discrete mode", ['sensors.measured=["x1"]', "sim.observer=discrete"]),
    ("Levant output observer, continuous", ["controller.feedback=output"]),
    ("Levant output observer, discrete", ["controller.feedback=output", "sim.observer=discrete"]),
    ("full-state DOBTSMC, continuous", []),
    ("full-state DOBTSMC, discrete", ["sim.observer=discrete"]),
    (
        'Kalman keeping the matched d2 instead (`keep = "matched"`)',
        ['sensors.measured=["x1"]', "observer.kalman.keep=matched"],
    ),
    ("Kalman, `observer.kalman.replace_dob = true`", ['sensors.measured=["x1"]', "observer.kalman.replace_dob=true"]),
)


def window_x1(sets: list) -> np.ndarray:
    r = simulate(load_scenario("numerical", sets), "dobtsmc")
    return r["x1"][(r["t"] >= 10.0) & (r["t"] <= 20.0)]


def main() -> None:
    print("| | band width | max abs x1 |\n|---|---|---|")
    for name, sets in ROWS:
        xs = [window_x1(FIG6 + sets + [f"noise.seed={k}"]) for k in range(10)]
        band = [float(np.ptp(x)) for x in xs]
        peak = [float(np.max(np.abs(x))) for x in xs]
        print(f"| {name} | {np.median(band):.3f} / {max(band):.3f} | {np.median(peak):.3f} / {max(peak):.3f} |")
    for keep in ("auto", "mismatched"):
        x = window_x1(['sensors.measured=["x1"]', f"observer.kalman.keep={keep}"])
        print(f"noise-free, keep = {keep}: max abs x1 = {np.max(np.abs(x)):.2g}")


if __name__ == "__main__":
    main()
