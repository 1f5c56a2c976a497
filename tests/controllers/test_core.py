"""Building blocks: sgn, exponent rules, the observer, equivalence of implementations."""

import where  # tests/where.py: the tests folder and the repository
import math
from fractions import Fraction

import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario, simulate
from dobtsmc._math import sgn, spow
from dobtsmc.controllers.discrete import DiscreteController
from dobtsmc.controllers.spec import alpha_eq37, hurwitz_ok
from dobtsmc.observers import differentiate

from reference_n2 import simulate_reference


def test_sgn_zero_and_nan():
    assert sgn(0.0) == 0.0 and sgn(-0.0) == 0.0
    assert sgn(2.5) == 1.0 and sgn(-1e-300) == -1.0
    # NaN compares false both ways: sgn(NaN) = 0, so a NaN never flips a switching term;
    # the engine stops on it instead (test_cli.test_divergence_is_reported).
    assert sgn(math.nan) == 0.0
    assert spow(0.0, 0.0) == 0.0  # |0|^0 sgn(0) = 0, the last observer line of eq. (15)
    assert spow(-8.0, 1 / 3) == pytest.approx(-2.0)
    assert spow(-3.0, 1.0) == -3.0


def test_alpha_rules_against_hand_values():
    # eq. (8), n = 2, alpha2 = 3/5: alpha1 = (3/5) / (2 - 3/5) = 3/7 (the paper's 3/7, 3/5)
    assert alpha_eq37(Fraction(3, 5), 2) == [Fraction(3, 7), Fraction(3, 5)]
    # eq. (37), n = 3, alpha = 1/3: alpha2 = (1/3)(1)/(2 - 1/3) = 1/5,
    # alpha1 = (1/5)(1/3)/(2/3 - 1/5) = 1/7 -- the reverse of the printed 1/3, 1/5, 1/7
    assert alpha_eq37(Fraction(1, 3), 3) == [Fraction(1, 7), Fraction(1, 5), Fraction(1, 3)]
    assert alpha_eq37(0.6, 2) == pytest.approx([3 / 7, 0.6])


def test_hurwitz():
    assert hurwitz_ok([5.0, 5.0])  # p^2 + 5p + 5
    assert hurwitz_ok([315.6, 500.0, 270.0])  # the EHA's p^3 + 270 p^2 + 500 p + 315.6
    assert not hurwitz_ok([5.0, -1.0])
    assert not hurwitz_ok([10.0, 1.0, 1.0])  # p^3 + p^2 + p + 10: 1*1 < 10, unstable


def test_differentiator_converges_on_a_sine():
    # eq. (15) as a plain differentiator (x_{i+1} = 0): z2 -> f', z3 -> f''.
    errs = []
    for dt in (2e-3, 1e-3, 5e-4):
        t = np.arange(0.0, 10.0, dt)
        z = differentiate(np.sin(t), dt, L=1.0, lam=[6, 11, 6], mu=[1, 1, 1])
        m = t > 5
        errs.append(np.abs(z[m, 1] - np.cos(t[m])).max())
    assert errs[-1] < 1e-3
    assert errs[0] > errs[1] > errs[2]  # accuracy improves as the step shrinks


@pytest.mark.parametrize("integral", ["sample", "rk4"])
@pytest.mark.parametrize("kind", ["tsmc", "esosmc", "dobtsmc"])
def test_nth_order_code_with_n2_equals_independent_second_order(kind, integral):
    # The package runs every controller through the nth-order surface (eq. 36); with
    # n = 2 it must reproduce a direct transcription of eqs. (3)-(8), (15), (19)-(23),
    # (39)-(40).  The switch-on at 1 s exercises the observer within 2 s of run.
    sc = load_scenario("numerical", ["sim.dt=1e-3", "sim.t_end=2", "disturbance.d1_on=1.0", f"sim.integral={integral}"])
    res = simulate(sc, kind)
    ref = np.array(simulate_reference(kind, dt=1e-3, t_end=2.0, d1_on=1.0, integral=integral))
    np.testing.assert_allclose(res.t, ref[:, 0], rtol=0, atol=1e-12)
    for col, name in ((1, "x1"), (2, "x2"), (3, "u"), (4, "un"), (5, "v")):
        # only rounding separates the two (different operation order): 1e-9 absolute
        np.testing.assert_allclose(res[name], ref[:, col], rtol=0, atol=1e-9, err_msg=name)


