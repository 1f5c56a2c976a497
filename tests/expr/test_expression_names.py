"""A disturbance expression names what its plant gives: t, the states, the held input u and the
parameters (their true values), through the name space the plant hands the expression package.

The recorded lumped disturbance is checked against a hand formula of the recorded signals: with the
nominal model equal to the plant, ``d2 = -4.8 u / (L C)`` itself; with a different true ``C``, the
formula's true-C value plus the model mismatch ``f - f_nom + (g - g_nom) u`` written out here, so
the test fails if the loop passed the nominal parameters, the unheld u, or nothing.
"""

import numpy as np
import pytest

from dobtsmc import load_scenario, simulate
from dobtsmc.errors import ConfigError
from dobtsmc.expr import Names, Symbol, compile_expression, value_at
from dobtsmc.expr.names import canonical_names

# a second-order plant in canonical form (eq. 33), a converter's voltage loop scaled to order 1
PLANT = """
def f(x, t, L=1.0, C=0.5, R=2.0):
    return -x[0] / (L * C) - x[1] / (R * C)


def g(x, t, L=1.0, C=0.5, Vin=2.0):
    return Vin / (L * C)
"""


def _scenario(tmp_path, *sets):
    (tmp_path / "conv.py").write_text(PLANT)
    data = {"plant": {"model": "user", "file": str(tmp_path / "conv.py"), "n": 2, "x0": [0.2, 0.0]}}
    return load_scenario(data, ["sim.t_end=3", "disturbance.d1=0", 'disturbance.d2="-4.8*u/(L*C)"', *sets])


def _params(sc):
    return dict(zip(sc.plant.param_names, sc.p)), dict(zip(sc.plant.param_names, sc.pn))


def test_a_disturbance_of_u_and_the_parameters_runs_and_is_recorded(tmp_path):
    sc = _scenario(tmp_path)
    res = simulate(sc, "dobtsmc")
    p, _ = _params(sc)
    want = -4.8 * res["u"] / (p["L"] * p["C"])
    scale = np.max(np.abs(res["u"])) * p["Vin"] / (p["L"] * p["C"]) + np.max(np.abs(res["x1"])) / (p["L"] * p["C"])
    assert np.max(np.abs(want)) > 0.1  # the disturbance acts
    assert np.allclose(res["d2"], want, rtol=0, atol=1e-12 * scale)


def test_the_parameters_are_the_true_plants(tmp_path):
    """A true C of 0.6 against the nominal 0.5: the expression reads the true one (a Monte Carlo moves it)."""
    sc = _scenario(tmp_path, "plant.params.C=0.6")
    res = simulate(sc, "dobtsmc")
    p, pn = _params(sc)
    assert p["C"] == 0.6 and pn["C"] == 0.5
    x1, x2, u = res["x1"], res["x2"], res["u"]

    def fg(q):
        return -x1 / (q["L"] * q["C"]) - x2 / (q["R"] * q["C"]), q["Vin"] / (q["L"] * q["C"])

    (f, g), (fn, gn) = fg(p), fg(pn)
    want = -4.8 * u / (p["L"] * p["C"]) + (f - fn) + (g - gn) * u  # the lumped d2 on the true state
    assert np.allclose(res["d2"], want, rtol=1e-9, atol=1e-9)


def test_interpreted_and_compiled_forms_agree_on_u_and_parameters(tmp_path, monkeypatch):
    sc = _scenario(tmp_path, 'disturbance.d1="0.1*sin(t)*R + 0.01*u*x2"', "plant.params.R=2.5")
    runs = {}
    for mode in ("interpreted", "compiled"):
        monkeypatch.setenv("DOBTSMC_EXPRESSIONS", mode)
        runs[mode] = simulate(sc, "dobtsmc").data
    assert np.array_equal(runs["interpreted"], runs["compiled"]) and np.all(np.isfinite(runs["compiled"]))


def test_only_a_canonical_plant_offers_u_and_its_parameters():
    eha = load_scenario("eha").plant.expression_names()
    assert eha.names == ("t", "x1", "x2", "x3")
    numerical = load_scenario("numerical").plant.expression_names()
    assert numerical.names == ("t", "x1", "x2", "u")
    with pytest.raises(ConfigError) as err:
        load_scenario("eha", ['disturbance.delta2="u*t"'])
    msg = str(err.value)
    assert msg.startswith("disturbance.delta2 = 'u*t': name 'u' is not allowed") and "t, x1, x2, x3 and" in msg


