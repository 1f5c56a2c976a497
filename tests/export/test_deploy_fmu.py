"""The FMU of a controller a real system drives, on a held-out plant (tests/data/motor3.toml, a third-order DC
motor servo): the plant's signal names and units in modelDescription.xml (checked by FMPy's validation), the
reference as inputs ``r, r_d1, ...`` fed from outside, the design constants as parameters (a tunable ``gain``
set before initialisation gives ``simulate --set controller.gain=...`` bit for bit; set between steps it acts
from the next step; a value the scenario refuses is refused), the fixed ones read-only, and the feedthrough
timing option.
"""

from __future__ import annotations

import os
import shutil
import tomllib
import xml.etree.ElementTree as ET
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi1 import FMICallException  # noqa: E402
from fmpy.validation import validate_fmu  # noqa: E402

from dobtsmc import load_scenario, simulate  # noqa: E402
from dobtsmc.export import export_controller  # noqa: E402

import deploy_helpers as dh  # noqa: E402

pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="building an FMU needs gcc")

SETS = [f"sim.t_end={dh.T_END}"]
NAMES = ["theta", "omega", "omega_dot"]
REF = ["r", "r_d1", "r_d2", "r_d3"]


@pytest.fixture(scope="module")
def motor(tmp_path_factory):
    """The motor with the trajectory as a reference table and ``reference.source = "input"``: its scenario file,
    its run, and its FMU in both timings."""
    d = tmp_path_factory.mktemp("motor-fmu")
    text = open(dh.MOTOR).read() + '\n[reference]\ntable = "ref.csv"\nsource = "input"\n'
    (d / "motor3.toml").write_text(text)
    shutil.copy(os.path.join(os.path.dirname(dh.MOTOR), "motor3.py"), d / "motor3.py")
    ref = dh.write_table(str(d / "ref.csv"), dh.samples())
    sc = load_scenario(str(d / "motor3.toml"), SETS)
    res = simulate(sc, "dobtsmc", observer="discrete")
    export_controller(sc, "dobtsmc", str(d / "ctl"), prefix="motor", fmu=True)
    export_controller(sc, "dobtsmc", str(d / "ft"), prefix="motor", fmu=True, feedthrough=True)
    y = np.column_stack([res[c] for c in ("x1", "x2", "x3")])
    return {"dir": d, "file": str(d / "motor3.toml"), "sc": sc, "res": res, "ref": ref, "y": y}


def _fmu(motor, tmp_path, which: str = "ctl") -> dh.Fmu:
    return dh.Fmu(str(motor["dir"] / which / "motor.fmu"), str(tmp_path / which), feedthrough=which == "ft")


def _xml(motor, which: str = "ctl") -> ET.Element:
    with zipfile.ZipFile(motor["dir"] / which / "motor.fmu") as zf:
        return ET.fromstring(zf.read("modelDescription.xml"))


def test_fmpy_validation_finds_no_problem(motor):
    assert validate_fmu(str(motor["dir"] / "ctl" / "motor.fmu")) == []
    assert validate_fmu(str(motor["dir"] / "ft" / "motor.fmu")) == []


def test_the_fmu_has_the_plants_names_and_units(motor):
    root = _xml(motor)
    assert root.get("variableNamingConvention") == "structured"
    var = {v.get("name"): v for v in root.iter("ScalarVariable")}
    inputs = [n for n, v in var.items() if v.get("causality") == "input"]
    assert inputs == NAMES + REF and [n for n, v in var.items() if v.get("causality") == "output"] == ["V"]
    unit = {n: v.find("Real").get("unit") for n, v in var.items()}
    assert [unit[n] for n in NAMES + ["V"]] == ["rad", "rad/s", "rad/s^2", "V"]  # plant.state_units, input_unit
    assert [unit[n] for n in REF] == ["rad", "rad/s", "rad/s^2", "rad/s^3"]  # x1's unit per second to the order
    # every unit used is defined, in SI base units as FMI 2.0 spells them (the volt: kg m^2 s^-3 A^-1)
    defs = {u.get("name"): u.find("BaseUnit").attrib for u in root.iter("Unit")}
    assert {u for u in unit.values() if u} <= set(defs)
    assert defs["V"] == {"kg": "1", "m": "2", "s": "-3", "A": "-1"}
    assert defs["rad/s^2"] == {"rad": "1", "s": "-2"} and defs["s"] == {"s": "1"}


