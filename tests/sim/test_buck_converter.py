"""A held-out plant as it is in the field: a synchronous buck converter (tests/data/buck.toml) whose input is the
duty cycle d in [0, 1], with a slew limit, a soft-start profile, a load step and a line drop written with u
and the plant's parameters.

What is held: every recorded u within [u_min, u_max]; no sample-to-sample change beyond u_rate_limit Ts; the
exported C returns the duty itself (its golden vectors in [0, 1]) and replays them bit for bit; the line drop
``-4.8*u/(L*C)`` is recorded on the true state (a hand formula of the recorded u and the true L, C).
"""

import where  # tests/where.py: the tests folder and the repository
import os
import sys

import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics
from dobtsmc.controllers.discrete import DiscreteController

BUCK = os.path.join(where.DATA, "buck.toml")
DUTY = ["plant.u_limit=[0, 1]"]
RATE = 40.0  # duty per second: 8e-4 per 20 us sample, so the 5 ms soft start (0 to 0.5) is slew-limited


@pytest.fixture(scope="module")
def duty_runs():
    sc = load_scenario(BUCK, DUTY)
    return sc, {c: simulate(sc, c) for c in ("tsmc", "esosmc", "dobtsmc")}


def test_every_recorded_duty_is_in_0_1_for_every_controller(duty_runs):
    sc, runs = duty_runs
    assert sc.spec("dobtsmc").u_limit == (0.0, 1.0)
    for c, res in runs.items():
        u = res["u"]
        assert np.all((u >= 0.0) & (u <= 1.0)), c
        held = (res.t > 0.006) & (res.t < 0.008)  # after the soft start, before the load step
        assert np.isclose(np.median(u[held]), 0.5, atol=0.05), c  # 12 V of 24 V: the duty itself
        m = compute_metrics(res)
        assert m["u_at_limit_s"] >= 0 and [s["kind"] for s in m["segments"]] == ["ramp", "hold"]


def test_the_dobtsmc_design_recovers_from_the_load_step(duty_runs):
    _, runs = duty_runs
    res = runs["dobtsmc"]
    late = res.t > 0.015
    assert np.max(np.abs(res["x1"][late] - 12.0)) < 0.5  # back near 12 V after the 1.5 A step at 8 ms


def test_the_slew_limit_holds_sample_to_sample():
    sc = load_scenario(BUCK, [*DUTY, f"plant.u_rate_limit={RATE}", "sim.t_end=0.01"])
    res = simulate(sc, "dobtsmc")
    du = np.abs(np.diff(res["u"]))
    step = RATE * sc.dt
    assert np.all(du <= step * (1 + 1e-12))
    m = compute_metrics(res)
    assert m["u_at_rate_limit_s"] > 0.0  # it binds in the soft start


def test_without_limits_the_input_is_untouched_and_a_limit_only_clamps():
    free = simulate(load_scenario(BUCK, ["sim.t_end=0.004"]), "dobtsmc")
    assert "u_at_limit_s" not in compute_metrics(free)
    wide = simulate(load_scenario(BUCK, ["sim.t_end=0.004", "plant.u_limit=[-100, 100]"]), "dobtsmc")
    assert np.array_equal(free.data, wide.data)  # a range never reached changes no bit


@pytest.mark.parametrize(
    "value,words",
    [("[1, 0]", "u_min < u_max"), ("[0, 1, 2]", "2"), ("-1", "number >= 0"), ('"x"', "number >= 0")],
)
def test_a_bad_input_range_is_one_line(value, words):
    with pytest.raises(ConfigError) as err:
        load_scenario(BUCK, [f"plant.u_limit={value}"])
    assert err.value.key == "plant.u_limit" and words in str(err.value) and "\n" not in str(err.value)
    with pytest.raises(ConfigError, match="plant.u_rate_limit"):
        load_scenario(BUCK, ["plant.u_rate_limit=-2"])


