"""The measurement is one function of the loop: golden vectors, C in the loop and python-control
call the loop's own sensor model (noise, resolution ``noise.quantum``) and its delay, so a noisy, quantised
or delayed scenario exports, runs in C and in python-control as the simulator runs it."""

import shutil

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.cli import main
from dobtsmc.export.cexport import golden_vectors

QUANTUM = ["noise.level=[0.001,0.001]", "noise.quantum=[0.001,0.0]"]
DELAY = ["sim.delay=3"]
SHORT = ["sim.t_end=1", "disturbance.d1_on=0.5"]


def test_the_issue_command_exports(tmp_path, capsys):
    # 20a8ae1: "RuntimeError: the step API and the simulator disagree" (golden vectors dropped noise.quantum)
    out = tmp_path / "q"
    sets = [a for s in QUANTUM for a in ("--set", s)]
    rc = main(["export", "numerical", "--controller", "dobtsmc", "--out", str(out), *sets, "--samples", "2000"])
    assert rc == 0, capsys.readouterr().err
    vec = np.loadtxt(out / "dobtsmc_vectors.csv", delimiter=",", skiprows=1)
    steps = vec[:, 1] / 1e-3  # y1 is reported at the sensor's resolution: whole steps of 1 mm ...
    assert np.array_equal(steps, np.round(steps)) or np.max(np.abs(steps - np.round(steps))) < 1e-9
    assert np.unique(np.round(steps)).size > 10  # ... and it moves (noise of 1e-3 on top of x1)
    assert not np.allclose(vec[:, 2] / 1e-3, np.round(vec[:, 2] / 1e-3))  # y2 has no resolution set


@pytest.mark.parametrize("sets", [QUANTUM, DELAY, QUANTUM + DELAY])
@pytest.mark.parametrize("name", ["numerical", "eha"])
def test_golden_vectors_are_the_simulator_bit_for_bit(name, sets):
    if name == "eha":
        sets = [s.replace("[0.001,0.001]", "[0.0005,0.0,3500.0,3500.0]").replace("[0.001,0.0]", "[1e-5,0,0,0]")
                for s in sets] + ["sim.t_end=0.5"]  # fmt: skip
    sc = load_scenario(name, sets + (SHORT if name == "numerical" else []))
    t, y, u = golden_vectors(sc, "dobtsmc", 5000)  # raises unless the step API's u is the simulator's
    res = simulate(sc, "dobtsmc", observer="discrete")
    assert np.array_equal(u, res["u"][: u.size]) and np.ptp(u) > 0


@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
@pytest.mark.parametrize("sets", [QUANTUM + DELAY])
def test_c_in_the_loop_measures_and_delays_as_the_simulator(tmp_path, sets):
    from dobtsmc.export import export_controller
    from dobtsmc.export.cloop import run_c_in_loop

    sc = load_scenario("numerical", SHORT + sets)
    export_controller(sc, "dobtsmc", str(tmp_path / "c"), samples=200)
    c = run_c_in_loop(sc, "dobtsmc", str(tmp_path / "c"))
    ref = simulate(sc, "dobtsmc", observer="discrete")
    np.testing.assert_allclose(c["x1"], ref["x1"], rtol=0, atol=1e-12)  # the tolerance of test_export_loop
    np.testing.assert_allclose(c["u"], ref["u"], rtol=0, atol=1e-12 * np.max(np.abs(ref["u"])))
    # what 20a8ae1's loop did (no resolution, no delay) is far from it
    plain = simulate(load_scenario("numerical", SHORT + ["noise.level=[0.001,0.001]"]), "dobtsmc", observer="discrete")
    assert np.max(np.abs(plain["x1"] - ref["x1"])) > 1e-6


@pytest.mark.parametrize("sets", [QUANTUM + DELAY])
def test_python_control_measures_and_delays_as_the_simulator(sets):
    ct = pytest.importorskip("control")
    from dobtsmc.interop.control import closed_loop

    sc = load_scenario("numerical", ["sim.t_end=0.3", "disturbance.d1_on=0.1"] + sets)
    sys, x0 = closed_loop(sc, "dobtsmc")
    resp = ct.input_output_response(sys, np.arange(sc.nsteps + 1) * sc.dt, 0, x0)
    ref = simulate(sc, "dobtsmc", observer="discrete")
    u = resp.outputs[list(resp.output_labels).index("u")]
    assert np.array_equal(resp.states[0], ref["x1"]) and np.array_equal(resp.states[1], ref["x2"])
    assert np.array_equal(u, ref["u"])


def test_python_control_refuses_the_exact_sign_with_noise():
    pytest.importorskip("control")
    from dobtsmc.errors import ConfigError
    from dobtsmc.interop.control import closed_loop

    with pytest.raises(ConfigError, match="controller.sign"):
        closed_loop(load_scenario("numerical", ["controller.sign=exact", "noise.level=[0.001,0.001]"]), "dobtsmc")
