"""Tracking a reference in error coordinates: e_1 = x_1 - r, e_i = x_i - r^(i-1).

The errors obey the chain of eq. (33) with the same d_i (e_i' = e_(i+1) + d_i,
e_n' = f + g u + d_n - r^(n)), so for a plant whose f, g and d do not depend on the state
(the numerical example) the error trajectory under tracking *is* the regulation trajectory
started from x0 - (r(0), r'(0)), up to the reference's highest derivative being held over a
sample.  That, zero-reference bit-identity and the issue's bounds are the checks here.
"""

from __future__ import annotations

import math
import subprocess
import sys

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics
from dobtsmc.controllers.discrete import DiscreteController
from dobtsmc.errors import ConfigError
from dobtsmc.export.cexport import golden_vectors

CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")
SINE = 'reference.r="0.5*sin(t)"'

# regulation and r = "0": same columns bit for bit, for each controller, sign source, output feedback, both
# observer modes, and the EHA (n = 3)
ZERO_CASES = [
    *(("numerical", ["sim.t_end=3"], c) for c in CONTROLLERS),
    *(("numerical", ["sim.t_end=3", "controller.sign=observer"], c) for c in CONTROLLERS),
    ("numerical", ["sim.t_end=3", "controller.sign=exact"], "dobtsmc"),
    ("numerical", ["sim.t_end=3", "controller.compensate_matched=true"], "dobtsmc"),
    ("numerical", ["sim.t_end=3", "controller.feedback=output"], "dobtsmc"),
    ("numerical", ["sim.t_end=3", "controller.feedback=output", "controller.sign=observer"], "esosmc"),
    ("eha", ["sim.t_end=0.2"], "dobtsmc"),
    ("eha", ["sim.t_end=0.2", "controller.sign=observer"], "esosmc"),
]


@pytest.mark.parametrize("name,sets,controller", ZERO_CASES)
@pytest.mark.parametrize("observer", ["continuous", "discrete"])
def test_a_zero_reference_gives_the_regulation_record_bit_for_bit(name, sets, controller, observer):
    base = simulate(load_scenario(name, sets), controller, observer=observer)
    zero = simulate(load_scenario(name, [*sets, 'reference.r="0"']), controller, observer=observer)
    assert "r" not in base.names and "e1" not in base.names
    assert set(zero.names) == set(base.names) | {"r", "e1"}
    for col in base.names:
        assert np.array_equal(zero[col], base[col]), col
    assert np.array_equal(zero["r"], np.zeros_like(zero["r"]))
    assert np.array_equal(zero["e1"], zero["x1"])


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_error_follows_the_regulation_trajectory_from_the_shifted_start(controller):
    # numerical example: f, g, d depend on t only, so e(t) under r = 0.5 sin t equals x(t) of regulation
    # from x0 - (r(0), r'(0)) = (1, -1.5).  What differs is r'' held over each sample (zero-order hold):
    # a matched input of at most Ts max|r'''| = 1e-4 * 0.5 = 5e-5, which moves e1 by far less (measured
    # 4.5e-7 for each controller).  1e-5 bounds that with margin; a sign error in e or a missing r'' in
    # u_eq moves e1 by O(0.1).
    tr = simulate(load_scenario("numerical", [SINE, "sim.t_end=10"]), controller)
    rg = simulate(load_scenario("numerical", ["plant.x0=[1.0, -1.5]", "sim.t_end=10"]), controller)
    assert np.abs(tr["e1"] - rg["x1"]).max() < 1e-5
    assert np.abs(tr["x2"] - 0.5 * np.cos(tr.t) - rg["x2"]).max() < 1e-4  # e2 = x2 - r' likewise
    assert np.array_equal(tr["e1"], tr["x1"] - tr["r"])
    assert np.allclose(tr["r"], 0.5 * np.sin(tr.t), rtol=0, atol=1e-15)


def _bands(sets, observer="continuous") -> dict:
    sc = load_scenario("numerical", sets)
    return {c: compute_metrics(simulate(sc, c, observer=observer)) for c in CONTROLLERS}


def _width(band) -> float:
    return max(abs(band[0]), abs(band[1]))


