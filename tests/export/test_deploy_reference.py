"""The reference as an input of the deployed controller (``reference.source = "input"``), on a held-out plant.

A third-order DC motor servo (tests/data/motor3.toml, not one of the built-in examples) follows an external
trajectory whose derivatives are closed forms computed here.  The simulator reads the same numbers from a
reference table; the exported C, fed them from outside through ``P_step(s, y, ref)``, the step API
(``step(t, y, ref=...)``) and python-control (an input per reference signal) must give the simulator's ``u``
bit for bit.  Also: the C's tunable constants against ``simulate --set``, and what the C refuses.
"""

from __future__ import annotations

import os
import shutil
import subprocess

import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario, simulate
from dobtsmc.controllers.discrete import DiscreteController
from dobtsmc.controllers.params import hurwitz_ok
from dobtsmc.export import export_controller
from dobtsmc.export.cloop import run_c_in_loop

import deploy_helpers as dh

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="the C export needs gcc")

SETS = [f"sim.t_end={dh.T_END}"]


@pytest.fixture(scope="module")
def motor(tmp_path_factory):
    """The motor scenario with the trajectory as a table (at the samples), its run and its export."""
    d = tmp_path_factory.mktemp("motor")
    text = open(dh.MOTOR).read() + '\n[reference]\ntable = "ref.csv"  # relative to this file\nsource = "input"\n'
    (d / "motor3.toml").write_text(text)
    shutil.copy(os.path.join(os.path.dirname(dh.MOTOR), "motor3.py"), d / "motor3.py")
    t = dh.samples()
    ref = dh.write_table(str(d / "ref.csv"), t)
    sc = load_scenario(str(d / "motor3.toml"), SETS)
    res = simulate(sc, "dobtsmc", observer="discrete")
    export_controller(sc, "dobtsmc", str(d / "ctl"), prefix="motor")
    return {
        "dir": d,
        "sc": sc,
        "res": res,
        "t": t,
        "ref": ref,
        "y": np.column_stack([res[c] for c in ("x1", "x2", "x3")]),
    }


def test_the_simulator_reads_the_table_at_the_samples(motor):
    assert np.array_equal(motor["res"]["r"], motor["ref"][:, 0])  # a sample that is a row's time: that row, exactly


def test_the_c_fed_the_reference_from_outside_gives_the_simulators_u_bit_for_bit(motor, tmp_path):
    c = dh.Exported(str(motor["dir"] / "ctl"), "motor", str(tmp_path), nref=4)
    u = c.run(motor["y"], motor["ref"])  # y and r..r''' from outside: the C's P_init(s, y0, ref0), P_step(s, y, ref)
    assert np.array_equal(u, motor["res"]["u"])


def test_the_golden_vectors_carry_the_reference_and_make_run_replays_them(motor):
    out = motor["dir"] / "ctl"
    header = (out / "motor_vectors.csv").read_text().splitlines()[0]
    assert header == "t,theta,omega,omega_dot,r,r_d1,r_d2,r_d3,V"  # the plant's names, made identifiers
    rows = np.loadtxt(out / "motor_vectors.csv", delimiter=",", skiprows=1)
    assert np.array_equal(rows[:, 4:8], motor["ref"]) and np.array_equal(rows[:, -1], motor["res"]["u"])
    run = subprocess.run(["make", "-s", "-C", str(out), "run"], capture_output=True, text=True, check=True)
    assert '"max_abs_diff": 0,' in run.stdout and '"twin_mismatch": 0' in run.stdout


def test_the_header_names_the_signals_and_takes_ref(motor):
    h = (motor["dir"] / "ctl" / "motor.h").read_text()
    assert (
        "motor_real_t motor_step(motor_state_t *s, const motor_real_t y[motor_NY], const motor_real_t ref[motor_NREF]);"
        in h
    )
    assert "#define motor_NREF 4" in h and "#define motor_Y_theta 0" in h and "#define motor_Y_omega_dot 2" in h
    assert "y = theta [rad], omega [rad/s], omega_dot [rad/s^2]; u = V [V]" in h


