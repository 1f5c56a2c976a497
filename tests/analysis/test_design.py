"""dobtsmc design and the honest check, on plants the package has never seen (written here, not in the
repository): a DC motor servo sampled at 1 kHz with a 12-bit encoder, the Kalman estimator and a plant off its
nominal model, and a buck converter four orders of magnitude faster."""

import json
import math

import numpy as np
import pytest

from dobtsmc import load_scenario
from dobtsmc.analysis.check import check_design
from dobtsmc.analysis.design import design_scenario
from dobtsmc.analysis.design.propose import load, values_of
from dobtsmc.analysis.design.runs import run_row
from dobtsmc.cli import main
from dobtsmc.controllers.spec import alpha_eq37
from dobtsmc.scenario import resolve
from dobtsmc.sim.engine import simulate
from dobtsmc.status import LOST, OK

MOTOR_PY = """
def f(x, t, J=5e-5, b=2e-5, Kt=0.03, Ke=0.03, R=2.64, L=2e-3):
    i = (J * x[2] + b * x[1]) / Kt
    return -(b / J) * x[2] - Kt / (J * L) * (R * i + Ke * x[1])


def g(x, t, J=5e-5, Kt=0.03, L=2e-3):
    return Kt / (J * L)
"""
QUANTUM = 2 * math.pi / 4096  # a 12-bit encoder
MOTOR_TOML = f"""
name = "motor"
[plant]
model = "user"
file = "motor.py"
n = 3
x0 = [0.0, 0.0, 0.0]
u_limit = 24.0
[plant.params]
J = 6e-5
b = 3e-5
R = 2.904
[disturbance]
d2 = "-0.6*(1 + 0.5*sin(3*t))"
d2_on = 1.0
[reference]
r = "sin(2*t)"
[noise]
quantum = [{QUANTUM!r}, 0.0, 0.0]
[sensors]
measured = ["x1"]
[observer]
estimator = "kalman"
[sim]
dt = 1e-3
t_end = 6.0
[metrics]
settle_band = 0.01
window = [4.0, 6.0]
"""
EQ37_06 = [float(a) for a in alpha_eq37(0.6, 3)]  # the worked example's exponents (alpha_n = 0.6)


@pytest.fixture(scope="module")
def motor(tmp_path_factory):
    d = tmp_path_factory.mktemp("motor")
    (d / "motor.py").write_text(MOTOR_PY)
    (d / "motor.toml").write_text(MOTOR_TOML)
    return d / "motor.toml"


def _true_d3(res, p: dict, pn: dict) -> np.ndarray:
    """The lumped matched d3 on the recorded true state, by hand: the true plant's x3' (f + g u, with
    the scenario's d3 = 0) minus the nominal model's (eq. 33)."""
    ns = {}
    exec(MOTOR_PY, ns)  # the test's own copy of the plant (data of this test, not configuration)
    x = np.column_stack([res["x1"], res["x2"], res["x3"]])
    u = res["u"]
    fp = np.array([ns["f"](xi, 0.0, **p) for xi in x])
    gp = ns["g"](x[0], 0.0, J=p["J"], Kt=p["Kt"], L=p["L"])
    fn = np.array([ns["f"](xi, 0.0, **pn) for xi in x])
    gn = ns["g"](x[0], 0.0, J=pn["J"], Kt=pn["Kt"], L=pn["L"])
    return fp + gp * u - fn - gn * u


def test_check_phi_is_the_true_state_value(motor):
    # the recorded d3 (and so check's phi) is the true-state one, though x1 is quantised and the rest estimated
    rep = check_design(motor, ["design.robust_samples=0"], verify=False)
    phi = {i.name: i for i in rep.items}["assumption1"].measured["bounds"]["d3"]["phi"]
    sc = load_scenario(motor)
    res = simulate(sc, "dobtsmc")
    pn = dict(J=5e-5, b=2e-5, Kt=0.03, Ke=0.03, R=2.64, L=2e-3)
    p = dict(pn, J=6e-5, b=3e-5, R=2.904)
    true = _true_d3(res, p, pn)
    assert np.max(np.abs(res["d3"] - true)) <= 1e-6 * np.max(np.abs(true))
    assert phi == pytest.approx(np.max(np.abs(true)), rel=0.05)


def test_check_fails_the_diverging_exponents_and_its_suggestion_passes(motor, capsys):
    sets = [f"controller.alpha={EQ37_06}"]
    assert main(["check", str(motor), "--set", *sets]) == 1
    out = capsys.readouterr().out
    assert "FAIL     run" in out and "lost tracking" in out
    rep = check_design(motor, sets)
    run = {i.name: i for i in rep.items}["run"]
    assert run.sets and "verified" in run.suggestion
    fixed = check_design(motor, sets + [(k, v) for k, v in run.sets], verify=False)
    assert fixed.ok, [(i.name, i.summary) for i in fixed.items if i.status == "fail"]


