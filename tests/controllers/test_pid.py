"""The PID baseline: its default design is stable with the margin its rule asks for, checked by python-control
on the sampled loop (an implementation independent of the design's continuous-time formula); it runs in
simulate, a sweep, the step API and the C export (bit for bit) on the numerical example and the held-out buck
converter; its integral does not wind up at the input limits.
"""

import where  # tests/where.py: the tests folder and the repository
import math
import os
import sys

import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario, simulate
from dobtsmc.controllers import pid
from dobtsmc.controllers.discrete import DiscreteController

BUCK = os.path.join(where.DATA, "buck.toml")
CASES = {
    "numerical": ("numerical", ['controller.run=["pid"]', "sim.t_end=2"]),
    "buck": (BUCK, ['controller.run=["pid"]', "plant.u_limit=[0, 1]"]),
}


def _sampled_loop(sc):
    """The loop gain of the kernel's discrete PID and the ZOH-sampled nominal chain (python-control)."""
    control = pytest.importorskip("control")
    from dobtsmc.scenario.specs import nominal_model

    spec = sc.spec("pid")
    kp, ki, kd, tf = spec.pid_gains
    a, b = pid.nominal_chain(nominal_model(sc.plant, spec.n, spec.channels), spec.n, sc.pn)
    Ts = sc.dt
    den = [1.0] + [-a[k] for k in reversed(range(spec.n))]
    P = control.sample_system(control.tf([b], den), Ts, method="zoh")
    fa, fb = pid.filter_coefficients(kd, tf, Ts)
    z = control.tf([1.0, 0.0], [1.0], Ts)
    C = kp + ki * Ts / (z - 1) + fb * (z - 1) / (z - fa)  # the kernel's recursions as transfer functions
    return C * P, control


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_default_design_is_stable_with_the_rules_margin(case):
    source, sets = CASES[case]
    sc = load_scenario(source, sets)
    L, control = _sampled_loop(sc)
    closed = control.feedback(L, 1)
    assert np.all(np.abs(control.poles(closed)) < 1.0)  # stable
    gm, pm, wg, wc = control.margin(L)
    want = 2 * math.pi / (10 * sc.dt)
    assert pm == pytest.approx(60.0, abs=6.0)  # the rule's 60 deg (the ZOH as half a sample: a few degrees)
    k = math.log(want / wc) / math.log(1.25)  # a tenth of the sampling rate, or lowered by factors of 1.25
    assert abs(k - round(k)) < 0.05 and 0 <= round(k) <= 6, (wc, want)


@pytest.mark.parametrize("case", sorted(CASES))
def test_pid_runs_and_settles_in_simulate(case):
    source, sets = CASES[case]
    sc = load_scenario(source, sets)
    res = simulate(sc, "pid")
    if case == "numerical":  # regulation from x1(0) = 1 with the matched d2 = sin(2t)
        assert np.max(np.abs(res["x1"][res.t > 1.0])) < 1e-3
    else:  # the soft start to 12 V, then the load step at 8 ms: back within 2 V
        assert np.all((res["u"] >= 0) & (res["u"] <= 1))
        assert abs(res["x1"][-1] - 12.0) < 2.0 and np.max(np.abs(res["x1"])) < 16.0
    assert "pid_integral" in res.names and "h_integral" not in res.names


def test_feedforward_follows_the_soft_start_closer():
    runs = {ff: simulate(load_scenario(BUCK, [*CASES["buck"][1], f"controller.feedforward={ff}"]), "pid") for ff in
            ("false", "true")}  # fmt: skip
    t = runs["true"].t
    ramp = (t > 0.001) & (t < 0.005)
    err = {ff: np.max(np.abs(r["e1"][ramp])) for ff, r in runs.items()}
    assert err["true"] < 0.5 * err["false"]


def test_the_integral_does_not_wind_up_at_the_limits():
    """A duty capped at 0.3 (7.2 V reachable of 12): from the time the duty sits at the cap the integral stops
    (conditional integration), where it would otherwise keep growing with the 4.8 V error."""
    sc = load_scenario(BUCK, [*CASES["buck"][1], "plant.u_limit=[0, 0.3]", "sim.t_end=0.008"])
    res = simulate(sc, "pid")
    at_cap = res["u"] >= 0.3
    assert at_cap[res.t > 0.0055].all()
    held = res["pid_integral"][res.t > 0.0056]
    assert np.ptp(held) == 0.0  # not integrating while at the limit