@pytest.mark.parametrize(
    "text,words",
    [
        ("vin*u", ["name 'vin' is not allowed (did you mean 'Vin'?)", "on numbers, t, x1, x2, u, L, C, R, Vin and"]),
        ("x_2 + t", ["name 'x_2' is not allowed (did you mean 'x2'?)"]),
        ("sine(t)", ["sine() is not allowed (did you mean 'sin'?)"]),
    ],
)
def test_an_unknown_name_is_one_line_with_a_suggestion_and_the_names(tmp_path, text, words):
    with pytest.raises(ConfigError) as err:
        _scenario(tmp_path, f'disturbance.d1="{text}"')
    assert all(w in str(err.value) for w in words) and "\n" not in str(err.value), str(err.value)


def test_a_reference_stays_a_function_of_t(tmp_path):
    with pytest.raises(ConfigError) as err:
        _scenario(tmp_path, 'reference.r="0.1*u + sin(t)"')
    assert err.value.key == "reference.r" and "name 'u' is not allowed" in str(err.value)
    with pytest.raises(ConfigError, match="name 'C' is not allowed"):
        _scenario(tmp_path, 'reference.r="C*sin(t)"')


def test_a_name_two_bindings_claim_is_refused_where_it_is_used():
    names = canonical_names(2, ("u", "e", "k"), with_input=True)
    assert names.names == ("t", "x1", "x2", "k")  # u and e are ambiguous, left out
    assert compile_expression("disturbance.d1", "k*x1 + pi", names=names) == "((p[2] * xc[0]) + 3.141592653589793)"
    for text, what in (("u*t", "the input u and the plant parameter u"), ("e", "the constant e and")):
        with pytest.raises(ConfigError, match="ambiguous") as err:
            compile_expression("disturbance.d1", text, names=names)
        assert what in str(err.value)


def test_a_name_space_is_data_the_caller_gives():
    """A physical state by name (the physical-plant form) is one more Symbol: every form reads it."""
    names = Names.of([Symbol("t", "t"), Symbol("theta", "xp", 0), Symbol("J", "p", 1)])
    assert compile_expression("disturbance.tau", "0.02*theta/J", names=names, consts=[]) == "((dc[0] * xp[0]) / p[1])"
    assert value_at("0.02*theta/J", 1.0, names=names, xp=[2.0], p=[9.0, 4.0]) == 0.02 * 2.0 / 4.0
    assert value_at("0.02*theta/J", 1.0, names=names) is None  # no value for theta: unknown
    with pytest.raises(ValueError, match="source"):
        Symbol("q", "qq")


def test_expressions_of_time_u_and_parameters_reused_within_a_sample_give_the_machines_bits(tmp_path, monkeypatch):
    """Compiled text that reads no state lets RK4's third stage reuse the second's disturbances (same time, u
    held); the stack machine computes them at every stage: the records are the same bits."""
    sc = _scenario(tmp_path, 'disturbance.d1="0.1*sin(3*t)*R + 0.01*u"')
    runs = {}
    for mode in ("interpreted", "compiled"):
        monkeypatch.setenv("DOBTSMC_EXPRESSIONS", mode)
        runs[mode] = simulate(sc, "dobtsmc").data
    assert np.array_equal(runs["interpreted"], runs["compiled"]) and np.all(np.isfinite(runs["compiled"]))


def test_a_body_that_reads_a_state_is_not_reused_within_a_sample():
    """The loop reuses a stage's disturbances only when the compiled body reads neither state array."""
    from dobtsmc.sim.codegen import engine_source

    plant = load_scenario("numerical").plant
    flag = {}
    for name, body in {"t": "    w[0] = t", "xc": "    w[0] = xc[0]", "xp": "    w[0] = xp[1] * u"}.items():
        flag[name] = "\nD_TIME_ONLY = True\n" in engine_source("dobtsmc.controllers.core", plant, body)
    assert flag == {"t": True, "xc": False, "xp": False}
    assert "\nD_TIME_ONLY = False\n" in engine_source("dobtsmc.controllers.core", plant, None)