@pytest.mark.slow
def test_numerical_tracking_meets_the_issue_bounds():
    # DOBTSMC |e1| <= 1e-8 over [10, 20] s following 0.5 sin t (regulation: 2.9e-9, measured
    # here 3.0e-9), and the controllers' e1 bands in the order of their x1 bands in regulation
    track, reg = _bands([SINE]), _bands([])
    assert track["dobtsmc"]["window_s"] == [10.0, 20.0]
    assert _width(track["dobtsmc"]["e1_band"]) <= 1e-8
    order = sorted(CONTROLLERS, key=lambda c: _width(reg[c]["x1_band"]))
    assert sorted(CONTROLLERS, key=lambda c: _width(track[c]["e1_band"])) == order == ["dobtsmc", "esosmc", "tsmc"]
    for c in CONTROLLERS:
        e1 = track[c]["e1_band"]
        assert track[c]["e1_rms"] <= _width(e1)
        assert math.isfinite(track[c]["e1_rms"])


def test_eha_tracks_a_smooth_profile_in_error_coordinates():
    # n = 3: r and three derivatives enter; +-20 mm at 0.5 Hz from x1(0) = 50 mm, the deployed (discrete)
    # loop with the scenario's noise (seed 0): the issue's 0.3 mm over [10, 15] s, within the 10 V limit
    sets = ['reference.r="0.02*sin(pi*t)"', "sim.t_end=15", 'sim.observer="discrete"']
    res = simulate(load_scenario("eha", sets), "dobtsmc")
    t = res.t
    late = t >= 10.0
    assert np.abs(res["e1"][late]).max() <= 3e-4
    assert np.abs(res["u"]).max() <= 10.0
    assert np.abs(res["r"] - 0.02 * np.sin(np.pi * t)).max() < 1e-15
    assert res.units["r"] == "m" and res.units["e1"] == "m"


@pytest.mark.parametrize(
    "text,why",
    [("abs(sin(t))", "reference.steps"), ("sign(t)", "reference.steps"), ("x1 + t", "reference.r"), ("1/", "")],
)
def test_a_reference_the_package_cannot_differentiate_is_one_line(text, why):
    with pytest.raises(ConfigError) as err:
        load_scenario("numerical", [("reference.r", text)])
    assert err.value.key == "reference.r"
    assert why in str(err.value)


def test_a_reference_not_finite_at_the_start_is_refused():
    with pytest.raises(ConfigError, match="finite at t = 0"):
        load_scenario("numerical", [("reference.r", "log(t)")])


def test_an_unknown_reference_key_is_refused():
    with pytest.raises(ConfigError, match="reference.rr"):
        load_scenario("numerical", [("reference.rr", "t")])


def test_the_cli_says_one_line_and_exits_2():
    out = subprocess.run(
        [sys.executable, "-m", "dobtsmc.cli", "simulate", "numerical", "--set", 'reference.r="floor(t)"'],
        capture_output=True,
        text=True,
    )
    assert out.returncode == 2
    assert "reference.r" in out.stderr and "Traceback" not in out.stderr
    assert len(out.stderr.strip().splitlines()) == 1


# ----------------------------------------------------------------------------- steps through the prefilter
STEPS = ["reference.steps=[[0.5, 0.4], [3.0, -0.2]]", "reference.bandwidth=4.0", "sim.t_end=6"]


def _step_response(tau, w, N):
    # w^N / (s + w)^N to a unit step at tau = 0: 1 - exp(-w tau) sum_{k<N} (w tau)^k / k!
    tau = np.maximum(tau, 0.0)
    return 1.0 - np.exp(-w * tau) * sum((w * tau) ** k / math.factorial(k) for k in range(N))


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_prefilter_in_the_kernel_is_its_transfer_function_at_the_samples(controller):
    # numerical example, n = 2: the order-3 prefilter run inside the controller (exact ZOH of a command
    # held over each sample) gives r at t_k = the continuous step response at t_k, to rounding (1e-12)
    res = simulate(load_scenario("numerical", STEPS), controller)
    t = res.t
    expected = 0.4 * _step_response(t - 0.5, 4.0, 3) - 0.6 * _step_response(t - 3.0, 4.0, 3)
    assert np.abs(res["r"] - expected).max() < 1e-12
    assert np.array_equal(res["e1"], res["x1"] - res["r"])


