"""The run status table, the Kalman design's noise from a quantum, and the design defaults' formulas."""

import math
import types

import numpy as np
import pytest
from scipy import signal

from dobtsmc import load_scenario
from dobtsmc.controllers import bandwidth as bw
from dobtsmc.sensors import NOISE_FREE, REL_FLOOR, sensor_std
from dobtsmc.sim.engine import simulate
from dobtsmc.status import DIVERGED, LOST, OK, SINGULAR, counts, exit_code, tracking_bound, tracking_status, worst


# ----------------------------------------------------------------------------- status
def test_the_worst_status_wins_and_gives_the_exit_code():
    assert exit_code([]) == 0 and exit_code([OK, OK]) == 0
    assert exit_code([OK, LOST]) == 4 and exit_code([LOST, DIVERGED, OK]) == 3
    assert exit_code([DIVERGED, SINGULAR]) == 5 and worst([LOST, SINGULAR, DIVERGED]) == SINGULAR
    assert counts([OK, LOST, OK])["ok"] == 2 and counts([])["diverged"] == 0
    with pytest.raises(ValueError, match="unknown run status"):
        worst(["fine"])


def test_the_tracking_bound():
    # 10 x the largest of |e1(0)|, the reference's span, the settle band; a given bound replaces it
    assert tracking_bound(0.5, 2.0, 0.01) == 20.0 and tracking_bound(0.0, 0.0, 0.01) == pytest.approx(0.1)
    assert tracking_bound(3.0, 0.0, 0.01, given=7.0) == 7.0
    t = np.linspace(0, 1, 11)
    assert tracking_status(t, 0.1 * t, 1.0) == (OK, "")
    st, why = tracking_status(t, 30 * t, 20.0)
    assert st == LOST and "first at t = 0.7 s" in why
    assert tracking_status(t, np.full(11, np.nan), 1.0)[0] == LOST  # a NaN is beyond every bound


def test_no_healthy_monte_carlo_run_is_flagged():
    # 100 EHA plants drawn over Table 4's variances (the paper's robustness study): every one ok
    flagged = []
    for k in range(100):
        res = simulate(load_scenario("eha", ["plant.variation=random", f"plant.variation_seed={k}"]), "dobtsmc")
        if res.status != OK:
            flagged.append((k, res.status, res.status_reason))
    assert flagged == []


# ----------------------------------------------------------------------------- Kalman noise
def _plant(scale=()):
    return types.SimpleNamespace(scale=scale)


def test_a_quantum_is_noise_of_variance_q2_over_12():
    q = np.array([0.0015, 0.0, 0.0])
    sd = sensor_std(_plant(), np.zeros(3), q, np.zeros(3))
    assert sd[0] == pytest.approx(0.0015 / math.sqrt(12), rel=1e-12)
    assert sd[1] == NOISE_FREE  # neither noise nor resolution: designed as noise-free (a thousandth of its scale)
    both = sensor_std(_plant(), np.array([0.001, 0, 0]), q, np.zeros(3))
    assert both[0] == pytest.approx(math.sqrt(0.001**2 + 0.0015**2 / 12), rel=1e-12)


def test_a_tiny_declared_noise_is_floored_relative_to_the_signal():
    sd = sensor_std(_plant(), np.array([1e-15, 0.0]), None, np.array([2.0, 0.0]))
    assert sd[0] == pytest.approx(REL_FLOOR * 2.0)  # the variance is 4e-18, not 1e-30


def test_keep_auto_counts_a_quantised_sensor_as_noisy():
    # the numerical example in position only with a quantum and no noise.level: "auto" keeps the mismatched d1
    quiet = load_scenario("numerical", ['sensors.measured=["x1"]', "sim.t_end=0.5"])
    quant = load_scenario("numerical", ['sensors.measured=["x1"]', "noise.quantum=[1e-4, 0]", "sim.t_end=0.5"])
    assert quiet.spec("dobtsmc").kf_chan != quant.spec("dobtsmc").kf_chan
    assert quant.spec("dobtsmc").kf_chan == (0,)  # d1, the mismatched channel