def test_the_design_constants_are_parameters_named_by_their_keys(motor):
    var = {v.get("name"): v for v in _xml(motor).iter("ScalarVariable")}
    params = {n: v for n, v in var.items() if v.get("causality") == "parameter"}
    with open(dh.MOTOR, "rb") as fh:
        toml = tomllib.load(fh)  # the values as the scenario file writes them
    ctl = toml["controller"]
    expected = {f"controller.c[{i}]": x for i, x in enumerate(ctl["c"])}  # 0-based, as the keys elsewhere
    expected |= {f"controller.alpha[{i}]": x for i, x in enumerate(ctl["alpha"])}
    expected |= {
        "controller.T": ctl["T"],
        "controller.gain": ctl["gain"],
        "observer.dob.L": toml["observer"]["dob"]["L"],
    }
    assert {n: float(v.find("Real").get("start")) for n, v in params.items()} == expected
    assert {v.get("variability") for v in params.values()} == {"tunable"}


def test_the_fmu_fed_the_reference_from_outside_gives_the_simulators_u(motor, tmp_path):
    f = _fmu(motor, tmp_path)
    try:
        u = f.run(motor["y"], motor["ref"])  # u_k read after doStep(t_k)
    finally:
        f.close()
    assert np.array_equal(u, motor["res"]["u"])


def test_a_gain_set_before_initialisation_gives_simulate_set_bit_for_bit(motor, tmp_path):
    tuned = simulate(load_scenario(motor["file"], [*SETS, "controller.gain=7.5"]), "dobtsmc", observer="discrete")
    assert not np.array_equal(tuned["u"], motor["res"]["u"])  # the gain matters
    y = np.column_stack([tuned[c] for c in ("x1", "x2", "x3")])
    f = _fmu(motor, tmp_path)
    try:
        u = f.run(y, motor["ref"], **{"controller.gain": 7.5})
    finally:
        f.close()
    assert np.array_equal(u, tuned["u"])


def test_a_gain_set_between_steps_acts_from_the_next_step_as_in_the_c(motor, tmp_path):
    y, ref, K = motor["y"], motor["ref"], 400
    c = dh.Exported(str(motor["dir"] / "ctl"), "motor", str(tmp_path), nref=4)
    c.init(y[0], ref[0])
    uc = []
    for k in range(len(y)):
        if k == K:
            assert c.set_params(gain=50.0) == 0
        uc.append(c.step(y[k], ref[k]))
    f = _fmu(motor, tmp_path)
    try:
        f.start(y[0], ref[0])
        uf = []
        for k in range(len(y)):
            if k == K:
                f.set(**{"controller.gain": 50.0})
            uf.append(f.step(y[k], ref[k]))
    finally:
        f.close()
    assert np.array_equal(uf, uc)
    assert np.array_equal(uf[: K + 1], motor["res"]["u"][: K + 1]) and uf[K + 1] != motor["res"]["u"][K + 1]


@pytest.mark.parametrize(
    "name,value", [("controller.gain", 0.0), ("controller.c[1]", 0.5), ("controller.alpha[0]", 1.0)]
)
def test_the_fmu_refuses_a_value_the_scenario_refuses(motor, tmp_path, name, value):
    # controller.c = [6, 0.5, 6]: p^3 + 6 p^2 + 0.5 p + 6 is not Hurwitz (0.5 * 6 < 6)
    y, ref = motor["y"], motor["ref"]
    f = _fmu(motor, tmp_path)
    try:
        f.start(y[0], ref[0])
        u = [f.step(y[k], ref[k]) for k in range(3)]
        with pytest.raises(FMICallException):
            f.set(**{name: value})
        assert f.slave.getReal([f.vr[name]])[0] != value  # the parameter kept its value
        u += [f.step(y[k], ref[k]) for k in range(3, 6)]
    finally:
        f.close()
    assert np.array_equal(u, motor["res"]["u"][:6])  # and the controller runs on as before
    g = _fmu(motor, tmp_path / "init")
    try:
        with pytest.raises(FMICallException):  # set before initialisation: refused when it is left
            g.start(y[0], ref[0], **{name: value})
    finally:
        g.slave.freeInstance()


