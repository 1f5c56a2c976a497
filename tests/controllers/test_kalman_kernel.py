"""The Kalman estimator in the one kernel: structure, equivalence, no leak, bad input, numbers.

Independent references: the design's own linear filter written out in numpy (the kernel's
nonlinear RK4 predictor on a *linear* plant is the exact discretisation up to RK4's
O(Ts^5) local error); the unmeasured signals replaced by NaN (nothing of them may reach the
law); the paper's statement that position and pressures are the EHA's sensors (Sec. 4.2
lists noise for those only).
"""

import where  # tests/where.py: the tests folder and the repository
import os

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.cli import main
from dobtsmc.controllers.discrete import DiscreteController
from dobtsmc.errors import ConfigError

POSITION = ['sensors.measured=["x"]']
PAPER_SENSORS = ['sensors.measured=["x", "P1", "P2"]']


def test_structure_of_the_sensor_sets():
    sp = load_scenario("eha", POSITION).spec("dobtsmc")
    assert sp.kf_meas == (0,) and sp.kf_chan == (2,)  # d2 cannot be told from x3 by position alone: folded
    sp = load_scenario("eha", PAPER_SENSORS).spec("dobtsmc")
    assert sp.kf_meas == (0, 2) and sp.kf_chan == (1, 2)  # x3 from both pressures (eq. 46)
    assert not load_scenario("eha").spec("dobtsmc").kalman  # default: every state, as today
    sp = load_scenario("numerical", ['sensors.measured=["x1"]', "observer.estimator=levant"]).spec("dobtsmc")
    assert sp.output_feedback and not sp.kalman  # the Levant chain is controller.feedback = "output"


def test_unmeasured_signals_never_reach_the_law():
    sc = load_scenario("eha", POSITION + ["sim.t_end=0.5", "noise.level=[0,0,0,0]"])
    a, b = DiscreteController(sc, "dobtsmc"), DiscreteController(sc, "dobtsmc")
    rng = np.random.default_rng(1)
    y = np.array([0.05, 0.0, 1.92e6, 3.0e6])
    a.reset(y)
    b.reset(np.array([0.05, np.nan, np.nan, np.nan]))
    for k in range(300):
        t = k * sc.dt
        y = np.array([0.05 - 1e-4 * k + 1e-5 * rng.standard_normal(), rng.standard_normal(), 1e7 * rng.random(), 0.0])
        ua = a.step(t, y)
        ub = b.step(t, np.array([y[0], np.nan, np.nan, np.nan]))
        assert ua == ub


def _linear_plant(tmp_path):
    plant = tmp_path / "lin.py"
    plant.write_text("def f(x, t, a=-2.0, b=-3.0):\n    return a * x[0] + b * x[1]\n\n\ndef g(x, t):\n    return 1.5\n")
    toml = tmp_path / "lin.toml"
    toml.write_text(
        '[plant]\nmodel = "user"\nn = 2\nfile = "lin.py"\nx0 = [0.2, 0.0]\nmismatched_channels = [1]\n'
        '[disturbance]\nd1 = "0"\nd2 = "0"\n[noise]\nlevel = [0.01, 0.0]\n[sensors]\nmeasured = ["x1"]\n'
        "[observer.kalman]\nq = [1.0, 10.0]\n[sim]\ndt = 0.01\nt_end = 1.0\n"
    )
    return str(toml)


def test_kernel_filter_equals_the_designs_linear_filter(tmp_path):
    """On a linear plant the kernel's filter is the designed one: xhat+ = (I - M C)(Ad xhat + Bd u) + M y."""
    from dobtsmc.observers.kalman import design

    sc = load_scenario(_linear_plant(tmp_path))
    sp = sc.spec("dobtsmc")
    # position only: d1 and d2 cannot both be states; a noisy sensor keeps the mismatched d1 (observer.kalman.keep)
    assert sp.kf_chan == (0,)
    d = design(2, [-2.0, -3.0], 1.5, 0.01, [0], [0.01**2], {0: 1.0})
    assert np.allclose(np.array(sp.kf_gain), d.M.ravel(), rtol=1e-6)  # the Jacobian by differences is exact here
    M = np.array(sp.kf_gain)  # the kernel's (from the Jacobian by differences); the design's within 1e-6 above
    ctl = DiscreteController(sc, "dobtsmc")
    y0 = np.array([0.2, 0.0])
    ctl.reset(y0)
    k = sp.layout.constants()
    x = np.zeros(d.Ad.shape[0])
    x[0] = 0.2
    rng = np.random.default_rng(0)
    u_prev = None
    for step in range(200):
        y = np.array([0.2 * np.cos(0.05 * step) + 0.01 * rng.standard_normal(), np.nan])
        if u_prev is not None:
            x = d.Ad @ x + d.Bd[:, 0] * u_prev
        x = x + M * (y[0] - x[0])
        u_prev = ctl.step(step * 0.01, y)
        got = ctl.state[k["S_KF"] : k["S_KF"] + x.size]
        # RK4 against expm: a local error (h |lambda|)^5 / 5! ~ 1e-10 relative, amplified by M; a wrong term is >= 1e-3
        assert np.linalg.norm(got - x) <= 1e-7 * np.linalg.norm(x) + 1e-9, (step, got - x)