def test_step_api_equals_engine_discrete_mode():
    # One piece of code per idea: the embedded controller and the simulator's discrete
    # observer mode run the same functions, so they must agree to the last bit.
    sc = load_scenario("numerical", ["sim.t_end=7"])
    for kind in ("tsmc", "esosmc", "dobtsmc"):
        res = simulate(sc, kind, observer="discrete")
        ctl = DiscreteController(sc, kind)
        ys = np.stack([res["x1"], res["x2"]], 1)
        u = np.array([ctl.step(t, y) for t, y in zip(res.t, ys)])
        assert np.array_equal(u, res["u"]), kind


def test_user_plant_file_compiles_like_the_builtin():
    # tests/data/myplant.py is eq. (38) written as a user would: same numbers as the built-in.
    import os

    here = where.TESTS
    user = load_scenario(os.path.join(here, "data", "myplant.toml"))
    builtin = load_scenario("numerical", ["sim.t_end=6"])
    a = simulate(user, "dobtsmc")
    b = simulate(builtin, "dobtsmc")
    assert np.array_equal(a.data, b.data)


@pytest.mark.parametrize(
    "sets",
    [
        ["noise.level=[0.01, 0.02]", "sim.delay=2", "sim.record_every=3", "noise.quantum=[0.001, 0.0]"],
        ["sim.observer=discrete", "sim.substeps=3"],
        ["sim.integral=rk4"],
    ],
)
def test_a_run_in_pieces_is_the_run_in_one_piece(monkeypatch, sets):
    # Ctrl-C needs the compiled loop to return to Python now and then (sim.engine.run_in_chunks):
    # any piece size, even one that does not divide the run or record_every, gives the same bits.
    from dobtsmc.sim import engine

    sc = load_scenario("numerical", ["sim.t_end=0.5"] + sets)
    whole = simulate(sc, "dobtsmc")
    for chunk in (1, 7, 1000):
        monkeypatch.setattr(engine, "CHUNK_SUBSTEPS", chunk * int(sc.data["sim"]["substeps"]))
        assert np.array_equal(simulate(sc, "dobtsmc").data, whole.data, equal_nan=True), chunk


RICH = [
    "disturbance.d1=0.3*sin(2*t) - cos(t)**2 + 0.1*tanh(x1) + 0.05*atan2(x2, 1.5) + min(0.2, abs(x1), 0.5*t)"
    " - 0.01*floor(3*t) % 2",
    "disturbance.d2=sqrt(1 + t)*exp(-0.1*t) + log(2 + x1*x1) - max(sign(x2), -0.5, ceil(t)/10) + pi*e*0.01"
    " - -x2*0.001 + asin(0.5*sin(t)) + acos(0.2) + atan(x1) + sinh(0.1*x2) + cosh(0.1) + tan(0.1*t)",
    "disturbance.d1_on=0.5",
    "disturbance.d2_on=0.25",
    "sim.t_end=1.5",
]


def test_interpreted_expressions_equal_compiled_ones_bit_for_bit(monkeypatch):
    # A structure of expressions that no built-in scenario has is read by expr.vm (no compile);
    # forced to compiled text it must give the same bits (every function, min/max of three, floor, %).
    sc = load_scenario("numerical", RICH)
    monkeypatch.setenv("DOBTSMC_EXPRESSIONS", "interpreted")
    vm = simulate(sc, "dobtsmc")
    monkeypatch.setenv("DOBTSMC_EXPRESSIONS", "compiled")
    text = simulate(sc, "dobtsmc")
    assert np.array_equal(vm.data, text.data) and np.all(np.isfinite(vm.data))
    assert np.any(vm["d1"] != 0.0) and np.all(vm["d1"][vm.t < 0.5] == 0.0)  # switched on at 0.5 s
    monkeypatch.setenv("DOBTSMC_EXPRESSIONS", "fast")
    with pytest.raises(ConfigError, match="DOBTSMC_EXPRESSIONS"):
        simulate(sc, "dobtsmc")


