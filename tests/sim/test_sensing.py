"""Control from what sensors give: Remark 3 over m samples, eq. (32)'s observer, a real loop.

References are independent: ``reference_n2.py`` transcribes eqs. (3)-(8), (15), (19)-(23),
(30)-(31) in plain Python with its own history list for tau = m Ts.
"""

import math

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.analysis.metrics import compute_metrics
from dobtsmc.cli import main

from reference_n2 import simulate_reference


@pytest.mark.parametrize("lag", [1, 2, 7])
def test_sign_lag_equals_an_independent_transcription(lag):
    sets = ["sim.dt=1e-3", "sim.t_end=2", "disturbance.d1_on=1.0", f"controller.sign_lag={lag}"]
    res = simulate(load_scenario("numerical", sets), "dobtsmc")
    ref = np.array(simulate_reference("dobtsmc", dt=1e-3, t_end=2.0, d1_on=1.0, sign_lag=lag))
    for col, name in ((1, "x1"), (3, "u"), (5, "v")):
        np.testing.assert_allclose(res[name], ref[:, col], rtol=0, atol=1e-9, err_msg=name)
    if lag > 1:  # the lag is really used: it differs from tau = Ts
        ref1 = np.array(simulate_reference("dobtsmc", dt=1e-3, t_end=2.0, d1_on=1.0, sign_lag=1))
        assert np.abs(ref1[:, 5] - res["v"]).max() > 1.0


def test_exact_sign_agrees_with_itself_and_remark3_mostly():
    sc = load_scenario("numerical", ["sim.t_end=10"])
    assert compute_metrics(simulate(sc.replace(["controller.sign=exact"]), "dobtsmc"))["sign_agreement"] == 1.0
    agree = compute_metrics(simulate(sc, "dobtsmc"))["sign_agreement"]
    assert 0.3 < agree < 1.0  # Remark 3's sign is that of sigma one sample ago: mostly, not always


def test_matched_observer_estimates_d2_with_second_order_accuracy():
    # Eq. (32) on x2' = f + g u + d2, d2 = sin 2t (known).  It is the same observer code as
    # eq. (15) on the mismatched channel, integrated the same way (RK4 in the plant's stages,
    # fed the measured x2 and an input held over the sample), whose error falls as Ts^2
    # (slope 2.003, tests/report/test_numerical.py); the input it gets, f + g u, is held like u, and
    # in regulation changes within a sample only through x (near 0), so the order is kept.
    errs, dts = [], [2e-3, 1e-3, 5e-4, 2.5e-4]
    for dt in dts:
        sc = load_scenario(
            "numerical", [f"sim.dt={dt}", "sim.t_end=6", "controller.sign=observer", "metrics.window=[3.0, 4.9]"]
        )
        m = compute_metrics(simulate(sc, "dobtsmc"))
        errs.append(max(abs(v) for v in m["dn_error_band"]))
    slope = np.polyfit(np.log(dts), np.log(errs), 1)[0]
    print(f"eq. (32) d2 error {errs}, log-log slope {slope:.2f}")
    assert 1.7 < slope < 2.3
    assert errs[-1] < 1e-5


def test_observer_sign_and_compensation_regulate():
    sc = load_scenario("numerical", ["controller.sign=observer"])
    m = compute_metrics(simulate(sc, "dobtsmc"))
    assert max(abs(v) for v in m["x1_band"]) < 1e-6
    mc = compute_metrics(simulate(sc.replace(["controller.compensate_matched=true", "controller.gain=0.5"]), "dobtsmc"))
    assert max(abs(v) for v in mc["x1_band"]) < 1e-6  # gain 0.5 < rho2 + T phi2 = 2.1 holds with compensation


def test_delay_quantum_and_limit():
    sc = load_scenario("numerical")  # window [10, 20] s, after the d1 switch-on at 5 s
    base = simulate(sc, "dobtsmc")
    same = simulate(sc.replace(["sim.delay=0", "noise.quantum=[0.0, 0.0]", "plant.u_limit=0.0"]), "dobtsmc")
    assert np.array_equal(base.data, same.data)
    late = simulate(sc.replace(["sim.delay=1"]), "dobtsmc")
    assert not np.array_equal(base["x1"], late["x1"]) and np.all(np.isfinite(late["x1"]))
    q = 1e-3
    coarse = compute_metrics(simulate(sc.replace([f"noise.quantum=[{q}, {q}]"]), "dobtsmc"))
    fine = compute_metrics(base)
    assert max(abs(v) for v in coarse["x1_band"]) > max(abs(v) for v in fine["x1_band"])
    lim = 1.5  # below the transient's |u| (1.72 at t = 0); the regulated loop needs more once d1 is on
    sat = simulate(sc.replace([f"plant.u_limit={lim}", "sim.t_end=4"]), "dobtsmc")
    assert np.abs(sat["u"]).max() <= lim
    u, un, v = sat["u"], sat["un"], sat["v"]
    held = ((u[:-1] >= lim) & (v[:-1] > 0)) | ((u[:-1] <= -lim) & (v[:-1] < 0))  # g = 1 > 0
    assert held.any() and np.array_equal(un[1:][held], un[:-1][held])  # the filter does not wind up


@pytest.mark.parametrize(
    "item,key",
    [
        ("controller.sign_lag=0", "controller.sign_lag"),
        ("controller.sign_lag=2.5", "controller.sign_lag"),
        ("controller.sign=velocity", "controller.sign"),
        ("observer.dob2.lambda=[1.0, 2.0]", "observer.dob2.lambda"),
        ("sim.delay=-1", "sim.delay"),
        ("noise.quantum=[-1.0, 0.0]", "noise.quantum"),
        ("plant.u_limit=-2", "plant.u_limit"),
        ("controller.compensate_matched=1", "controller.compensate_matched"),
    ],
)
def test_bad_sensing_values_exit_2_naming_the_key(item, key, capsys):
    assert main(["show", "numerical", "--set", item]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and key in err[0]


def test_remark3_lag_state_layout_is_not_compiled_in():
    from dobtsmc.controllers.kernel import kernel_source

    a = load_scenario("numerical", ["controller.sign_lag=1"]).spec("dobtsmc")
    b = load_scenario("numerical", ["controller.sign_lag=64"]).spec("dobtsmc")
    assert a.layout != b.layout and a.layout.constants()["S_SIZE"] + 63 == b.layout.constants()["S_SIZE"]
    plant = load_scenario("numerical").plant
    assert kernel_source(a.layout, plant) == kernel_source(b.layout, plant)
    assert math.isfinite(
        compute_metrics(simulate(load_scenario("numerical", ["controller.sign_lag=64", "sim.t_end=2"]), "dobtsmc"))[
            "u_peak"
        ]
    )
