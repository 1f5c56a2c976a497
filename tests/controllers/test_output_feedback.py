"""Position-only output feedback: the controller sees x1 alone (``controller.feedback = "output"``).

Reference values and why:

* |x1| <= 1e-9 over [10, 20] s without noise: the issue's bound.  Rewritten on the output
  chain y = x1, the plant is y'' = f(y, y') + u + D with f of eq. (38) linear in x2
  (coefficient -1), so f(x1, x2) = f(y, y') + d1 exactly and D = d2 + d1' + d1 is a smooth
  matched disturbance that the law subtracts; the full-state law leaves d2 to the switching
  term and reaches 6.5e-9 (tests/report/test_numerical.py).
* Under the Fig. 6 noise (variance 5e-3 on the measured signals, Ts = 0.01 s) the band is no
  wider than full-state DOBTSMC with the same noise on both states.
* The observer is Levant's differentiator of order 3 with a known input: sampled at Ts its
  first-derivative error falls as Ts^3 at best (Levant 2003, accuracy O(tau^(k+1-i)) for the
  i-th derivative of a k-th order differentiator, here k = 3, i = 1); the input f + g u is
  held over the sample, so the slope measured must lie above 2 (better than eq. 32's second
  order) and at most about 3.
"""

import where  # tests/where.py: the tests folder and the repository
import os

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.cli import main
from dobtsmc.controllers.discrete import DiscreteController
from dobtsmc.observers.dob import chain_deriv

DATA = os.path.join(where.TESTS, "data")
OUT = ["controller.feedback=output"]
FIG6_NOISE = ["noise.level=[5e-3, 5e-3]", "noise.kind=variance", "sim.dt=0.01"]


def window(res, t0=10.0, t1=20.0):
    return (res.t >= t0) & (res.t <= t1)


@pytest.mark.parametrize("sign", ["remark3", "observer"])
def test_numerical_position_only_meets_1e_9(sign):
    sc = load_scenario("numerical", OUT + [f"controller.sign={sign}"])
    res = simulate(sc, "dobtsmc")
    x1 = np.abs(res["x1"][window(res)]).max()
    print(f"output feedback, sign {sign}: max|x1| on [10, 20] s = {x1:.3g}")
    assert x1 <= 1e-9
    full = simulate(load_scenario("numerical"), "dobtsmc")
    assert x1 < np.abs(full["x1"][window(full)]).max()  # tighter than full state (6.5e-9)


def test_output_observer_accuracy_order_in_ts():
    dts, errs = [2e-3, 1e-3, 5e-4], []
    for dt in dts:
        res = simulate(load_scenario("numerical", OUT + [f"sim.dt={dt}"]), "dobtsmc")
        w = window(res)
        errs.append(np.abs(res["yhat_d1"] - (res["x2"] + res["d1"]))[w].max())  # y' = x2 + d1
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    print(f"y' estimate error {errs}, log-log slope {slope:.2f}")
    assert 2.2 < slope < 3.4


def test_fig6_noise_band_no_wider_than_full_state():
    # 10 noise seeds; the band's width (max - min of x1 over [10, 20] s) and max|x1|, medians
    width, peak = {"output": [], "state": [], "esosmc": []}, {"output": [], "state": [], "esosmc": []}
    for seed in range(10):
        sets = FIG6_NOISE + [f"noise.seed={seed}"]
        for key, kind, extra in (("output", "dobtsmc", OUT), ("state", "dobtsmc", []), ("esosmc", "esosmc", [])):
            x1 = (res := simulate(load_scenario("numerical", sets + extra), kind))["x1"][window(res)]
            width[key].append(np.ptp(x1))
            peak[key].append(np.abs(x1).max())
    w = {k: float(np.median(v)) for k, v in width.items()}
    m = {k: float(np.median(v)) for k, v in peak.items()}
    print("median band width under the Fig. 6 noise:", w, "median max|x1|:", m)
    assert w["output"] <= w["state"] < w["esosmc"]
    assert m["output"] <= m["state"] < m["esosmc"]