def test_c_in_the_loop_with_the_reference_input_is_the_simulator(motor):
    c = run_c_in_loop(motor["sc"], "dobtsmc", str(motor["dir"] / "ctl"), prefix="motor")
    assert np.array_equal(c["u"], motor["res"]["u"]) and np.array_equal(c["x1"], motor["res"]["x1"])


def test_the_step_api_takes_the_reference(motor):
    ctl = DiscreteController(motor["sc"], "dobtsmc")
    y, ref, t = motor["y"], motor["ref"], motor["t"]
    ctl.reset(y[0], ref=ref[0])
    u = np.array([ctl.step(t[k], y[k], ref=ref[k]) for k in range(t.size)])
    assert np.array_equal(u, motor["res"]["u"])
    with pytest.raises(ConfigError, match="ref = .* must be 4 finite real numbers"):
        ctl.step(0.0, y[0], ref=ref[0][:3])
    with pytest.raises(ConfigError, match="must be 4 finite real numbers"):
        ctl.step(0.0, y[0], ref=[np.nan, 0, 0, 0])
    ctl2 = DiscreteController(load_scenario("numerical-tracking", ["sim.t_end=1"]), "dobtsmc")
    with pytest.raises(ConfigError, match="ref = .* is for reference.source = 'input'"):
        ctl2.step(0.0, [1.0, -1.0], ref=[0, 0, 0])


def test_python_control_has_an_input_per_reference_signal(motor):
    ct = pytest.importorskip("control")
    from dobtsmc.interop.control import closed_loop, controller_iosys

    sc = motor["sc"]
    csys, _ = controller_iosys(sc, "dobtsmc")
    assert csys.input_labels == ["theta", "omega", "omega_dot", "r", "r_d1", "r_d2", "r_d3"]
    assert csys.output_labels == ["V"]
    sys, x0 = closed_loop(sc, "dobtsmc")
    resp = ct.input_output_response(sys, motor["t"], motor["ref"].T, x0)
    assert list(resp.output_labels) == ["theta", "omega", "omega_dot", "V"]
    assert np.array_equal(resp.outputs[3], motor["res"]["u"])


# --------------------------------------------------------------------------- tunable constants of the C


@pytest.mark.parametrize(
    "values",
    [
        {"controller.gain": 7.5},
        {"controller.T": 0.35},
        {"observer.dob.L": 2.5},
        {"controller.c": [8.0, 14.0, 7.0], "controller.alpha": [0.3, 0.4, 0.55]},
    ],
)
def test_a_value_set_before_init_gives_simulate_set_bit_for_bit(motor, tmp_path, values):
    sc = motor["sc"].replace(list(values.items()))
    res = simulate(sc, "dobtsmc", observer="discrete")
    c = dh.Exported(str(motor["dir"] / "ctl"), "motor", str(tmp_path), nref=4)
    fields = {
        k.rsplit(".", 1)[1] if k.startswith("controller.") else k.split(".")[1] + "_L": v for k, v in values.items()
    }
    y = np.column_stack([res[n] for n in ("x1", "x2", "x3")])
    assert np.array_equal(c.run(y, motor["ref"], **fields), res["u"])


def test_p_init_params_with_the_defaults_is_p_init_bit_for_bit(motor, tmp_path):
    a = dh.Exported(str(motor["dir"] / "ctl"), "motor", str(tmp_path), nref=4)
    ua = a.run(motor["y"][:300], motor["ref"][:300])
    assert a.init_params(motor["y"][0], motor["ref"][0]) == 0
    ub = np.array([a.step(motor["y"][k], motor["ref"][k]) for k in range(300)])
    assert np.array_equal(ua, ub)


