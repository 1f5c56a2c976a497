"""python-control interop (dobtsmc.interop.control): the controller and the plant as
discrete systems, interconnected and run by ``control.input_output_response``, reproduce
``simulate(..., observer="discrete")``.

The issue asks for max |dx1| <= 1e-9; on this machine the two loops agree to the bit
(same compiled kernel, same RK4 arithmetic in ``sim.loop.plant_sample``), so the
tolerances below have a wide margin and still catch an off-by-one-sample convention
(which moves x1 by ~1e-4 and u by the switching step).

Runtime: python-control costs ~0.1-0.2 ms per sample of the interconnected loop here, so
the 2-s numerical run (20 000 samples) takes ~2-3 s.
"""

import where  # tests/where.py: the tests folder and the repository
import math
import os
import re

import control as ct
import numpy as np
import pytest

from dobtsmc import SimulationDiverged, load_scenario, simulate
from dobtsmc.controllers.discrete import DiscreteController
from dobtsmc.interop.control import closed_loop, controller_iosys, plant_iosys

TOL = 1e-9
# d1 switched on inside the run (the paper's 5 s is past the end), so the mismatched
# disturbance and the DOB's response to it are part of what is compared
NUMERICAL = ["sim.observer=discrete", "disturbance.d1_on=1.0"]


def run_loop(sc, controller):
    sys, x0 = closed_loop(sc, controller)
    T = np.arange(sc.nsteps + 1) * sc.dt
    resp = ct.input_output_response(sys, T, 0, x0)
    return {name: resp.outputs[i] for i, name in enumerate(resp.output_labels)}, resp


def maxdiff(a, b):
    return float(np.max(np.abs(np.asarray(a) - np.asarray(b))))


@pytest.mark.parametrize(
    "controller, sets",
    [
        ("dobtsmc", ["sim.t_end=2"]),
        ("esosmc", ["sim.t_end=1.2"]),
        ("tsmc", ["sim.t_end=1.2"]),
        ("dobtsmc", ["sim.t_end=1.2", "sim.substeps=3"]),  # plant_sample's substeps
        ("esosmc", ["sim.t_end=1.2", "controller.dobtsmc.feedback=output"]),  # the plant on esosmc's structure
        ("dobtsmc", ["sim.t_end=1.2", 'sensors.measured=["x1"]']),  # the Kalman estimator
        ("pid", ["sim.t_end=1.2", 'controller.run=["pid"]']),  # the PID baseline
    ],
)
def test_loop_reproduces_simulate_numerical(controller, sets):
    sc = load_scenario("numerical", NUMERICAL + sets)
    out, resp = run_loop(sc, controller)
    ref = simulate(sc, controller, observer="discrete")
    assert np.array_equal(resp.time, ref.t)
    assert maxdiff(out["x1"], ref["x1"]) <= TOL
    assert maxdiff(out["x2"], ref["x2"]) <= TOL
    assert maxdiff(out["u"], ref["u"]) <= TOL
    # the comparison can fail: u moves, and a one-sample shift is far outside the tolerance
    assert np.ptp(ref["u"][ref.t > 1.0]) > 0.1
    assert maxdiff(out["u"][1:], ref["u"][:-1]) > 1e3 * TOL


@pytest.mark.parametrize("sets", [[], ['sensors.measured=["x"]']])
def test_loop_reproduces_simulate_eha(sets):
    """A physical plant (4 states, nominal != true parameters, limits, exact sign via accel)."""
    sc = load_scenario("eha", ["sim.t_end=0.2", "sim.observer=discrete", "noise.level=[0.0, 0.0, 0.0, 0.0]"] + sets)
    out, _ = run_loop(sc, "dobtsmc")
    ref = simulate(sc, "dobtsmc", observer="discrete")
    for name in sc.plant.state_names:
        scale = max(1.0, float(np.max(np.abs(ref[f"plant_{name}"]))))
        assert maxdiff(out[name], ref[f"plant_{name}"]) <= TOL * scale, name
    assert maxdiff(out["u"], ref["u"]) <= TOL * max(1.0, float(np.max(np.abs(ref["u"]))))


