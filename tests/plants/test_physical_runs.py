"""A physical plant file run end to end (plant.model = "physical"), checked against independent references.

References: the built-in EHA (plants/eha.py, hand-written), the DC motor's hand-derived canonical file
(docs/examples/dc_motor_canonical.py), and hand formulas of the chain state and of the lumped disturbances
evaluated here on the recorded physical states (nothing of the derivation is used to compute them).
"""

import os

import numpy as np
import pytest
from physical_common import EXAMPLES

from dobtsmc import load_scenario, simulate

CONTROLLERS = ("tsmc", "esosmc", "dobtsmc")
EHA_TOML = os.path.join(EXAMPLES, "eha_physical.toml")
DC_TOML = os.path.join(EXAMPLES, "dc_motor.toml")
MAGLEV_TOML = os.path.join(EXAMPLES, "maglev.toml")
DC = dict(J=2e-4, b=1e-4, Kt=0.05, Ke=0.05, R=1.2, L=1e-3)  # dc_motor.py's defaults


# ------------------------------------------------------------------ the EHA written as physics = the built-in EHA


@pytest.fixture(scope="module")
def eha_pair():
    """The paper's 30 s run of each controller, nominal = true plant and no noise: built in and from eha_physical.py."""
    sets = ["plant.variation=nominal", "noise.level=[0, 0, 0, 0]"]
    built, phys = load_scenario("eha", sets), load_scenario(EHA_TOML, sets)
    return {c: (simulate(built, c), simulate(phys, c)) for c in CONTROLLERS}


@pytest.mark.parametrize("controller", CONTROLLERS)
def test_eha_physical_reproduces_the_builtin_eha(eha_pair, controller):
    """The bar of 1e-9 m: both integrate eqs. (42)-(45) by RK4 from the same state with the same law; they differ
    only in the order of the floating-point operations of the generated module (SymPy's) and plants/eha.py."""
    a, b = eha_pair[controller]
    assert a.t.size == b.t.size == 30001
    assert np.max(np.abs(a["x1"] - b["x1"])) <= 1e-9
    for s in ("x", "xdot"):
        assert np.max(np.abs(a[f"plant_{s}"] - b[f"plant_{s}"])) <= 1e-9
    assert np.max(np.abs(a["plant_P1"] - b["plant_P1"])) <= 1e-9 * 150e5


def test_eha_physical_tsmc_rests_on_the_end_stop_as_the_builtin(eha_pair):
    """TSMC runs into the stroke's end stop from t = 1.54 s: the file's LIMITS give the same contacts, sample for sample."""
    a, b = eha_pair["tsmc"]
    on_a, on_b = np.abs(a["x1"]) >= 0.15, np.abs(b["x1"]) >= 0.15
    assert np.array_equal(on_a, on_b) and on_a.sum() > 5000
    first = a.t[np.flatnonzero(on_a)[0]]
    assert 1.53 <= first <= 1.55
    assert np.all(a["x2"][on_a] * np.sign(a["x1"][on_a]) <= 0.0)  # resting: no rate into the stop


def test_eha_physical_records_the_builtin_columns(eha_pair):
    a, b = eha_pair["dobtsmc"]
    assert a.names == b.names  # plant_x .. plant_P2, x1..x3, d_x1, d1, d2 (LABELS), d1_hat, z1_ch2, ...
    assert a.units == b.units or {k: a.units[k] for k in b.units} == b.units


# ------------------------------------------------------------------ the DC motor: physics against its hand-derived chain form


