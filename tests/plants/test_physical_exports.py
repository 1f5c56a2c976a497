"""Every export of a physical plant file takes the measured physical signals and replays the simulator bit for bit.

The exported C (gcc, strict C99) and the FMU (FMPy) replay the golden vectors of the step API, which equals
the simulator's discrete-observer run (checked inside ``golden_vectors``); python-control's closed loop
reproduces the simulator.  The maglev's map has ``i**2 / x**2`` in it (integer powers as numba's products in
the C too).
"""

import json
import os
import shutil
import subprocess

import numpy as np
import pytest
from physical_common import EXAMPLES

from dobtsmc import load_scenario, simulate
from dobtsmc.export import export_controller

CC = shutil.which("gcc")
pytestmark = pytest.mark.skipif(CC is None, reason="needs gcc")
MAGLEV = os.path.join(EXAMPLES, "maglev.toml")
DC = os.path.join(EXAMPLES, "dc_motor.toml")
CASES = [(MAGLEV, ["sim.t_end=0.5"]), (DC, ["sim.t_end=0.5", "disturbance.tau_load_on=0.2"])]


def _replay_c(folder):
    exe = os.path.join(folder, "replay")
    flags = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
    subprocess.run([CC, *flags, "-o", exe, "dobtsmc.c", "dobtsmc_test.c", "-lm"], cwd=folder, check=True)
    out = subprocess.run([exe, "dobtsmc_vectors.csv", "replay.csv"], cwd=folder, check=True, capture_output=True)
    return json.loads(out.stdout)


@pytest.mark.parametrize("path,sets", CASES)
@pytest.mark.parametrize("controller", ["dobtsmc", "tsmc"])
def test_c_export_replays_the_simulator_bit_for_bit(tmp_path, path, sets, controller):
    sc = load_scenario(path, sets)
    export_controller(sc, controller, str(tmp_path / "c"))
    summary = _replay_c(str(tmp_path / "c"))
    assert summary["max_abs_diff"] == 0 and summary["twin_mismatch"] == 0
    header = (tmp_path / "c" / "dobtsmc_vectors.csv").read_text().splitlines()[0]
    assert header == ",".join(["t", *sc.plant.state_names, "u"])  # the physical signals by name
    c = (tmp_path / "c" / "dobtsmc.c").read_text()
    stem = os.path.splitext(os.path.basename(sc.plant.file))[0]
    assert f"dobtsmc_k_{stem}_chain_canonical(" in c  # the nominal map compiled in
    if stem == "maglev":  # i**2 / x**2 as numba's products
        body = c.split(f"dobtsmc_k_{stem}_chain_canonical(", 1)[1].split("\n}\n", 1)[0]
        assert "(xp_2 * xp_2)" in body and "(xp_0 * xp_0)" in body and "pow" not in body


def test_fmu_of_the_maglev_names_its_signals_with_units_and_replays_bit_for_bit(tmp_path):
    fmpy = pytest.importorskip("fmpy")
    from fmpy.validation import validate_fmu

    sc = load_scenario(MAGLEV, ["sim.t_end=0.5"])
    export_controller(sc, "dobtsmc", str(tmp_path), fmu=True)
    fmu = str(tmp_path / "dobtsmc.fmu")
    assert validate_fmu(fmu) == []
    md = fmpy.read_model_description(fmu)
    inputs = [(v.name, v.unit) for v in md.modelVariables if v.causality == "input"]
    assert inputs == [("x", "m"), ("xdot", "m/s"), ("i", "A")]
    assert [(v.name, v.unit) for v in md.modelVariables if v.causality == "output"] == [("u", "V")]
    rows = np.loadtxt(tmp_path / "dobtsmc_vectors.csv", delimiter=",", skiprows=1)
    signals = np.zeros(len(rows), dtype=[("time", np.float64)] + [(n, np.float64) for n, _ in inputs])
    signals["time"] = rows[:, 0]
    for j, (n, _) in enumerate(inputs):
        signals[n] = rows[:, 1 + j]
    res = fmpy.simulate_fmu(fmu, start_time=0.0, stop_time=len(rows) * sc.dt, step_size=sc.dt,
                            output_interval=sc.dt, input=signals, output=["u"])  # fmt: skip
    assert np.array_equal(res["u"][1:], rows[:, -1])  # u_k at t_{k+1}, to the last bit


def test_step_api_takes_the_measured_physical_signals():
    from dobtsmc.controllers.discrete import DiscreteController

    sc = load_scenario(DC, ["sim.t_end=0.3", 'sensors.measured=["theta"]', "disturbance.tau_load_on=0"])
    ref = simulate(sc, "dobtsmc", observer="discrete")
    ctl = DiscreteController(sc, "dobtsmc")
    ctl.reset(np.array([ref["plant_theta"][0]]))
    u = [ctl.step(t, np.array([y])) for t, y in zip(ref.t, ref["plant_theta"])]
    assert np.array_equal(u, ref["u"])


def test_python_control_closed_loop_reproduces_the_simulator():
    ct = pytest.importorskip("control")
    from dobtsmc.interop.control import closed_loop, controller_iosys

    sc = load_scenario(DC, ["sim.t_end=0.2", "sim.observer=discrete", "disturbance.tau_load_on=0.1"])
    csys, _ = controller_iosys(sc, "dobtsmc")
    assert csys.input_labels == ["theta", "omega", "i"]
    sys, x0 = closed_loop(sc, "dobtsmc")
    resp = ct.input_output_response(sys, np.arange(sc.nsteps + 1) * sc.dt, 0, x0)
    out = {name: resp.outputs[i] for i, name in enumerate(resp.output_labels)}
    ref = simulate(sc, "dobtsmc")
    assert np.max(np.abs(out["theta"] - ref["plant_theta"])) <= 1e-12