def test_controller_sys_signature():
    sc = load_scenario("numerical")
    sys, x0 = controller_iosys(sc, "dobtsmc")
    assert sys.isdtime(strict=True) and sys.dt == sc.dt == 1e-4
    assert sys.input_labels == ["x1", "x2"]
    assert sys.output_labels == ["u"]
    k = sc.spec("dobtsmc").layout.constants()
    assert sys.nstates == x0.size == k["S_SIZE"]  # the kernel's whole state vector
    assert sys.state_labels[:3] == ["z1_ch1", "z2_ch1", "z3_ch1"] and sys.state_labels[k["S_INT"]] == "h_integral"
    eha = load_scenario("eha")
    esys, _ = controller_iosys(eha, "esosmc")
    assert esys.input_labels == ["x", "xdot", "P1", "P2"]  # the deployable default: measured signals only
    assert esys.dt == eha.dt == 1e-3
    xsys, _ = controller_iosys(load_scenario("eha", ["controller.sign=exact"]), "esosmc")
    assert xsys.input_labels == ["x", "xdot", "P1", "P2", "accel"]  # the exact sign also needs the true x3'
    pos, _ = controller_iosys(load_scenario("eha", ['sensors.measured=["x"]']), "dobtsmc")
    assert pos.input_labels == ["x"]  # a sensor set: its measured signals alone
    out, _ = controller_iosys(load_scenario("numerical", ["controller.feedback=output"]), "dobtsmc")
    assert out.input_labels == ["x1"]  # output feedback reads x1 alone
    psys, px0 = plant_iosys(eha)
    assert psys.input_labels == ["u"] and psys.output_labels == ["x", "xdot", "P1", "P2"]
    assert np.array_equal(px0, eha.x0)


def test_controller_sys_is_the_kernel():
    """Output and update equal DiscreteController's step; the output does not touch the state."""
    sc = load_scenario("numerical")
    sys, x0 = controller_iosys(sc, "dobtsmc")
    ctl = DiscreteController(sc, "dobtsmc")
    ctl.reset(sc.x0)
    assert np.array_equal(x0, ctl.state)
    x, y = x0.copy(), sc.x0.copy()
    for k in range(5):
        t = k * sc.dt
        before = x.copy()
        u = sys.output(t, x, y)
        assert np.array_equal(x, before)
        assert u[0] == ctl.step(t, y)
        x = sys.dynamics(t, x, y)
        assert np.array_equal(x, ctl.state)
        y = y + np.array([1e-3, -2e-3])


def test_initial_state_default_is_the_first_measurement():
    sc = load_scenario("eha")  # noisy: x0 + noise[0]
    _, x0 = controller_iosys(sc, "dobtsmc")
    _, x0_clean = controller_iosys(sc, "dobtsmc", y0=sc.x0)
    assert not np.array_equal(x0, x0_clean)
    with pytest.raises(ValueError, match="first measurement"):
        controller_iosys(sc, "dobtsmc", y0=[0.0, math.nan, 0.0, 0.0])


def test_non_finite_raises():
    sc = load_scenario("numerical")
    csys, cx0 = controller_iosys(sc, "dobtsmc")
    with pytest.raises(SimulationDiverged, match="dobtsmc"):
        csys.dynamics(0.0, cx0, [math.nan, 0.0])
    psys, px0 = plant_iosys(sc)
    with pytest.raises(SimulationDiverged, match="non-finite plant state x1"):
        psys.dynamics(0.0, px0, [math.inf])


def test_docs_example_runs(capsys):
    """The runnable example of docs/deploy.md (python-control) runs and prints what its comment says."""
    text = open(os.path.join(where.TESTS, "..", "docs", "deploy.md")).read()
    code = next(b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "closed_loop" in b)
    exec(compile(code, "deploy.md", "exec"), {})
    assert capsys.readouterr().out.split() == ["0.0", "0.0"]