def test_hand_gains_and_bad_values():
    sc = load_scenario("numerical", ['controller.run=["pid"]', "controller.kp=2.0", "controller.ki=1.0",
                                     "controller.kd=0.5"])  # fmt: skip
    assert sc.spec("pid").pid_gains == (2.0, 1.0, 0.5, 0.5 / (10.0 * 2.0))
    for sets, key in ((["controller.kp=-1"], "controller.kp"), (["controller.pid_margin=95"], "controller.pid_margin"),
                      (['controller.ki="fast"'], "controller.ki")):  # fmt: skip
        with pytest.raises(ConfigError) as err:
            load_scenario("numerical", ['controller.run=["pid"]', *sets])
        assert err.value.key == key and "\n" not in str(err.value)


def test_a_crossover_the_pid_cannot_reach_is_one_line():
    with pytest.raises(ConfigError) as err:
        load_scenario(BUCK, ['controller.run=["pid"]', "controller.pid_crossover=3000"])  # below the resonance
    assert err.value.key == "controller.pid_crossover" and "give controller.kp" in str(err.value)


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_step_api_is_the_simulator(case):
    source, sets = CASES[case]
    sc = load_scenario(source, [*sets, "sim.observer=discrete"])
    res = simulate(sc, "pid")
    ctl = DiscreteController(sc, "pid")
    x = np.stack([res["x1"], res["x2"]], axis=1)
    ctl.reset(x[0])
    u = np.array([ctl.step(k * sc.dt, x[k]) for k in range(x.shape[0])])
    assert np.array_equal(u, res["u"])


@pytest.mark.parametrize("case", sorted(CASES))
def test_the_exported_c_replays_bit_for_bit(tmp_path, case):
    if os.path.join(where.TESTS, "export") not in sys.path:  # the export tests' helpers
        sys.path.insert(0, os.path.join(where.TESTS, "export"))
    from test_export import CC, build_and_replay

    if CC is None:
        pytest.skip("no C compiler")
    from dobtsmc.export import export_controller

    source, sets = CASES[case]
    sc = load_scenario(source, sets)
    export_controller(sc, "pid", str(tmp_path / "c"))
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"))
    assert np.array_equal(u_c, vec[:, -1]) and summary["twin_mismatch"] == 0 and np.ptp(vec[:, -1]) > 0


def test_pid_in_a_sweep(tmp_path):
    import pyarrow.parquet as pq

    from dobtsmc.analysis.study import load_study, run_study

    study = {
        "name": "pid-noise",
        "base": "numerical",
        "samples": 2,
        "seed": 3,
        "controllers": ["pid", "dobtsmc"],
        "plots": {"enabled": False},
        "set": {"sim.t_end": 1.0, "controller.run": ["pid", "dobtsmc"]},
        "random": [{"key": "noise.seed", "distribution": "uniform", "low": 0, "high": 100, "integer": True}],
    }
    res = run_study(load_study(study), str(tmp_path / "s"), workers=1, progress=False, report=False)
    tab = pq.read_table(os.path.join(res.out, "results.parquet")).to_pylist()
    assert sorted(r["controller"] for r in tab) == ["dobtsmc", "dobtsmc", "pid", "pid"]
    assert all(r["status"] == "ok" for r in tab)


def test_the_kept_rule_gives_what_the_rule_computes_for_those_inputs_only():
    a, b, Ts = [0.0, -1.5], 2.0, 1e-3  # x2' = -1.5 x2 + 2 u: a made-up chain, not a scenario's
    first = pid.design(a, b, Ts)
    assert pid.design(np.array(a), b, Ts) == first == pid._design(a, b, Ts, delay=0, crossover=0.0, margin=60.0)
    other = pid.design(a, b, Ts, margin=45.0)  # another input is computed, not the kept answer
    assert other == pid._design(a, b, Ts, delay=0, crossover=0.0, margin=45.0) and other != first
    assert pid.design(a, -b, Ts) == tuple(-g for g in first[:3]) + (first[3],)  # the sign of b turns the gains