# ----------------------------------------------------------------------------- bandwidth formulas
@pytest.mark.parametrize("n", [2, 3, 4])
def test_pole_c_puts_every_root_at_minus_omega(n):
    c = bw.pole_c(7.0, n)
    roots = np.roots([1.0] + list(reversed(c)))
    assert np.allclose(roots, -7.0, atol=1e-3 * 7.0 ** (1.0 / n) * 10)


@pytest.mark.parametrize("N", [3, 4])
def test_binomial_mu_gives_eq35s_linear_part_at_minus_omega_o(N):
    # p^N + mu_1 p^(N-1) + mu_1 mu_2 p^(N-2) + ... = (p + w)^N (eq. 35's linear part)
    mu = bw.binomial_mu(N, 5.0)
    coeffs = [1.0] + list(np.cumprod(mu))
    assert np.allclose(coeffs, np.poly(-5.0 * np.ones(N)), rtol=1e-12)
    assert bw.binomial_mu(3, 6.0) == [18.0, 6.0, 2.0]  # the paper's numbers


def test_levant_lambda_is_the_papers_for_three_states():
    assert bw.levant_lambda(3) == [6.0, 11.0, 6.0]


@pytest.mark.parametrize("n", [2, 3])
def test_settle_bandwidth_settles_the_chain_at_the_wished_time(n):
    w = bw.settle_bandwidth(0.5, n)
    sys = signal.lti([w**n], np.poly(-w * np.ones(n)))
    t = np.linspace(0, 1.0, 20001)
    _, y = sys.step(T=t)
    out = np.abs(y - 1.0) > bw.SETTLE_BAND
    last = t[np.flatnonzero(out)[-1]]
    assert last == pytest.approx(0.5, abs=1e-3)


def test_substeps_make_one_rk4_step_accurate():
    assert bw.substeps_for(1313.0, 1e-3) == 3  # 1313 x 1e-3 / 3 = 0.44 <= 0.5
    assert bw.substeps_for(0.0, 1e-3) == 1 and bw.substeps_for(100.0, 1e-3) == 1


def test_default_bandwidth_between_the_plant_and_the_sampling():
    ws = bw.sampling_limit(1e-3)
    assert ws == pytest.approx(100.0)
    assert bw.default_bandwidth(1e-3, [1313.0, 7.26, 0.0]) == pytest.approx(math.sqrt(7.26 * 100.0))
    assert bw.default_bandwidth(1e-3, [0.0, 0.0]) == pytest.approx(math.sqrt(10.0 * 100.0))  # integrators
    assert bw.default_bandwidth(1e-3, [1e6]) == ws  # never above the sampling limit


# ----------------------------------------------------------------------------- check's sampling coverage
def test_the_sampling_check_covers_every_observer_and_filter_the_controller_runs():
    from dobtsmc.analysis.check import design_rates

    num = load_scenario("numerical", ["controller.compensate_matched=true", "sim.t_end=1"])
    rates = design_rates(num.spec("dobtsmc"), 2)
    # eq. (32)'s second DOB: lambda_1 L^(1/3) with L = 5, lambda_1 = 6; max mu_j = 18
    assert rates["eq. (32) DOB lambda_1 L^(1/3)"] == pytest.approx(6 * 5 ** (1 / 3))
    assert rates["eq. (32) DOB max mu_j"] == 18.0
    eso = design_rates(num.spec("esosmc"), 2)
    assert eso["ESO sqrt(a2 b)"] == pytest.approx(math.sqrt(14 * 21)) and eso["ESO a1"] == 20.0
    pos = load_scenario("eha-position", ["sim.t_end=0.1"])
    assert design_rates(pos.spec("dobtsmc"), 3)["Kalman bandwidth"] == 16.0
    steps = load_scenario("eha-steps", ["sim.t_end=0.1"])
    assert design_rates(steps.spec("dobtsmc"), 3)["prefilter bandwidth"] == 5.0
