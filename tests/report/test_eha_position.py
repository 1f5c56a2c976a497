"""The built-in ``eha-position`` design: the EHA measured in position only, or with the paper's
position + pressures, Kalman estimator, judged as deployed (``sim.observer = "discrete"``).

The bounds are the design's requirements, quoted: "EHA, discrete mode, noise as the paper states,
seeds 0-9, 15-30 s, worst seed: position only DOBTSMC x1 <= 0.15 mm, x2 <= 2.7 mm/s, u <= 0.3 V;
position + pressures x1 <= 0.16 mm, x2 <= 3.0 mm/s, u <= 0.3 V", and "the same on 20 random +-5 %
plants (plant.variation = "random"): no run above 0.3 mm".  The design's margins at seeds 0-9 are
thin (worst x1 0.148 mm against 0.15 in position only; docs/sensing.md), but they hold against the
last bits a sliding loop amplifies: with the initial position moved by 0-15 ulps the worst seed stays
at 0.139-0.148 mm (position only) and 0.140-0.158 mm (with pressures).  Over seeds 0-29 the worst
seed is 0.19 mm for this design and for every other one swept, which the docs say beside the table.
"""

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics

WINDOW = "metrics.window=[15.0, 30.0]"
POSITION = []
PRESSURES = ['sensors.measured=["x", "P1", "P2"]']
# sensors -> (x1 m, x2 m/s, u V): the worst-seed bounds
BOUNDS = {"position only": (0.15e-3, 2.7e-3, 0.3), "position + P1 + P2": (0.16e-3, 3.0e-3, 0.3)}
SETS = {"position only": POSITION, "position + P1 + P2": PRESSURES}


def _half_widths(sets):
    m = compute_metrics(simulate(load_scenario("eha-position", [WINDOW, *sets]), "dobtsmc"))
    return tuple(max(abs(m[k][0]), abs(m[k][1])) for k in ("x1_band", "x2_band", "u_band"))


def test_the_design_is_the_eha_measured_in_position_only_and_deployed():
    sc = load_scenario("eha-position")
    spec = sc.spec("dobtsmc")
    assert sc.data["sim"]["observer"] == "discrete" and sc.data["sensors"]["measured"] == ["x"]
    assert spec.kf_meas == (0,)  # the estimator measures x1 (the position) alone
    assert (spec.gain, spec.sign, spec.sign_lag) == (25000.0, "remark3", 8)
    base = load_scenario("eha")  # everything else is the eha scenario's
    assert sc.data["noise"] == base.data["noise"] and sc.data["plant"] == base.data["plant"]


@pytest.mark.parametrize("sensors", sorted(BOUNDS))
def test_worst_noise_seed_within_the_required_bounds(sensors):
    runs = np.array([_half_widths([*SETS[sensors], f"noise.seed={k}"]) for k in range(10)])
    worst = runs.max(axis=0)
    assert np.all(worst <= np.array(BOUNDS[sensors])), (sensors, worst)


@pytest.mark.slow
@pytest.mark.parametrize("sensors", sorted(BOUNDS))
def test_no_run_above_03_mm_on_20_random_plants_at_every_noise_seed(sensors):
    # 20 random +-5 % Table-4 plants x noise seeds 0-9 (200 runs; about 20 s on one core)
    worst = 0.0
    for p in range(20):
        for k in range(10):
            sets = [*SETS[sensors], "plant.variation=random", f"plant.variation_seed={p}", f"noise.seed={k}"]
            worst = max(worst, _half_widths(sets)[0])
    assert worst <= 0.3e-3, (sensors, worst)