@pytest.mark.parametrize(
    "sets,message",
    [
        (['sensors.measured=["x", "velocity"]'], "sensors.measured = 'velocity': is not a signal of this plant"),
        (['sensors.measured=["x", "x"]'], "must not repeat a name"),
        (['sensors.measured=["P1", "P2"]'], "leaves x1 of the chain (eq. 33) unobservable"),
        (['sensors.measured=["x"]', "observer.kalman.q=[0, -1, 5]"], "observer.kalman.q"),
        (['sensors.measured=["x"]', "observer.kalman.q=[1, 2]"], "observer.kalman.q"),
        (["observer.estimator=kalman"], "needs sensors.measured to leave a state out"),
        (['sensors.measured=["x", "P1", "P2"]', "observer.estimator=levant"], "needs x1 alone measured"),
        (['sensors.measured=["x", "P1", "P2"]', "controller.feedback=output"], "must be x1 alone"),
    ],
)
def test_bad_sensor_sets_are_one_line_exit_2(tmp_path, capsys, sets, message):
    with pytest.raises(ConfigError) as err:
        load_scenario("eha", sets)
    assert message in str(err.value)
    args = ["simulate", "eha", "--no-plots", "--out", str(tmp_path / "o")]
    for s in sets:
        args += ["--set", s]
    assert main(args) == 2
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and message in lines[0] and "Traceback" not in lines[0]
    assert not os.path.exists(tmp_path / "o")


def test_which_disturbance_is_kept_when_they_cannot_both_be_states():
    noisy = ['sensors.measured=["x1"]', "noise.level=[0.01, 0.01]"]
    assert load_scenario("numerical", noisy).spec("dobtsmc").kf_chan == (0,)  # auto, noisy: the mismatched d1
    assert load_scenario("numerical", noisy[:1]).spec("dobtsmc").kf_chan == (1,)  # auto, noise-free: the matched d2
    kept = load_scenario("numerical", noisy + ["observer.kalman.keep=matched"]).spec("dobtsmc").kf_chan
    assert kept == (1,)


def test_numerical_position_only_without_noise_regulates_to_1e9():
    sc = load_scenario("numerical", ['sensors.measured=["x1"]', "metrics.window=[10, 20]"])
    r = simulate(sc, "dobtsmc")
    t = r["t"]
    assert np.max(np.abs(r["x1"][(t >= 10) & (t <= 20)])) <= 1e-9


def test_user_plant_of_order_3_position_only_runs_with_defaults(tmp_path):
    plant = tmp_path / "p3.py"
    plant.write_text(
        "def f(x, t, a=1.0):\n    return -a * x[2] - 2.0 * x[1] + 0.5 * x[0] ** 2\n\n\ndef g(x, t):\n    return 2.0\n"
    )
    toml = tmp_path / "p3.toml"
    toml.write_text(
        '[plant]\nmodel = "user"\nn = 3\nfile = "p3.py"\nx0 = [0.5, 0.0, 0.0]\nmismatched_channels = [2]\n'
        '[disturbance]\nd1 = "0"\nd2 = "0.2*sin(t)"\nd3 = "0.5"\n[sensors]\nmeasured = ["x1"]\n'
        "[observer.dob]\nL = 1.0\nlambda = [3.0, 4.16, 3.06, 1.1]\nmu = [1.0, 1.0, 1.0, 1.0]\n"
        "[controller]\nc = [1.0, 3.0, 3.0]\nalpha = [0.5, 0.6, 0.75]\nT = 1.0\ngain = 5.0\n"
        "[sim]\ndt = 1e-3\nt_end = 15.0\n"
    )
    sc = load_scenario(str(toml))
    assert sc.spec("dobtsmc").kalman
    r = simulate(sc, "dobtsmc")
    t = r["t"]
    assert np.all(np.isfinite(r["x1"]))
    assert np.max(np.abs(r["x1"][t >= 10])) < 0.05  # from 0.5: regulated, with d2 and d3 acting


def test_fmu_runs_the_estimator(tmp_path):
    """The FMU (the same C) fed the golden measurements gives the golden u, one sample late (FMPy records u_k at t_k+1)."""
    pytest.importorskip("fmpy")
    import sys

    sys.path.insert(0, os.path.join(where.TESTS, "export"))
    from test_fmu import read_vectors, rel_err, replay

    from dobtsmc.export import export_controller

    sc = load_scenario("eha", ["sim.t_end=0.5"] + POSITION)
    export_controller(sc, "dobtsmc", str(tmp_path / "c"), fmu=True)
    names, rows = read_vectors(str(tmp_path / "c" / "dobtsmc_vectors.csv"))
    fmu = [f for f in os.listdir(tmp_path / "c") if f.endswith(".fmu")][0]
    from fmpy import read_model_description

    inputs = [
        v.name for v in read_model_description(str(tmp_path / "c" / fmu)).modelVariables if v.causality == "input"
    ]
    assert inputs == ["x"] == list(names)  # the position sensor alone: no velocity or pressure inputs
    u = replay(str(tmp_path / "c" / fmu), names, rows, sc.dt)
    assert rel_err(u[1:], rows[:, -1]) <= 1e-12