def _dc_canonical(t_end, disturbed=True):
    """The DC motor's hand-derived canonical file with the lumped disturbances of the issue's hand derivation for
    tau_load = 0.02 N m and v_off = 0.3 sin(0.5 t) V, both on from t = 0: d2 = -tau/J, d3 = Kt v/(J L) + b tau/J^2
    (``disturbed=False``: none in either)."""
    quiet = [] if disturbed else ['disturbance.tau_load="0"', 'disturbance.v_off="0"']
    phys = load_scenario(DC_TOML, ["disturbance.tau_load_on=0", f"sim.t_end={t_end}", *quiet])
    data = {
        "plant": {
            "model": "user",
            "file": os.path.join(EXAMPLES, "dc_motor_canonical.py"),
            "n": 3,
            "x0": [0.5, 0.0, 0.0],
            "mismatched_channels": [2],
        },
        "disturbance": {"d1": "0", "d2": "-0.02/J", "d3": "Kt*0.3*sin(0.5*t)/(J*L) + b*0.02/(J*J)", "d1_on": 0.0}
        if disturbed
        else {"d1": "0", "d2": "0", "d3": "0"},
        "controller": {k: phys.data["controller"][k] for k in ("c", "alpha", "T", "gain")},
        "observer": {"dob": {"L": phys.data["observer"]["dob"]["L"]}},
        "sim": {"t_end": t_end, "dt": phys.dt},
    }
    return phys, load_scenario(data)


@pytest.mark.parametrize(
    "controller,disturbed", [("tsmc", True), ("esosmc", True), ("tsmc", False), ("esosmc", False), ("dobtsmc", False)]
)
def test_dc_motor_physical_runs_as_its_hand_derived_canonical_file(controller, disturbed):
    """With a linear map RK4 in physical and in chain coordinates agree to round-off (RK4 is affine-covariant)."""
    phys, canon = _dc_canonical(3.0, disturbed)
    a, b = simulate(phys, controller), simulate(canon, controller)
    assert np.max(np.abs(a["x1"] - b["x1"])) <= 1e-9
    assert np.max(np.abs(a["plant_theta"] - b["x1"])) <= 1e-9


def test_dc_motor_physical_and_canonical_dobtsmc_under_disturbances_part_at_the_dob_s_gain():
    """Why DOBTSMC under the disturbances is not held to 1e-9 against the canonical file: the two integrate different
    (both correct) arithmetic, omega' = (Kt i - b omega - tau)/J against x2' = x3 + d2 = (Kt i - b omega)/J + (-tau/J),
    so x2 differs in its last bits (a few 1e-15 rad/s); the finite-time DOB on channel 2 (eqs. 34-35: |s|^(1/2) in its
    third line, sgn in its last) amplifies that near convergence, and the runs part at the level of the loop's
    chattering.  Checked: x2 and the plant agree to round-off until the DOB's states part, and x1 stays within 1e-6 rad."""
    phys, canon = _dc_canonical(3.0)
    a, b = simulate(phys, "dobtsmc"), simulate(canon, "dobtsmc")
    z = np.abs(a["z4_ch2"] - b["z4_ch2"]) > 1e-13 * np.max(np.abs(b["z4_ch2"]))
    first = int(np.argmax(z))
    assert z.any() and np.max(np.abs(a["x2"][:first] - b["x2"][:first])) <= 1e-13
    assert np.max(np.abs(a["x1"] - b["x1"])) <= 1e-6


def test_dc_motor_records_x3_of_the_physical_states():
    """x3 = (Kt i - b omega)/J of the recorded physical states, nominal parameters (the issue's hand derivation)."""
    res = simulate(load_scenario(DC_TOML, ["sim.t_end=3"]), "dobtsmc")
    J, b, Kt = DC["J"], DC["b"], DC["Kt"]
    x3 = (Kt * res["plant_i"] - b * res["plant_omega"]) / J
    np.testing.assert_allclose(res["x3"], x3, rtol=1e-12, atol=1e-12 * np.max(np.abs(x3)))
    assert np.array_equal(res["x1"], res["plant_theta"]) and np.array_equal(res["x2"], res["plant_omega"])
    units = {"plant_theta": "rad", "plant_omega": "rad/s", "plant_i": "A", "x3": "rad/s^2", "u": "V", "d3": "rad/s^3"}
    assert {k: res.units[k] for k in units} == units  # STATES' and INPUT's units, the chain's derived from them


