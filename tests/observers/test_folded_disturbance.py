"""A folded disturbance makes the estimator's chain the output's derivatives (docs/sensing.md, "What the
estimator's states are in position only, and the baselines").

In position only the Kalman estimator folds a disturbance the sensor cannot tell apart from the chain
(the EHA's mismatched d1 of eq. 46: a constant force is an offset of x3).  Its model then reads
x2' = x3 with no d1, so the estimate of x3 that fits the measured position is x3 + d1 = x1'': the true
derivative chain of the output.  Two consequences follow from the theory, not from this code's
output, and are checked here:

- the channel DOB of DOBTSMC, fed (x2, x3) estimates that already hold d1, has nothing to estimate;
- TSMC (eqs. 3-8), which fails in the paper only because d1 enters between its states, regulates on
  the derivative chain: within the paper's +-0.3 mm on the EHA (Sec. 4.2) and at the noise-free
  numerical example's 1e-8 level (DOBTSMC's own 2.9e-9 scale; full-state TSMC: 1.9, Fig. 1).

With the pressures measured, d1 is a state again and x3 is estimated as x3: TSMC runs into the stroke
as in the paper's Fig. 8.  The 1 % tolerance on the estimates: the estimator's errors are set by the
noise (0.05-0.25 m/s^2 rms on the EHA, measured), a hundredth of d1's 72.6 m/s^2 is 0.73.
"""

import numpy as np

from dobtsmc import load_scenario, simulate

PRESSURES = 'sensors.measured=["x", "P1", "P2"]'


def _rms(a):
    return float(np.sqrt(np.mean(np.square(a))))


def _window(r, lo, hi):
    return (r["t"] >= lo) & (r["t"] <= hi)


def test_eha_position_only_estimates_the_acceleration_and_leaves_the_dob_idle():
    r = simulate(load_scenario("eha-position"), "dobtsmc")
    w = _window(r, 15.0, 30.0)
    x3, d1 = r["x3"][w], r["d1"][w]
    scale = _rms(d1)
    assert scale > 10.0  # the mismatched disturbance is large (m/s^2)
    assert _rms(r["kf_x3"][w] - (x3 + d1)) <= 1e-2 * scale
    assert _rms(r["d1_hat"][w]) <= 1e-2 * scale  # nothing left for the channel DOB


def test_eha_with_pressures_estimates_x3_and_the_dob_sees_d1():
    r = simulate(load_scenario("eha-position", [PRESSURES]), "dobtsmc")
    w = _window(r, 15.0, 30.0)
    scale = _rms(r["d1"][w])
    assert _rms(r["kf_x3"][w] - r["x3"][w]) <= 1e-2 * scale
    assert _rms(r["d1_hat"][w] - r["d1"][w]) <= 1e-2 * scale


def test_tsmc_regulates_in_position_only_and_hits_the_stroke_with_pressures():
    peak = {}
    for name, sets in (("position", []), ("pressures", [PRESSURES])):
        r = simulate(load_scenario("eha-position", sets), "tsmc")
        peak[name] = float(np.max(np.abs(r["x1"][_window(r, 15.0, 30.0)])))
    assert peak["position"] <= 0.3e-3  # the paper's +-0.3 mm band (Sec. 4.2)
    assert peak["pressures"] >= 0.1  # at the end stop (half stroke 0.15 m), as the paper's Fig. 8


def test_numerical_noise_free_position_only_folds_d1_and_tsmc_regulates():
    sc = load_scenario("numerical", ['sensors.measured=["x1"]'])
    assert sc.spec("tsmc").kf_chan == (1,)  # auto without noise keeps the matched d2: d1 is folded
    r = simulate(sc, "tsmc")
    w = _window(r, 10.0, 20.0)
    assert _rms(r["kf_x2"][w] - (r["x2"][w] + r["d1"][w])) <= 1e-2 * _rms(r["d1"][w])
    assert np.max(np.abs(r["x1"][w])) <= 1e-8
    full = simulate(load_scenario("numerical"), "tsmc")
    assert np.max(np.abs(full["x1"][_window(full, 10.0, 20.0)])) >= 1.0  # Fig. 1: TSMC does not reject d1
