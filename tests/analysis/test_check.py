"""dobtsmc check: the paper's conditions (Hurwitz c, eq. 37, Assumptions 1-2, eq. 7/23, sampling).

Expected numbers come from the disturbance expressions analytically, not from the code:
for d1 = 1 + 0.3 cos 2t - sin t, d1'' = -1.2 cos 2t + sin t; for d1 = sin 3t, d1'' = -9 sin 3t;
for d2 = sin 2t, phi2 = 1 and rho2 = 2.
"""

import where  # tests/where.py: the tests folder and the repository
import json
import os

import numpy as np
import pytest

from dobtsmc.analysis.check import check_design, fd_derivative, pole_c
from dobtsmc.cli import main

HERE = where.TESTS
PLANT3 = os.path.join(HERE, "data", "plant3.toml")


def _item(rep, name):
    return next(i for i in rep.items if i.name == name)


def test_numerical_example_passes():
    rep = check_design("numerical")
    assert rep.ok, [(i.name, i.status, i.summary) for i in rep.items]
    # Assumption 2: L = 3 against sup |d1''| over [5, 20] s (d1 on from 5 s)
    t = np.linspace(5.0, 20.0, 2_000_001)
    exact = np.abs(-1.2 * np.cos(2 * t) + np.sin(t)).max()
    a2 = _item(rep, "assumption2")
    assert a2.status == "pass"
    assert a2.measured["d1"] == pytest.approx(exact, rel=2e-3)
    assert a2.margin == pytest.approx(3.0 / exact - 1.0, rel=1e-2)
    # eq. (7): gain 3 against rho2 + T phi2 = 2 + 0.1 * 1
    g = _item(rep, "switching_gain")
    assert g.status == "pass"
    assert g.measured["required"] == pytest.approx(2.1, rel=1e-3)
    assert _item(rep, "hurwitz").measured["margin"] == pytest.approx((5 - 5**0.5) / 2, rel=1e-9)


def test_a_sensor_set_says_which_disturbances_its_estimator_leaves_out():
    """The EHA in position only: the estimator models the matched d2 alone (the mismatched d1 cannot be told
    from x3 by position; docs/sensing.md), and the item says what that does; with the pressures both are states."""
    # the estimator item alone: no robustness runs, no suggestions checked again (verify, robust off)
    item = {i.name: i for i in check_design("eha-position", ["sim.t_end=1"], verify=False, robust=False).items}[
        "estimator"
    ]
    assert item.status == "info" and item.measured == {
        "measured": ["x1"],
        "disturbance_states": ["d2"],
        "left_out": ["d1"],
    }
    assert "a channel DOB fed the estimates sees almost none of it" in item.summary
    sets = ["sim.t_end=1", 'sensors.measured=["x", "P1", "P2"]']
    item = {i.name: i for i in check_design("eha-position", sets, verify=False, robust=False).items}["estimator"]
    assert item.measured["disturbance_states"] == ["d1", "d2"] and item.measured["left_out"] == []
    every = check_design("numerical", ["sim.t_end=1"], verify=False, robust=False)  # every state measured
    assert "estimator" not in {i.name for i in every.items}


def test_fast_mismatched_disturbance_fails_assumption2():
    rep = check_design("numerical", ['disturbance.d1="sin(3*t)"', "sim.t_end=8"])
    a2 = _item(rep, "assumption2")
    assert a2.status == "fail" and not rep.ok
    assert a2.measured["d1"] == pytest.approx(9.0, rel=2e-3)  # |d1''| = 9 |sin 3t|
    assert "observer.dob.L" in a2.suggestion
    assert main(["check", "numerical", "--set", 'disturbance.d1="sin(3*t)"', "--set", "sim.t_end=8"]) == 1


def test_small_gain_fails_eq7(capsys):
    rep = check_design("numerical", ["controller.gain=1", "sim.t_end=6"])
    g = _item(rep, "switching_gain")
    assert g.status == "fail"
    assert g.margin == pytest.approx(1.0 / 2.1 - 1.0, rel=1e-3)
    assert main(["check", "numerical", "--set", "controller.gain=1", "--set", "sim.t_end=6", "--json"]) == 1
    out = json.loads(capsys.readouterr().out)
    assert out["ok"] is False
    assert {c["name"]: c["status"] for c in out["checks"]}["switching_gain"] == "fail"