def test_recorded_d3_is_the_lumped_disturbance_on_the_true_state_with_a_heavier_rotor():
    """+20 % J in the plant (the controller keeps the nominal J): the recorded d2, d3 are x2' - x3 and
    x3' - f_nom - g_nom u of the nominal map of the true state, computed here by hand from the recorded physical
    states with the true dynamics (J_true) and the nominal chain form (J_nom)."""
    sc = load_scenario(DC_TOML, ["plant.params.J=2.4e-4", "sim.t_end=3"])
    res = simulate(sc, "dobtsmc")
    Jn, Jt = DC["J"], 2.4e-4
    b, Kt, Ke, R, L = (DC[k] for k in ("b", "Kt", "Ke", "R", "L"))
    t, w, i, u = res.t, res["plant_omega"], res["plant_i"], res["u"]
    tau = np.where(t >= 2.0, 0.02, 0.0)
    v = 0.3 * np.sin(0.5 * t)
    wdot = (Kt * i - b * w - tau) / Jt  # the true plant
    idot = (u - R * i - Ke * w + v) / L
    x3 = (Kt * i - b * w) / Jn  # the nominal map
    x3dot = (Kt * idot - b * wdot) / Jn
    f = Kt * (-Ke * w - R * i) / (Jn * L) - b * x3 / Jn  # the nominal chain form
    g = Kt / (Jn * L)
    d3 = x3dot - f - g * u
    d2 = wdot - x3
    scale = np.max(np.abs(x3dot)) + np.max(np.abs(g * u))
    assert np.max(np.abs(res["d3"] - d3)) <= 1e-9 * scale
    assert np.max(np.abs(res["d2"] - d2)) <= 1e-9 * np.max(np.abs(wdot))
    assert np.max(np.abs(d2[t > 0.1])) > 1.0  # the mismatch is there: not a trivially zero check


def test_disturbance_expressions_read_physical_states_and_true_parameters():
    """tau_load named by the true J (a Monte Carlo over J moves it) and a physical state: the recorded d2 is -tau/J_true
    plus the mismatch, as by hand."""
    sets = ['disturbance.tau_load="0.5*J*(1 + omega)"', "disturbance.tau_load_on=0", "plant.params.J=2.4e-4"]
    res = simulate(load_scenario(DC_TOML, sets + ["sim.t_end=1"]), "tsmc")
    Jn, Jt, b, Kt = DC["J"], 2.4e-4, DC["b"], DC["Kt"]
    w, i = res["plant_omega"], res["plant_i"]
    d2 = (Kt * i - b * w - 0.5 * Jt * (1 + w)) / Jt - (Kt * i - b * w) / Jn
    assert np.max(np.abs(res["d2"] - d2)) <= 1e-9 * (1 + np.max(np.abs(d2)))


def test_a_random_draw_of_j_moves_the_simulated_physics_and_the_disturbance_that_names_j():
    """plant.variation = "random" over J (a Monte Carlo's draw): the plant integrates omega' with the drawn J (the
    recorded omega's rate is the true physics', far from the nominal J's), and tau_load = 0.5 J names the drawn J, so
    the recorded d2 is -0.5 + the mismatch, computed here by hand."""
    sets = ["plant.variation=random", 'plant.variance.J="20%"', 'disturbance.tau_load="0.5*J"']
    sets += ["disturbance.tau_load_on=0", "sim.t_end=1"]
    Jn, b, Kt = DC["J"], DC["b"], DC["Kt"]
    drawn = []
    for seed in (1, 2):
        sc = load_scenario(DC_TOML, [*sets, f"plant.variation_seed={seed}"])
        Jt = float(sc.p[0])
        drawn.append(Jt)
        assert float(sc.pn[0]) == Jn and 0.0 < abs(Jt / Jn - 1.0) <= 0.2
        res = simulate(sc, "tsmc")
        t, w, i = res.t, res["plant_omega"], res["plant_i"]
        wdot = (Kt * i - b * w - 0.5 * Jt) / Jt
        d2 = wdot - (Kt * i - b * w) / Jn
        assert np.max(np.abs(res["d2"] - d2)) <= 1e-9 * np.max(np.abs(d2))
        # the integrated rate (central differences, O(dt^2)) follows the drawn J, not the nominal one
        fd = np.gradient(w, t)[1:-1]
        true_err = np.max(np.abs(fd - wdot[1:-1]))
        nominal_err = np.max(np.abs(fd - ((Kt * i - b * w - 0.5 * Jt) / Jn)[1:-1]))
        assert true_err < 0.05 * nominal_err, (true_err, nominal_err)  # measured: 0.014
    assert drawn[0] != drawn[1]