def test_a_value_changed_between_steps_acts_from_the_next_step(motor, tmp_path):
    c = dh.Exported(str(motor["dir"] / "ctl"), "motor", str(tmp_path), nref=4)
    y, ref, K = motor["y"], motor["ref"], 400
    base = c.run(y, ref)
    c.init(y[0], ref[0])
    u = []
    for k in range(len(y)):
        if k == K:
            assert c.set_params(gain=50.0) == 0
        u.append(c.step(y[k], ref[k]))
    u = np.array(u)
    assert np.array_equal(u[: K + 1], base[: K + 1])  # u_K is the output before the switching update uses it
    assert np.all(u[K + 1 : K + 50] != base[K + 1 : K + 50])


def test_the_c_refuses_what_the_scenarios_validation_refuses(motor, tmp_path):
    c = dh.Exported(str(motor["dir"] / "ctl"), "motor", str(tmp_path), nref=4)
    y, ref = motor["y"], motor["ref"]
    c.init(y[0], ref[0])
    u0 = [c.step(y[k], ref[k]) for k in range(5)]
    saved = bytes(c.state)
    cases = {"gain": -1.0, "T": 0.0, "dob_L": float("nan"), "alpha": [0.3, 1.0, 0.5], "c": [10.0, 1.0, 1.0]}
    for field, value in cases.items():
        key = {"dob_L": "observer.dob.L"}.get(field, f"controller.{field}")
        with pytest.raises(ConfigError):  # the scenario refuses it ...
            motor["sc"].replace([(key, value)])
        code = c.set_params(**{field: value})  # ... and so does the C, naming the key
        assert code > 0 and c.error(code).startswith(key), (field, code)
        assert bytes(c.state) == saved  # the state as it was
        assert c.init_params(y[0], ref[0], **{field: value}) == code and bytes(c.state) == saved
    assert c.error(0) == ""
    assert [c.step(y[k], ref[k]) for k in range(5, 8)] == [float(v) for v in motor["res"]["u"][5:8]]
    assert u0 == [float(v) for v in motor["res"]["u"][:5]]


def test_the_c_hurwitz_test_agrees_with_the_scenarios(motor, tmp_path):
    c = dh.Exported(str(motor["dir"] / "ctl"), "motor", str(tmp_path), nref=4)
    rng = np.random.default_rng(0)
    seen = set()
    for _ in range(300):
        cc = list(rng.uniform(0.05, 20.0, size=3))
        if abs(cc[1] * cc[2] - cc[0]) < 1e-6 * cc[0]:  # (p^3 + c3 p^2 + c2 p + c1: c2 c3 = c1 is the boundary)
            continue
        ok = hurwitz_ok(cc)
        seen.add(ok)
        assert (c.init_params(motor["y"][0], motor["ref"][0], c=cc) == 0) == ok, cc
    assert seen == {True, False}


# --------------------------------------------------------------------------- the scenario's side


def test_source_input_needs_an_expression_or_a_table():
    with pytest.raises(ConfigError, match="reference.source = 'input': 'input' needs"):
        load_scenario("numerical", ["reference.source=input"])
    with pytest.raises(ConfigError, match="reference.source = 'input': is for reference.r or reference.table"):
        load_scenario("eha-steps", ["reference.source=input"])
    with pytest.raises(ConfigError, match="reference.source = 'outside': must be one of 'scenario', 'input'"):
        load_scenario("numerical-tracking", ["reference.source=outside"])


def test_a_table_reference_exports_only_as_an_input(tmp_path):
    dh.write_table(str(tmp_path / "r.csv"), dh.samples(1.0, 1e-4), ("r", "r_d1", "r_d2"))
    sc = load_scenario("numerical", [f"reference.table={tmp_path / 'r.csv'}", "sim.t_end=1"])
    with pytest.raises(ConfigError, match="reference.source = 'scenario': must be 'input' to export a table"):
        export_controller(sc, "dobtsmc", str(tmp_path / "ctl"))
    assert not (tmp_path / "ctl").exists()