def test_non_hurwitz_c_at_order_3_is_reported_with_roots():
    # p^3 + p^2 + p + 10: Routh-Hurwitz needs c3 c2 > c1, here 1 < 10
    rep = check_design(PLANT3, ["controller.c=[10.0, 1.0, 1.0]"])
    h = _item(rep, "hurwitz")
    assert h.status == "fail" and not rep.ok
    roots = np.array([complex(r) for r in h.measured["roots"]])
    assert roots.real.max() > 0
    assert np.prod(roots).real == pytest.approx(-10.0, rel=1e-3)  # Vieta: product of roots = -c1
    assert all(i.status == "skipped" for i in rep.items if i.name in ("assumption2", "switching_gain"))
    sug = pole_c(10 ** (1 / 3), 3)  # (p + w)^3 keeps c1 = w^3
    assert sug == pytest.approx([10.0, 3 * 10 ** (2 / 3), 3 * 10 ** (1 / 3)])
    assert main(["check", PLANT3, "--set", "controller.c=[10.0, 1.0, 1.0]"]) == 1


def test_alpha_not_eq8_fails():
    rep = check_design("numerical", ["controller.alpha=[0.5, 0.6]", "sim.t_end=6"])
    a = _item(rep, "alpha")
    assert a.status == "fail"
    assert a.measured["eq37"][0] == pytest.approx(0.6 / 1.4)  # eq. (8): alpha1 = alpha2 / (2 - alpha2)
    assert a.measured["deviation"] == pytest.approx(0.5 - 0.6 / 1.4)


def test_nan_settle_time_is_explained():
    # d1 switched on at 1 s, before x1 enters the 0.01 band (about 1.8 s): settle time NaN
    rep = check_design("numerical", ["disturbance.d1_on=1.0", "sim.t_end=4"])
    s = _item(rep, "settle")
    assert s.status == "warn" and rep.ok  # a warning, not a failed condition
    assert "NaN" in s.summary and "switch-on" in s.summary and s.measured["until"] == pytest.approx(1.0)


def test_sampling_warns_then_fails():
    warn = _item(check_design("numerical", ["sim.dt=0.01", "sim.t_end=4"]), "sampling")
    assert warn.status == "warn"  # Ts x max mu = 0.01 x 18 = 0.18
    assert warn.measured["Ts_x_rate"] == pytest.approx(0.18)


def test_fd_derivative_drops_switch_on_stencils():
    t = np.linspace(0.0, 2.0, 2001)
    x = np.where(t >= 1.0, np.sin(t), 0.0)
    d = fd_derivative(t, x, 2, jumps=[1.0])
    assert np.abs(d).max() < 1.0  # |sin''| <= 1; the jump would give ~ sin(1) / h^2 = 8e5


@pytest.mark.parametrize(
    "argv",
    [
        ["check", "numerical", "--controller", "pdi"],
        ["check", "numerical", "--set", "controller.c=[1.0]"],
        ["check", "numerical", "--set", "observer.dob.q=1"],
    ],
)
def test_bad_input_exits_2(argv, capsys):
    assert main(argv) == 2
    assert "dobtsmc: error:" in capsys.readouterr().err


def test_eha_default_fails_assumption2_only():
    # on its own plant (no robustness set): only Assumption 2 fails
    rep = check_design("eha", ["design.robust_samples=0"], verify=False)
    st = {i.name: i.status for i in rep.items}
    assert st["hurwitz"] == st["alpha"] == st["switching_gain"] == st["run"] == "pass"
    # Ts x the fastest |root| of p^3 + 270 p^2 + 500 p + 315.6 lies in (0.1, 1]: a warning
    fastest = np.abs(np.roots([1.0, 270.0, 500.0, 315.6])).max()
    assert st["sampling"] == "warn" and 0.1 < 1e-3 * fastest <= 1.0
    # the lumped d1 of the sampled loop has no bounded third derivative at this resolution:
    # its finite-difference value depends on the spacing, and L = 500 does not bound it
    a2 = _item(rep, "assumption2")
    assert a2.status == "fail" and a2.measured["d1"] > 2 * a2.measured["d1_at_10h"] > 2 * 500
    # the paper's printed alpha order (1/3, 1/5, 1/7) is not eq. (37)
    alt = check_design("eha", ["controller.alpha=[0.3333333333333333, 0.2, 0.14285714285714285]", "sim.t_end=0.1"])
    assert _item(alt, "alpha").status == "fail"
    # eq. (37) from alpha_3 = 1/7: alpha_2 = (1/7) / (2 - 1/7) = 1/13, alpha_1 = (1/13)(1/7) / (2/7 - 1/13) = 1/19
    assert _item(alt, "alpha").measured["eq37"] == pytest.approx([1 / 19, 1 / 13, 1 / 7])