def test_chain_observer_equals_a_plain_transcription():
    # z_j' = v_j (+ known at line `level`), v_0 = phi_1(z_1 - y) + z_2, v_j = phi_j(z_j - v_{j-1}) + z_{j+1},
    # phi_j(s) = -k_j |s|^((N-j)/(N-j+1)) sgn(s) - mu_j s, the last line without z_{N+1} (eq. 35's form)
    rng = np.random.default_rng(3)
    N, level = 4, 1
    z, k, mu = rng.normal(size=N), rng.uniform(1, 5, N), rng.uniform(0.5, 2, N)
    y, known = 0.3, -1.7
    p = np.concatenate([k, mu])
    dz = np.zeros(N)
    chain_deriv(z, 0, N, y, level, known, p, 0, N, dz, 0)

    def phi(j, s):  # j 1-based
        e = (N - j) / (N - j + 1)
        return -k[j - 1] * abs(s) ** e * np.sign(s) - mu[j - 1] * s

    ref, vprev = np.zeros(N), None
    for j in range(1, N + 1):
        s = z[0] - y if j == 1 else z[j - 1] - vprev
        v = phi(j, s) + (z[j] if j < N else 0.0)
        ref[j - 1] = v + (known if j - 1 == level else 0.0)
        vprev = v
    np.testing.assert_allclose(dz, ref, rtol=1e-14, atol=1e-14)


def test_step_api_equals_engine_discrete_mode_with_output_feedback():
    sc = load_scenario("numerical", OUT + ["sim.t_end=7"])
    for kind in ("tsmc", "esosmc", "dobtsmc"):
        res = simulate(sc, kind, observer="discrete")
        ctl = DiscreteController(sc, kind)
        ys = np.stack([res["x1"], res["x2"]], 1)
        ys[:, 1] = 123.0  # only x1 is read: the velocity entry is ignored
        u = np.array([ctl.step(t, y) for t, y in zip(res.t, ys)])
        assert np.array_equal(u, res["u"]), kind


def test_user_plant_position_only_like_the_builtin():
    user = simulate(load_scenario(os.path.join(DATA, "myplant.toml"), OUT), "dobtsmc")
    builtin = simulate(load_scenario("numerical", OUT + ["sim.t_end=6"]), "dobtsmc")
    assert np.array_equal(user.data, builtin.data)
    third = simulate(load_scenario(os.path.join(DATA, "plant3.toml"), OUT + ["sim.t_end=20"]), "dobtsmc")
    assert np.abs(third["x1"][third.t >= 15]).max() < 1e-3  # n = 3, the output chain with 5 states


def test_eha_position_only_runs_with_the_defaults_of_the_output_observer():
    sc = load_scenario("eha", OUT + ["noise.level=[0, 0, 0, 0]", "sim.t_end=20"])  # the deployable default sign
    res = simulate(sc, "dobtsmc")
    assert np.abs(res["x1"][res.t >= 15]).max() < 1e-4  # 0.1 mm without noise (measured: < 1 um)


@pytest.mark.parametrize(
    "item,key",
    [
        ("controller.feedback=velocity", "controller.feedback"),
        ("observer.output.lambda=[1.0, 2.0]", "observer.output.lambda"),
        ("observer.output.L=-1", "observer.output.L"),
        ("observer.output.mu=[1, 1, 1, -1]", "observer.output.mu"),
    ],
)
def test_bad_output_feedback_values_exit_2_naming_the_key(item, key, capsys):
    assert main(["show", "numerical", "--set", "controller.feedback=output", "--set", item]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]


@pytest.mark.parametrize(
    "items,key",
    [
        (["controller.sign=exact"], "controller.sign"),
        (["controller.compensate_matched=true"], "controller.compensate_matched"),
    ],
)
def test_output_feedback_refuses_what_needs_the_state(items, key, capsys):
    sets = [a for item in ["controller.feedback=output"] + items for a in ("--set", item)]
    assert main(["show", "numerical", *sets]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]


@pytest.mark.parametrize(
    "items,key",
    [
        (["observer.dob.L=1e308", "observer.dob.lambda=[1e300, 1, 1]"], "observer.dob.L"),
        (["observer.output.L=1e308", "observer.output.lambda=[1e300, 1, 1, 1]"], "observer.output.L"),
    ],
)
def test_observer_gains_that_overflow_exit_2_naming_l(items, key, capsys):
    # k_j = lambda_j L^(1/(N-j+1)) of eq. (35) overflows to inf: refused when loaded, not a NaN run
    sets = [a for item in items for a in ("--set", item)]
    assert main(["show", "numerical", *sets]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]