def test_noise_of_an_unmeasured_state_is_not_used():
    """Measuring the angle alone, noise.level and noise.quantum keep one entry per state; the unmeasured entries change
    nothing, bit for bit (the measured one does)."""
    base = ['sensors.measured=["theta"]', "sim.t_end=0.5", "disturbance.tau_load_on=0.2"]
    quiet = simulate(load_scenario(DC_TOML, [*base, "noise.level=[1e-5, 0, 0]"]), "dobtsmc")
    loud = ["noise.level=[1e-5, 5.0, 5.0]", "noise.quantum=[0, 0.1, 0.1]"]
    other = simulate(load_scenario(DC_TOML, [*base, *loud]), "dobtsmc")
    clean = simulate(load_scenario(DC_TOML, [*base, "noise.level=[0, 0, 0]"]), "dobtsmc")
    assert quiet.names == other.names
    assert all(np.array_equal(quiet[n], other[n], equal_nan=True) for n in quiet.names)
    assert not np.array_equal(quiet["u"], clean["u"])


# ------------------------------------------------------------------ the maglev: a nonlinear map


def test_maglev_records_the_hand_chain_states_and_holds_the_gap():
    """x3 = g0 - (k/m) i^2 / x^2 of the recorded physical states (nominal parameters); the ball is held at 10 mm."""
    sc = load_scenario(MAGLEV_TOML)
    m, k, g0 = 0.05, 1e-4, 9.81
    for c in CONTROLLERS:
        res = simulate(sc, c)
        x, i = res["plant_x"], res["plant_i"]
        x3 = g0 - (k / m) * i**2 / x**2
        np.testing.assert_allclose(res["x3"], x3, rtol=1e-12, atol=1e-12 * g0)
        assert np.array_equal(res["x1"], x) and np.array_equal(res["x2"], res["plant_xdot"])
        assert np.max(np.abs(res["x1"][res.t > 1.5] - 0.01)) < 1e-4, c


def test_maglev_reaching_zero_current_stops_the_run_as_singular():
    """Asked to drop 18 mm at once, TSMC drives the current through 0: g = -2 k i/(m L x^2) = 0 there."""
    from dobtsmc.errors import SimulationDiverged, SimulationSingular

    sets = ['reference.r="0.028"', "controller.c=[8000.0, 1200.0, 60.0]", "controller.gain=50.0"]
    sets += ["controller.alpha=[0.3333333333333333, 0.42857142857142855, 0.6]"]
    sc = load_scenario(MAGLEV_TOML, sets)
    with pytest.raises(SimulationSingular) as err:
        simulate(sc, "tsmc")
    assert isinstance(err.value, SimulationDiverged) and 0.0 < err.value.t < 0.1
    assert "singular" in str(err.value)


# ------------------------------------------------------------------ sensors by physical names


def test_sensors_name_physical_signals_and_the_estimator_runs_through_the_map():
    """The DC motor measured by its angle alone: the Kalman estimator estimates x2, x3 through the map's Jacobian."""
    sc = load_scenario(DC_TOML, ['sensors.measured=["theta"]', "disturbance.tau_load_on=0", "sim.t_end=3"])
    spec = sc.spec("dobtsmc")
    assert spec.kalman and spec.kf_meas == (0,)
    res = simulate(sc, "dobtsmc")
    assert np.max(np.abs(res["x1"][res.t > 2.5])) < 1e-3
    J, b, Kt = DC["J"], DC["b"], DC["Kt"]
    np.testing.assert_allclose(res["x3"], (Kt * res["plant_i"] - b * res["plant_omega"]) / J, rtol=1e-12, atol=1e-9)


def test_noise_and_quantum_take_one_entry_per_state():
    from dobtsmc.errors import ConfigError

    with pytest.raises(ConfigError, match="noise.level"):
        load_scenario(DC_TOML, ["noise.level=[0.1, 0]"])