def test_the_step_api_returns_the_duty_as_the_simulator_does():
    sc = load_scenario(BUCK, [*DUTY, f"plant.u_rate_limit={RATE}", "sim.t_end=0.01", "sim.observer=discrete"])
    res = simulate(sc, "dobtsmc")
    ctl = DiscreteController(sc, "dobtsmc")
    x = np.stack([res["x1"], res["x2"]], axis=1)
    ctl.reset(x[0])
    u = np.array([ctl.step(k * sc.dt, x[k]) for k in range(x.shape[0])])
    assert np.array_equal(u, res["u"]) and u.min() >= 0.0 and u.max() <= 1.0


@pytest.mark.parametrize("controller", ["dobtsmc", "tsmc"])
def test_the_exported_c_returns_the_duty_and_replays_bit_for_bit(tmp_path, controller):
    if os.path.join(where.TESTS, "export") not in sys.path:  # the export tests' helpers
        sys.path.insert(0, os.path.join(where.TESTS, "export"))
    from test_export import CC, build_and_replay

    if CC is None:
        pytest.skip("no C compiler")
    from dobtsmc.export import export_controller

    sc = load_scenario(BUCK, [*DUTY, f"plant.u_rate_limit={RATE}"])
    export_controller(sc, controller, str(tmp_path / "c"))
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"))
    u = vec[:, -1]
    assert u.min() >= 0.0 and u.max() <= 1.0 and np.ptp(u) > 0.2  # the duty itself, not d - 0.5
    assert np.all(np.abs(np.diff(u)) <= RATE * sc.dt * (1 + 1e-12))
    assert np.array_equal(u_c, u) and summary["twin_mismatch"] == 0


def test_a_line_drop_of_u_and_the_parameters_is_recorded_on_the_true_state():
    """``-4.8*u/(L*C)``: a 20 % drop of the 24 V supply as it enters x2' (the duty times dVin over L C), with a true
    C 10 % above the nominal: the record is the formula on the recorded (held) u and the true L, C."""
    sets = [*DUTY, 'disturbance.d2="-4.8*u/(L*C)"', "disturbance.d2_on=0.006", "plant.params.C=1.1e-4"]
    sc = load_scenario(BUCK, [*sets, "sim.t_end=0.01"])
    p = dict(zip(sc.plant.param_names, sc.p))
    pn = dict(zip(sc.plant.param_names, sc.pn))
    res = simulate(sc, "dobtsmc")
    x1, x2, u, t = res["x1"], res["x2"], res["u"], res.t

    def fg(q):
        return -x1 / (q["L"] * q["C"]) - x2 / (q["R"] * q["C"]), (q["Vin"] + q["dVin"]) / (q["L"] * q["C"])

    (f, g), (fn, gn) = fg(p), fg(pn)
    drop = np.where(t >= 0.006, -4.8 * u / (p["L"] * p["C"]), 0.0)
    want = drop + (f - fn) + (g - gn) * u  # the lumped d2 of eq. (33) on the true state
    scale = np.max(np.abs(g * u)) + np.max(np.abs(f))
    assert np.max(np.abs(drop)) > 1e8  # the drop acts
    assert np.max(np.abs(res["d2"] - want)) <= 1e-9 * scale


def test_the_offsets_the_clamp_reads_are_adjacent():
    """``actuation.clamp_input`` and ``pid_memory`` read blocks after their first offset: the layout keeps them so."""
    from dobtsmc.controllers.layout import Layout

    for layout in (Layout(2, 2, (0,)), Layout(3, 1, (0, 1), lag=3, prefilter=True)):
        c = layout.constants()
        assert c["P_USTEP"] == c["P_ULIM"] + 3 and c["S_USTART"] == c["S_ULAST"] + 1
        assert (c["W_ULO"], c["W_UHI"]) == (c["W_UON"] + 1, c["W_UON"] + 2)