def test_every_printed_suggestion_passes_its_check_when_applied(motor):
    # a coarse integration step (one RK4 step over R/L = 1320 1/s at 1 ms) and a low gain: both suggestions
    # are checked again applied before they are printed, and pass their own check
    sets = ["sim.substeps=1", "controller.gain=1000", "design.robust_samples=0"]
    rep = check_design(motor, sets)
    items = {i.name: i for i in rep.items}
    assert items["switching_gain"].status == "fail" and items["switching_gain"].sets
    assert items["integration"].status == "warn" and items["integration"].measured["lambda_h"] > 1.0
    for item in rep.items:
        if item.sets:
            again = check_design(motor, [*sets, *item.sets], verify=False)
            assert {i.name: i for i in again.items}[item.name].status == "pass", item.name


def test_integration_fails_where_rk4_is_unstable(motor):
    # |lambda| h beyond 2.78: one RK4 step per 2.5 ms on a 1313 1/s pole
    rep = check_design(motor, ["sim.dt=0.0025", "sim.substeps=1", "design.robust_samples=0"], verify=False)
    item = {i.name: i for i in rep.items}["integration"]
    assert item.status == "fail" and item.measured["lambda_h"] > 2.78
    assert item.measured["fastest_pole"] == pytest.approx(1313, rel=0.01)  # R/L = 1320 less the mechanical part


def test_a_drift_without_the_bound_exits_lost_tracking(motor, tmp_path, capsys):
    # DOBTSMC alone with the alpha_n = 0.6 exponents: it drifts, the others run on and are written ok
    out = tmp_path / "r"
    code = main(["simulate", str(motor), "--out", str(out), "--no-plots", "--no-report",
                 "--set", f"controller.dobtsmc.alpha={EQ37_06}"])  # fmt: skip
    err = capsys.readouterr().err
    assert code == 4 and "dobtsmc: lost tracking" in err
    m = json.loads((out / "metrics.json").read_text())
    assert {k: v["status"] for k, v in m.items()} == {"tsmc": OK, "esosmc": OK, "dobtsmc": LOST}
    res = simulate(load_scenario(motor, [f"controller.alpha={EQ37_06}"]), "dobtsmc")
    assert res.status == LOST and 10 < np.nanmax(np.abs(res["e1"])) < 1e3  # tens of radians, far below the bound


def test_the_kalman_default_holds_the_motor(motor):
    # keep = "auto" with a quantised encoder: every controller ok on the default design (it lost the loop)
    sc = load_scenario(motor)
    assert sc.spec("dobtsmc").kalman_keep == "auto"
    for c in ("dobtsmc", "tsmc", "esosmc"):
        assert simulate(sc, c).status == OK, c


def test_design_beats_a_hand_search_and_every_controller_stays_ok(motor, tmp_path):
    res = design_scenario(motor, [], tmp_path / "d")
    assert res.ok
    assert {r.controller for r in res.rows} == {"dobtsmc", "tsmc", "esosmc"}
    dob = next(r.window for r in res.rows if r.controller == "dobtsmc" and r.plant == "scenario")
    # its design.toml runs as is and gives the same window error
    again = run_row(load_scenario(tmp_path / "d" / "design.toml"), "dobtsmc")
    assert again.status == OK and again.window == pytest.approx(dob, rel=1e-9)
    # a hand search of 25 designs (random bandwidths, exponents, T and gains around the defaults' scale)
    data = resolve(motor)
    rng = np.random.default_rng(7)
    best = math.inf
    for _ in range(25):
        w, a, tf = rng.uniform(8, 40), rng.uniform(0.7, 0.97), 10 ** rng.uniform(-2, -0.5)
        vals = values_of(data, w, a, tf)
        vals["controller.gain"] = float(10 ** rng.uniform(5, 6.5))
        try:
            row = run_row(load(motor, [], vals), "dobtsmc")
        except Exception:  # noqa: BLE001 (a hand design the scenario refuses counts as a failed trial)
            continue
        if row.status == OK:
            best = min(best, row.window)
    assert dob <= best, (dob, best)
    # the figure: the best hand design, after 25 runs, had 3.4 mrad max |e1| over the last 2 s
    assert dob <= 3.4e-3, dob
    # and it is not a lucky point: with its gain or the estimator's bandwidth 10 % off either way it still holds
    assert res.candidate.robust <= 3.4e-3 and res.candidate.neighbours <= 3.4e-3, res.candidate
    # the design passes its own check: dobtsmc check fails nothing on design.toml (eq. 32's L within the sampling)
    rep = check_design(tmp_path / "d" / "design.toml", [])
    assert rep.ok, [(i.name, i.summary) for i in rep.items if i.status == "fail"]
    text = (tmp_path / "d" / "design.md").read_text()
    assert "## Verification" in text and "What limits the result" in text