def test_a_steps_reference_is_followed_and_its_steps_are_measured():
    # steps after the numerical example's transients (regulation settles by 1.8 s, d1 switches on at 5 s):
    # DOBTSMC keeps regulation's 1e-8 over [10, 20] s (r'' of the order-3 prefilter is continuous)
    sets = ["reference.steps=[[12.0, 0.4], [15.0, -0.2]]", "reference.bandwidth=4.0"]
    res = simulate(load_scenario("numerical", sets), "dobtsmc")
    m = compute_metrics(res)
    assert _width(m["e1_band"]) <= 1e-8
    steps = m["steps"]
    assert [s["t"] for s in steps] == [12.0, 15.0] and [s["value"] for s in steps] == [0.4, -0.2]
    for s in steps:
        assert 0.0 <= s["overshoot"] < 1e-8  # the prefilter has no overshoot; e1 stays below 1e-8
        assert s["settle_time_s"] == 0.0  # e1 in the 0.01 band from the start
    # x1 - command needs the prefilter's rise: 1 - e^-x (1 + x + x^2/2) <= 0.01 / |step| (0.4: 2.5 %, 0.6:
    # 1.67 %) at x = w t = 7.22 and 7.75, i.e. 1.805 s and 1.94 s at 4 rad/s (x1 follows r to 1e-8)
    assert [round(s["settle_command_s"], 2) for s in steps] == [1.81, 1.94]


@pytest.mark.parametrize(
    "sets,key",
    [
        (["reference.steps=[[2.0, 0.1], [1.0, 0.0]]", "reference.bandwidth=4.0"], "reference.steps"),
        (["reference.steps=[[1.0, 0.1]]", "reference.bandwidth=0"], "reference.bandwidth"),
        (["reference.steps=[[1.0, 0.1]]", "reference.bandwidth=-3"], "reference.bandwidth"),
        (["reference.steps=[[1.0, 0.1]]", "reference.bandwidth=40000"], "reference.bandwidth"),  # pi/1e-4 = 31416
        (["reference.steps=[[1.0, 0.1]]"], "reference.bandwidth"),
        (['reference.r="t"', "reference.steps=[[1.0, 0.1]]", "reference.bandwidth=4.0"], "reference"),
        (['reference.r="t"', "reference.bandwidth=0"], "reference.bandwidth"),
    ],
)
def test_bad_step_references_are_one_line(sets, key):
    with pytest.raises(ConfigError) as err:
        load_scenario("numerical", sets)
    assert err.value.key == key


@pytest.mark.parametrize(
    "sets,key",
    [
        (['reference.r="0.2*sin(t)"'], "reference.r"),
        (["reference.steps=[[1.0, 0.1], [2.0, -0.16]]", "reference.bandwidth=4.0"], "reference.steps"),
    ],
)
def test_a_reference_leaving_the_eha_stroke_is_refused(sets, key):
    with pytest.raises(ConfigError, match=r"stroke \+-0.15") as err:
        load_scenario("eha", sets)
    assert err.value.key == key
    load_scenario("eha", [sets[0].replace("0.2", "0.1").replace("-0.16", "-0.15"), *sets[1:]])  # inside: fine


# ----------------------------------------------------------------------------- the built-in tracking scenarios
def test_numerical_tracking_is_the_numerical_example_with_a_reference():
    sc, base = load_scenario("numerical-tracking"), load_scenario("numerical")
    assert sc.data["reference"] == {"r": "0.5*sin(t)"}
    for section in ("plant", "disturbance", "controller", "observer", "sim", "noise", "metrics"):
        assert sc.data[section] == base.data[section], section
    assert load_scenario("numerical", [SINE]).reference == sc.reference


def test_eha_tracking_meets_the_issue_bound_as_deployed_for_ten_noise_seeds():
    # discrete observer, noise seeds 0-9, 15-30 s: DOBTSMC |e1| <= 0.3 mm (median and worst) and
    # |u| within the 10 V limit.  Measured: median 0.127 mm, worst 0.192 mm, |u| <= 8.07 V.
    peaks, u = [], []
    for seed in range(10):
        sc = load_scenario("eha-tracking", [f"noise.seed={seed}"])
        assert sc.data["sim"]["observer"] == "discrete"
        m = compute_metrics(simulate(sc, "dobtsmc"))
        assert m["window_s"] == [15.0, 30.0]
        peaks.append(_width(m["e1_band"]))
        u.append(m["u_peak"])
    assert np.median(peaks) <= 3e-4 and max(peaks) <= 3e-4
    assert max(u) <= float(sc.data["plant"]["u_limit"])


@pytest.mark.parametrize(
    "name,sets",
    [
        ("numerical-tracking", []),
        ("numerical", ["reference.steps=[[0.1, 0.4], [0.2, -0.2]]", "reference.bandwidth=40.0"]),
        ("eha-tracking", []),
        ("eha-steps", ["reference.steps=[[0.1, 0.05]]"]),
    ],
)
@pytest.mark.parametrize("controller", CONTROLLERS)
def test_the_step_api_tracks_as_the_simulator_bit_for_bit(name, sets, controller):
    # golden_vectors raises unless DiscreteController.step (the expression computed from t, the steps'
    # command through the kernel's prefilter) gives the simulator's u bit for bit
    t, y, u = golden_vectors(load_scenario(name, sets), controller, 3000)
    assert t.size == 3000 and np.all(np.isfinite(u))