def test_sim_expressions_chooses_the_way_and_the_environment_wins(monkeypatch):
    # sim.expressions = "compiled" compiles a structure no built-in scenario has into the loop (the engine's own
    # source holds no call of the machine), "interpreted" reads even a built-in one with the machine; the same bits
    from dobtsmc.sim.codegen import compiled_text, load_engine
    from dobtsmc.sim.plan import run_plan

    monkeypatch.delenv("DOBTSMC_EXPRESSIONS", raising=False)
    auto, comp = load_scenario("numerical", RICH), load_scenario("numerical", RICH + ["sim.expressions=compiled"])
    assert not compiled_text(auto) and compiled_text(comp) and compiled_text(run_plan(comp, "dobtsmc"))
    assert compiled_text(load_scenario("numerical")) and not compiled_text(
        load_scenario("numerical", ["sim.expressions=interpreted"])
    )
    layout = comp.spec("dobtsmc").layout
    assert "vm_disturbances" in open(load_engine(auto, layout)[0].__file__).read()
    assert "vm_disturbances" not in open(load_engine(comp, layout)[0].__file__).read()
    assert np.array_equal(simulate(auto, "dobtsmc").data, simulate(comp, "dobtsmc").data)
    monkeypatch.setenv("DOBTSMC_EXPRESSIONS", "interpreted")
    assert not compiled_text(comp)
    with pytest.raises(ConfigError, match="sim.expressions"):
        load_scenario("numerical", ["sim.expressions=fast"])


def test_cancel_stops_a_run_between_pieces():
    import threading
    import time

    sc = load_scenario("numerical", ["sim.t_end=2000", "sim.record_every=1000"])  # ~1 min of compiled loop
    simulate(load_scenario("numerical", ["sim.t_end=0.01"]), "dobtsmc")  # compiled (or loaded) before timing
    cancel = threading.Event()
    threading.Timer(0.3, cancel.set).start()
    t0 = time.perf_counter()
    with pytest.raises(KeyboardInterrupt):
        simulate(sc, "dobtsmc", cancel=cancel)
    assert time.perf_counter() - t0 < 0.3 + 0.5


def test_determinism_under_a_seed():
    sets = ["noise.level=[0.01, 0.01]", "sim.t_end=3", "noise.seed=7"]
    a = simulate(load_scenario("numerical", sets), "dobtsmc")
    b = simulate(load_scenario("numerical", sets), "dobtsmc")
    c = simulate(load_scenario("numerical", sets[:-1] + ["noise.seed=8"]), "dobtsmc")
    assert np.array_equal(a.data, b.data)
    assert not np.array_equal(a["x1"], c["x1"])


def test_noise_variance_reading():
    # noise.kind = "variance" reads level as sigma^2 (Fig. 6: variance 5e-3).
    from dobtsmc.sim.engine import make_noise

    sc = load_scenario("numerical", ["noise.level=[5e-3, 0.0]", "noise.kind=variance", "sim.t_end=20"])
    nz = make_noise(sc)
    assert np.std(nz[:, 0]) == pytest.approx(math.sqrt(5e-3), rel=0.01)  # 200k samples: ~0.2 % sd
    assert np.all(nz[:, 1] == 0.0)


def test_csv_and_netcdf_roundtrip(tmp_path):
    res = simulate(load_scenario("numerical", ["sim.t_end=0.5"]), "dobtsmc")
    p = tmp_path / "r.csv"
    res.to_csv(p)
    header = p.read_text().splitlines()[0].split(",")
    assert header == ["t"] + list(res.names)
    back = type(res).from_csv(p)
    assert np.array_equal(back.data, res.data)  # shortest round-trip float text
    import h5netcdf

    q = tmp_path / "r.nc"
    res.to_netcdf(q)
    with h5netcdf.File(q, "r") as f:
        assert np.array_equal(f["x1"][:], res["x1"])
        assert np.array_equal(f["time"][:], res.t)