def test_a_prefilter_bandwidth_is_a_fixed_parameter_with_its_reason(tmp_path):
    sc = load_scenario("eha-steps", ["sim.t_end=0.2"])
    export_controller(sc, "dobtsmc", str(tmp_path / "ctl"), fmu=True)
    fmu = str(tmp_path / "ctl" / "dobtsmc.fmu")
    assert validate_fmu(fmu) == []
    with zipfile.ZipFile(fmu) as zf:
        var = {v.get("name"): v for v in ET.fromstring(zf.read("modelDescription.xml")).iter("ScalarVariable")}
    bw = var["reference.bandwidth"]
    assert (bw.get("causality"), bw.get("variability")) == ("calculatedParameter", "fixed")
    assert "matrix exponential" in bw.get("description")
    f = dh.Fmu(fmu, str(tmp_path / "x"))
    try:
        f.start([0.0] * 4, [0.0])
        assert f.slave.getReal([f.vr["reference.bandwidth"]])[0] == sc.spec("dobtsmc").ref_bandwidth
        with pytest.raises(FMICallException):
            f.slave.setReal([f.vr["reference.bandwidth"]], [1.0])
    finally:
        f.close()


def test_the_timing_is_the_first_line_of_the_description_and_feedthrough_is_declared(motor):
    default, ft = _xml(motor, "ctl"), _xml(motor, "ft")
    assert default.get("description").startswith("u read after fmi2DoStep(t_k, Ts) is u_k = motor_step(y_k)")
    assert ft.get("description").startswith("u at a communication point t_k is motor_step(y_k)")
    deps = [x.find("ModelStructure/Outputs/Unknown").get("dependencies") for x in (default, ft)]
    assert deps[0] == "" and sorted(int(i) for i in deps[1].split()) == [1, 2, 3, 6, 7, 8, 9]  # y, r..r_d3


def test_with_feedthrough_u_at_a_point_is_computed_from_y_at_that_point(motor, tmp_path):
    f = _fmu(motor, tmp_path, "ft")
    try:
        u = f.run(motor["y"], motor["ref"])  # u_k read at t_k after setting y_k, before doStep(t_k)
    finally:
        f.close()
    assert np.array_equal(u, motor["res"]["u"])  # no one-sample shift
    g = _fmu(motor, tmp_path / "twice", "ft")
    y, ref = motor["y"], motor["ref"]
    try:
        g.start(y[0], ref[0])
        twice = []
        for k in range(200):  # read twice, and after setting an input anew: the state steps once per doStep
            g.slave.setReal(g.inputs, [float(v) for v in (*y[k], *ref[k])])
            a = g.slave.getReal([g.u])[0]
            g.slave.setReal(g.inputs, [float(v) for v in (*y[k], *ref[k])])
            twice.append((a, g.slave.getReal([g.u])[0]))
            g.slave.doStep(currentCommunicationPoint=k * g.ts, communicationStepSize=g.ts)
    finally:
        g.close()
    assert np.array_equal(np.array(twice), np.column_stack([motor["res"]["u"][:200]] * 2))


def test_the_timing_line_opens_the_fmu_section_of_the_docs():
    from dobtsmc.export.fmu_xml import timing_line

    text = open(os.path.join(dh.ROOT, "docs", "deploy.md")).read()
    section = text.split("## 5. The FMU in a co-simulation\n", 1)[1].lstrip("\n")
    first = section.splitlines()[0]
    assert first == f"{timing_line('P', False)}. With `--fmu-feedthrough`: {timing_line('P', True)}. " + (
        "The same line opens the FMU's `description`."
    )