def test_an_expression_reference_as_an_input_exports_too(tmp_path):
    sc = load_scenario("numerical-tracking", ["sim.t_end=0.2", "reference.source=input"])
    export_controller(sc, "dobtsmc", str(tmp_path / "ctl"))
    h = (tmp_path / "ctl" / "dobtsmc.h").read_text()
    c = (tmp_path / "ctl" / "dobtsmc.c").read_text()
    assert "#define dobtsmc_NREF 3" in h and "k_reference" not in c  # r is passed in, not computed
    run = subprocess.run(["make", "-s", "-C", str(tmp_path / "ctl"), "run"], capture_output=True, text=True, check=True)
    assert '"max_abs_diff": 0,' in run.stdout
    res = simulate(sc, "dobtsmc", observer="discrete")
    rows = np.loadtxt(tmp_path / "ctl" / "dobtsmc_vectors.csv", delimiter=",", skiprows=1)
    assert np.array_equal(rows[:, 3], res["r"]) and np.array_equal(rows[:, -1], res["u"])


# --------------------------------------------------------------------------- every tunable, other structures


@pytest.mark.parametrize(
    "controller,sets,tuned",
    [
        (
            "esosmc",
            [],
            {"observer.eso.a1": 25.0, "observer.eso.a2": 9.0, "observer.eso.b": 30.0, "controller.c": [4.0, 6.0]},
        ),
        ("dobtsmc", ["controller.sign=observer"], {"observer.dob2.L": 8.0, "observer.dob.L": 2.0}),
        ("dobtsmc", ["controller.feedback=output"], {"observer.output.L": 45.0, "controller.alpha": [0.5, 0.65]}),
        ("tsmc", [], {"controller.T": 0.3, "controller.gain": 4.0}),
    ],
)
def test_a_regulation_export_takes_its_tunables_before_init_as_simulate_set(tmp_path, controller, sets, tuned):
    base = ["sim.t_end=0.3", *sets]
    sc = load_scenario("numerical", base)
    export_controller(sc, controller, str(tmp_path / "ctl"), prefix="reg")
    res = simulate(
        load_scenario("numerical", [*base, *(f"{k}={v}" for k, v in tuned.items())]), controller, observer="discrete"
    )
    assert not np.array_equal(res["u"], simulate(sc, controller, observer="discrete")["u"])  # the values matter
    c = dh.Exported(str(tmp_path / "ctl"), "reg", str(tmp_path), nref=0)
    field = {"observer.eso.": "eso_", "observer.dob2.": "dob2_", "observer.dob.": "dob_", "observer.output.": "output_"}
    fields = {}
    for key, v in tuned.items():
        name = key.removeprefix("controller.")
        for pre, short in field.items():
            name = name.replace(pre, short)
        fields[name] = v
    y = res["x1"][:, None] if "controller.feedback=output" in sets else np.column_stack([res["x1"], res["x2"]])
    assert np.array_equal(c.run(y, **fields), res["u"])


def test_the_cli_names_the_call_and_refuses_feedthrough_without_an_fmu(tmp_path, capsys):
    from dobtsmc.cli import main

    out = tmp_path / "x"
    code = main(["export", "numerical-tracking", "--out", str(out), "--fmu-feedthrough", "--set", "sim.t_end=0.01"])
    err = capsys.readouterr().err.strip().splitlines()
    assert code == 2 and len(err) == 1 and "--fmu-feedthrough" in err[0] and not out.exists()
    sets = ["--set", "sim.t_end=0.01", "--set", "reference.source=input"]
    assert main(["export", "numerical-tracking", "--out", str(out), *sets]) == 0
    said = capsys.readouterr().out.strip().splitlines()[-1]
    assert (
        said
        == "dobtsmc_step(s, y, ref) takes y = [x1, x2] measured at t_k, ref = [r, r_d1 (s-1), r_d2 (s-2)] at t_k; returns u"
    )