def test_the_step_api_takes_a_command_only_with_a_steps_reference():
    steps = ["reference.steps=[[0.1, 0.4]]", "reference.bandwidth=40.0", "sim.t_end=0.3"]
    sc = load_scenario("numerical", steps)
    a, b = DiscreteController(sc, "dobtsmc"), DiscreteController(sc, "dobtsmc")
    y = np.array([1.0, -1.0])
    a.reset(y), b.reset(y)
    for k in range(3000):  # the scenario's steps, or the same command given as r: the same u
        t = k * sc.dt
        assert a.step(t, y) == b.step(t, y, r=0.4 if t >= 0.1 else 0.0)
    for name in ("numerical", "numerical-tracking"):
        with pytest.raises(ValueError, match="prefiltered reference"):
            DiscreteController(load_scenario(name), "dobtsmc").step(0.0, y, r=0.1)


def test_eha_steps_reports_each_step():
    m = compute_metrics(simulate(load_scenario("eha-steps"), "dobtsmc"))
    steps = m["steps"]
    assert [s["value"] for s in steps] == [0.05, -0.05, 0.0, 0.05]
    for s in steps:  # the prefilter has no overshoot; x1 follows r to about 0.1 mm
        assert 0.0 <= s["overshoot"] < 1e-3
        assert math.isfinite(s["settle_command_s"]) and math.isfinite(s["settle_time_s"])
    assert m["u_peak"] <= 10.0


@pytest.mark.parametrize(
    "name,sets",
    [
        ("numerical-tracking", ["sim.t_end=1.2", 'sim.observer="discrete"']),
        ("numerical", ["reference.steps=[[0.3, 0.4]]", "reference.bandwidth=20.0", "sim.t_end=1.2"]),
    ],
)
def test_the_python_control_loop_tracks_as_the_simulator(name, sets):
    ct = pytest.importorskip("control")
    from dobtsmc.interop.control import closed_loop

    sc = load_scenario(name, [*sets, 'sim.observer="discrete"'])
    sys, x0 = closed_loop(sc, "dobtsmc")
    T = np.arange(sc.nsteps + 1) * sc.dt
    U = np.where(T >= 0.3, 0.4, 0.0) if sc.spec("dobtsmc").prefilter else 0
    resp = ct.input_output_response(sys, T, U, x0)
    out = {name: resp.outputs[i] for i, name in enumerate(resp.output_labels)}
    ref = simulate(sc, "dobtsmc")
    assert np.abs(out["x1"] - ref["x1"]).max() <= 1e-9  # tests/interop/test_control.py's tolerance
    assert np.abs(out["u"] - ref["u"]).max() <= 1e-9
    assert np.ptp(ref["r"]) > 0.3  # a moving reference (0.5 sin t, or the step to 0.4) is what is compared


def test_check_counts_the_held_reference_derivative_in_the_matched_term():
    # u_eq holds r'' over a sample, so the matched channel also sees r''(t) - r''(t_k): at most
    # Ts sup|r'''| with derivative sup|r'''| = 0.5 for r = 0.5 sin t (finite differences: within 2 %)
    from dobtsmc.analysis.check import check_design

    items = {i.name: i for i in check_design("numerical-tracking", ["sim.t_end=8"]).items}
    held = items["assumption1"].measured["bounds"]["r_held"]
    assert abs(held["rho"] - 0.5) < 0.01 and abs(held["phi"] - 0.5e-4) < 1e-6
    gain = items["switching_gain"].measured
    plain = {i.name: i for i in check_design("numerical", ["sim.t_end=8"]).items}["switching_gain"].measured
    assert gain["required"] == pytest.approx(plain["required"] + held["rho"] + gain["T"] * held["phi"], rel=1e-12)
    assert "held r^(2)" in items["switching_gain"].summary


def test_simulate_writes_the_tracking_figure_and_metrics(tmp_path):
    import json

    out = tmp_path / "run"
    done = subprocess.run(
        [sys.executable, "-m", "dobtsmc.cli", "simulate", "numerical-tracking", "--set", "sim.t_end=2", "--out", out],
        capture_output=True,
        text=True,
    )
    assert done.returncode == 0, done.stderr
    assert (out / "tracking.png").stat().st_size > 10_000
    m = json.loads((out / "metrics.json").read_text())
    for c in CONTROLLERS:
        assert len(m[c]["e1_band"]) == 2 and m[c]["e1_rms"] >= 0.0