BUCK_PY = """
def f(x, t, L=2.2e-5, C=4.7e-5, R=5.0):
    return -x[0] / (L * C) - x[1] / (R * C)


def g(x, t, L=2.2e-5, C=4.7e-5, Vin=24.0):
    return Vin / (L * C)
"""
BUCK_TOML = """
name = "buck"
[plant]
model = "user"
file = "buck.py"
n = 2
x0 = [0.0, 0.0]
u_limit = 1.0
[plant.variance]
L = "10%"
C = "10%"
R = "20%"
[reference]
r = "12"
[sim]
dt = 2e-5
t_end = 0.02
[metrics]
settle_band = 0.05
"""


@pytest.fixture(scope="module")
def buck(tmp_path_factory):
    d = tmp_path_factory.mktemp("buck")
    (d / "buck.py").write_text(BUCK_PY)
    (d / "buck.toml").write_text(BUCK_TOML)
    return d / "buck.toml"


def test_a_converter_four_orders_faster_runs_on_its_defaults(buck):
    sc = load_scenario(buck)
    for c in ("dobtsmc", "tsmc", "esosmc"):
        res = simulate(sc, c)
        assert res.status == OK, c
        at_limit = np.abs(res["u"]) >= 0.999 * sc.spec(c).u_limit
        late = res.t > 0.2 * sc.t_end  # after the start-up
        assert not at_limit[late].any(), c


def test_design_proposes_a_working_converter(buck, tmp_path):
    res = design_scenario(buck, [], tmp_path / "d")
    assert res.ok, [(r.plant, r.controller, r.status, r.reason) for r in res.rows if r.status != OK]
    assert len({r.plant for r in res.rows}) == 9  # the converter's plant and 8 draws over its variances


def test_tune_init_takes_the_design_robustness_set_and_searches_alpha_and_the_estimator(motor, buck, tmp_path):
    import tomllib

    from dobtsmc.analysis.tune import init_recipe, load_recipe

    # the motor: x0 = 0 and no variance or noise, so no 20 identical runs; alpha and the Kalman bandwidth searched
    rec = tomllib.loads(init_recipe(motor))
    assert rec["robustness"]["samples"] == 1 and rec["robustness"]["random"] == []
    kinds = {(e["key"], e.get("kind", "value")) for e in rec["space"]}
    assert ("controller.alpha", "alpha") in kinds and ("observer.kalman.bandwidth", "value") in kinds
    # the converter's variances: design's 8 random plants
    text = init_recipe(buck)
    rec = tomllib.loads(text)
    assert rec["robustness"]["samples"] == 8 and rec["set"]["plant"]["variation"] == "random"
    assert [r["key"] for r in rec["robustness"]["random"]] == ["plant.variation_seed"]
    path = buck.parent / "rec.toml"
    path.write_text(text.replace(f'base = "{rec["base"]}"', f'base = "{buck.name}"'))
    assert [e.label for e in load_recipe(path).space][:3] == ["controller.gain", "controller.T", "controller.c:pole"]


def test_design_runs_on_a_physical_plant_file(tmp_path):
    import os

    path = os.path.join(os.path.dirname(__file__), "..", "..", "docs", "examples", "dc_motor.toml")
    res = design_scenario(path, [], tmp_path / "d")
    assert res.ok and {r.controller for r in res.rows} == {"dobtsmc", "tsmc", "esosmc"}
    assert run_row(load_scenario(tmp_path / "d" / "design.toml"), "dobtsmc").status == OK


def test_the_matched_observers_default_l_stays_within_the_sampling():
    from dobtsmc.analysis.check.sampling import SAMPLING_PASS
    from dobtsmc.controllers import bandwidth as bw

    # a matched disturbance whose second derivative alone asks for L = 1.25e9 at 1 kHz
    vals = bw.design_values(3, 20.0, 1e-3, X=1.0, delta=0.2, matched=(1e4, 1e6, 1e9), observed={}, fastest=1e3)
    rate = vals["observer.dob2.lambda"][0] * vals["observer.dob2.L"] ** (1.0 / 3.0)  # eq. (32)'s j = 1 rate
    assert rate * 1e-3 == pytest.approx(SAMPLING_PASS, rel=1e-12)  # capped at the sampling check's pass line
    small = bw.design_values(3, 20.0, 1e-3, X=1.0, delta=0.0, matched=(1.0, 1.0, 1.0), observed={}, fastest=1e3)
    assert small["observer.dob2.L"] < vals["observer.dob2.L"]  # below the cap the formula is kept
