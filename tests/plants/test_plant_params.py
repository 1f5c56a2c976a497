"""A plant's named parameters: declared by the plant, nominal model apart from the simulated plant,
variation for any plant, names and units, and the compiled plant's safety (stale
compiled files, out-of-range indices, ``variation_signs``)."""

import where  # tests/where.py: the tests folder and the repository
import json
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest

from dobtsmc import load_scenario
from dobtsmc.errors import ConfigError
from dobtsmc.plants import eha
from dobtsmc.plants.registry import declared_params

DATA = os.path.join(where.TESTS, "data")
ARM = os.path.join(DATA, "arm.toml")


def _cli(*args, cwd=None):
    env = dict(os.environ)
    return subprocess.run(
        [sys.executable, "-m", "dobtsmc.cli", *args], capture_output=True, text=True, env=env, cwd=cwd
    )


def _one_line(err):
    lines = [ln for ln in err.strip().splitlines() if ln.strip()]
    return len(lines) == 1 and lines[0].startswith("dobtsmc: error:")


def _plant(tmp_path, body, name="p.py"):
    (tmp_path / name).write_text(body)
    (tmp_path / "p.toml").write_text(f'[plant]\nmodel = "user"\nfile = "{name}"\nx0 = [0.5, 0.0]\n')
    return str(tmp_path / "p.toml")


# ----------------------------------------------------------------------------- declaration
def test_parameters_are_the_keyword_defaults_in_a_fixed_order():
    params, fp, gp = declared_params(os.path.join(DATA, "arm.py"))
    assert [(q.name, q.value) for q in params] == [("m", 0.5), ("l", 0.5), ("b", 0.1)]  # f's, then g's new ones
    assert fp == ("m", "l", "b") and gp == ("m", "l")
    sc = load_scenario(ARM)
    assert [q.unit for q in sc.plant.params] == ["kg", "m", "N m s"]  # plant.param_units
    np.testing.assert_array_equal(sc.pn, [0.5, 0.5, 0.1])
    np.testing.assert_array_equal(sc.p, sc.pn)


def test_nominal_moves_both_params_only_the_plant():
    sc = load_scenario(ARM, ["plant.nominal.m=0.7"])
    assert sc.pn[0] == 0.7 and sc.p[0] == 0.7  # plant.params defaults to the nominal value
    sc = load_scenario(ARM, ["plant.params.m=0.6"])
    assert sc.pn[0] == 0.5 and sc.p[0] == 0.6  # a model mismatch
    sc = load_scenario(ARM, ["plant.params.m=0.6", "plant.nominal.m=0.7"])
    assert sc.pn[0] == 0.7 and sc.p[0] == 0.6


def test_eha_declares_table4_and_keeps_its_listed_default():
    sc = load_scenario("eha")
    assert sc.plant.param_names == eha.PARAM_NAMES
    np.testing.assert_array_equal(sc.pn, eha.NOMINAL)
    np.testing.assert_array_equal(sc.p, eha.NOMINAL + eha.VARIANCE)  # Table 4 as printed: every variance "+"
    signs = [1, -1, 0, 1, -1, 0, 0, 1, 0, 0, 0, 0, -1]
    sc = load_scenario("eha", ["plant.variation=signs", f"plant.variation_signs={signs}"])
    np.testing.assert_array_equal(sc.p, eha.NOMINAL + np.array(signs, dtype=float) * eha.VARIANCE)
    sc = load_scenario("eha", ["plant.params.m=10.0", "plant.variation=nominal"])
    assert sc.p[0] == 10.0 and sc.pn[0] == eha.NOMINAL[0]


def test_random_variation_of_a_user_plant_is_uniform_within_the_variance_in_the_declared_order():
    sets = ["plant.variation=random", "plant.variation_seed=11", 'plant.variance.m="10%"', "plant.variance.b=0.02"]
    sc = load_scenario(ARM, sets)
    draw = np.random.default_rng(11).uniform(-1.0, 1.0, size=3)  # one draw per parameter: m, l, b
    np.testing.assert_array_equal(sc.p, np.array([0.5, 0.5, 0.1]) + np.array([0.05, 0.0, 0.02]) * draw)
    ps = np.array([load_scenario(ARM, sets[:1] + [f"plant.variation_seed={s}"] + sets[2:]).p for s in range(200)])
    assert np.all(np.abs(ps[:, 0] - 0.5) <= 0.05) and np.all(ps[:, 1] == 0.5) and np.all(np.abs(ps[:, 2] - 0.1) <= 0.02)
    assert ps[:, 0].min() < 0.46 and ps[:, 0].max() > 0.54  # it does spread over the band
    listed = load_scenario(ARM, ["plant.variation=listed", 'plant.variance.l="10%"', "plant.params.l=0.4"])
    assert listed.p[1] == pytest.approx(0.44, rel=0, abs=1e-15) and listed.pn[1] == 0.5  # around plant.params


# ----------------------------------------------------------------------------- bad input: one line each
@pytest.mark.parametrize(
    "sets, key",
    [
        (["plant.params.mass=0.6"], "plant.params.mass"),
        (["plant.nominal.q=1"], "plant.nominal.q"),
        (["plant.variance.m=-0.1"], "plant.variance.m"),
        (['plant.variance.m="-5%"'], "plant.variance.m"),
        (['plant.variance.m="100%"'], "plant.variance.m"),
        (['plant.variance.m="ten%"'], "plant.variance.m"),
        (['plant.params.m="heavy"'], "plant.params.m"),
        (["plant.variation=sometimes"], "plant.variation"),
        (["plant.variation=signs", "plant.variation_signs=[1, 0]"], "plant.variation_signs"),
        (["plant.params.l=0"], "plant.f"),  # 9.81 / l: a ZeroDivisionError at x0
        (['plant.state_units=["rad"]'], "plant.state_units"),
    ],
)
def test_bad_parameter_input_is_refused_naming_the_key(sets, key):
    with pytest.raises(ConfigError) as e:
        load_scenario(ARM, sets)
    assert e.value.key == key
    text = str(e.value)
    if "mass" in key:
        assert "its parameters: m, l, b" in text  # lists the plant's parameters


def test_eha_signs_that_are_not_used_are_still_checked():
    # `plant.variation_signs = [2]` ran with exit 0 (the listed mode ignored it)
    with pytest.raises(ConfigError) as e:
        load_scenario("eha", ["plant.variation_signs=[2]"])
    assert e.value.key == "plant.variation_signs" and "13 values from -1, 0, 1" in str(e.value)


@pytest.mark.parametrize(
    "body, words",
    [
        ("def f(x, t, m=0.5):\n    return -x[0]\n\n\ndef g(x, t, m):\n    return 1.0 / m\n", "has no default"),
        ("def f(x, t, m=0.5):\n    return -x[0]\n\n\ndef g(x, t, m=0.6):\n    return 1.0 / m\n", "conflicts"),
        ("def f(x, t, m='a'):\n    return -x[0]\n\n\ndef g(x, t):\n    return 1.0\n", "finite number"),
        (
            "import math\n\n\ndef f(x, t, m=-1.0):\n    return math.sqrt(m)\n\n\ndef g(x, t):\n    return 1.0\n",
            "math domain",
        ),
        ("def f(x, t, k=1e308):\n    return k * 10.0\n\n\ndef g(x, t):\n    return 1.0\n", "finite"),
    ],
)
def test_bad_declarations_are_one_line_exit_2_nothing_written(tmp_path, body, words):
    scen = _plant(tmp_path, body)
    out = tmp_path / "out"
    r = _cli("simulate", scen, "--out", str(out), "--no-plots")
    assert r.returncode == 2 and _one_line(r.stderr), r.stderr
    assert words in r.stderr and "p.py:" in r.stderr
    assert not out.exists()


def test_show_lists_the_parameters_with_values_and_units():
    r = _cli("show", ARM, "--set", "plant.params.m=0.6")
    assert r.returncode == 0, r.stderr
    head = r.stdout.split("\n\n", 1)[0]
    assert "m  nominal 0.5" in head and "plant 0.6" in head and "kg  (differs)" in head and "N m s" in head


def test_check_says_the_plant_differs_from_the_nominal_model():
    from dobtsmc.analysis.check import model_item

    item = model_item(load_scenario(ARM, ["plant.params.m=0.6"]))
    assert "1 of 3" in item.summary and "m = 0.6 vs 0.5 (+20 %)" in item.summary
    assert "equal the nominal model" in model_item(load_scenario(ARM)).summary


def test_study_and_tuning_read_an_unset_param_as_its_nominal_value():
    from dobtsmc.analysis.study.keys import get_dotted
    from dobtsmc.analysis.tune import get_key
    from dobtsmc.scenario import resolve

    data = resolve(ARM, ["plant.nominal.b=0.2"])
    assert get_dotted(data, "plant.params.b", "grid") == 0.2 == get_key(data, "plant.params.b")
    assert get_dotted(data, "plant.variance.b", "grid") == 0.0


# ----------------------------------------------------------------------------- compiled (slow)
@pytest.mark.slow
def test_a_changed_parameter_changes_the_record_without_a_compile(tmp_path):
    from dobtsmc.controllers.kernel import cache_dir
    from dobtsmc.sim.engine import simulate

    a = simulate(load_scenario(ARM), "dobtsmc")
    files = sorted(os.listdir(cache_dir()))
    stamps = {f: os.stat(os.path.join(cache_dir(), f)).st_mtime_ns for f in files}
    b = simulate(load_scenario(ARM, ["plant.params.m=0.6"]), "dobtsmc")
    c = simulate(load_scenario(ARM, ["plant.nominal.m=0.6"]), "dobtsmc")
    assert sorted(os.listdir(cache_dir())) == files  # nothing generated, nothing compiled
    assert {f: os.stat(os.path.join(cache_dir(), f)).st_mtime_ns for f in files} == stamps
    assert not np.array_equal(a.data, b.data) and not np.array_equal(b.data, c.data)


@pytest.mark.slow
def test_parameters_at_their_defaults_are_the_literal_plant_bit_for_bit(tmp_path):
    # arm.py at m = l = 0.5, b = 0.1 is pendulum.py's -19.62 sin x1 - 0.8 x2 + 8 u, exactly in floating point
    from dobtsmc.sim.engine import simulate

    shutil.copy(os.path.join(os.path.dirname(DATA), "..", "docs", "examples", "pendulum.py"), tmp_path / "lit.py")
    text = open(ARM).read().replace('file = "arm.py"', f'file = "{tmp_path / "lit.py"}"')
    text = text.split("[plant.param_units]")[0] + "[disturbance]" + text.split("[disturbance]")[1]
    (tmp_path / "lit.toml").write_text(text)
    for ctrl in ("esosmc", "dobtsmc"):
        a = simulate(load_scenario(ARM), ctrl).data
        b = simulate(load_scenario(str(tmp_path / "lit.toml")), ctrl).data
        assert np.array_equal(a, b), ctrl


_STALE = r"""
import sys
from dobtsmc import load_scenario, simulate
print(repr(float(simulate(load_scenario(sys.argv[1], ["sim.t_end=0.2"]), "tsmc")["x1"][-1])))
"""


@pytest.mark.slow
def test_a_plant_file_edited_at_the_same_size_and_time_compiles_afresh(tmp_path):
    # Python's .pyc (and numba's index) trust a file whose size and time are unchanged;
    # on the starting tree the second run printed the first one's number
    src = "def f(x, t):\n    return -2.0 * x[0]\n\n\ndef g(x, t):\n    return 1.0\n"
    scen = _plant(tmp_path, src)
    path = tmp_path / "p.py"
    env = dict(os.environ, DOBTSMC_CACHE_DIR=str(tmp_path / "cache"))
    env.pop("PYTHONDONTWRITEBYTECODE", None)  # Python's .pyc is trusted on an unchanged size and time too

    def run():
        return subprocess.run(
            [sys.executable, "-c", _STALE, scen], capture_output=True, text=True, env=env, check=True
        ).stdout

    first = run()
    st = os.stat(path)
    path.write_text(src.replace("-2.0", "-9.0"))  # same size
    os.utime(path, ns=(st.st_atime_ns, st.st_mtime_ns))  # same time
    assert os.stat(path).st_size == st.st_size
    assert run() != first


@pytest.mark.slow
def test_a_plant_reading_past_its_state_later_is_one_line_naming_file_line_and_t(tmp_path):
    # `x[2]` with n = 2 behind `if t > 0.1` ran with exit 0 on garbage
    body = "def f(x, t):\n    if t > 0.1:\n        return x[2]\n    return -x[0]\n\n\ndef g(x, t):\n    return 1.0\n"
    scen = _plant(tmp_path, body)
    (tmp_path / "p.toml").write_text(open(scen).read() + "[sim]\nt_end = 0.3\n")
    r = _cli("simulate", scen, "--out", str(tmp_path / "out"), "--no-plots", "--controller", "tsmc")
    assert r.returncode == 2 and _one_line(r.stderr), r.stderr
    assert "p.py:3" in r.stderr and "IndexError" in r.stderr and "t = 0.1" in r.stderr
    assert not (tmp_path / "out").exists()


@pytest.mark.slow
def test_a_plant_raising_later_is_one_line(tmp_path):
    body = (
        "def f(x, t, m=1.0):\n    if t > 0.05:\n        raise ValueError('too late')\n    return -x[0] / m\n\n\n"
        "def g(x, t):\n    return 1.0\n"
    )
    scen = _plant(tmp_path, body)
    (tmp_path / "p.toml").write_text(open(scen).read() + "[sim]\nt_end = 0.2\n")
    r = _cli("simulate", scen, "--out", str(tmp_path / "out"), "--no-plots", "--controller", "tsmc")
    assert r.returncode == 2 and _one_line(r.stderr), r.stderr
    assert "p.py:3" in r.stderr and "too late" in r.stderr and "t = 0.05" in r.stderr


@pytest.mark.slow
def test_names_and_units_reach_parquet_and_metrics(tmp_path):
    import pyarrow.parquet as pq

    out = tmp_path / "out"
    r = _cli("simulate", ARM, "--out", str(out), "--no-plots", "--controller", "dobtsmc")
    assert r.returncode == 0, r.stderr
    schema = pq.read_schema(out / "dobtsmc.parquet")
    assert schema.field("x1").metadata == {b"units": b"rad", b"name": b"angle"}
    assert schema.field("x2").metadata[b"units"] == b"rad/s" and schema.field("u").metadata[b"units"] == b"N m"
    m = json.loads((out / "metrics.json").read_text())["dobtsmc"]
    assert m["units"]["x1_band"] == "rad" and m["units"]["u_tv_per_s"] == "N m/s" and m["settle_time_s"] is not None
    assert m["signals"]["x1"] == {"name": "angle", "unit": "rad"}
    assert "x1 (angle) in [" in r.stdout and "] rad" in r.stdout


@pytest.mark.slow
@pytest.mark.skipif(shutil.which("gcc") is None, reason="no gcc")
def test_c_export_and_fmu_bake_in_the_nominal_values_and_replay_bit_for_bit(tmp_path):
    from dobtsmc.export import export_controller
    from dobtsmc.export.cloop import run_c_in_loop
    from dobtsmc.sim.engine import simulate

    sc = load_scenario(ARM, ["plant.nominal.l=0.45", "plant.params.m=0.6", "sim.t_end=1"])
    out = str(tmp_path / "c")
    export_controller(sc, "dobtsmc", out, fmu=True, samples=1000)
    text = open(os.path.join(out, "dobtsmc.c")).read()
    head = text.split("*/", 1)[0]
    assert "plant nominal parameters (the model f and g use) = m = 0.5 kg, l = 0.45 m, b = 0.1 N m s" in head
    assert "#define dobtsmc_PLANT_l 0.45" in text and "#define dobtsmc_PLANT_m 0.5" in text  # nominal, not 0.6
    c = run_c_in_loop(sc, "dobtsmc", out)
    ref = simulate(sc, "dobtsmc", observer="discrete")  # the nominal model in the controller, m = 0.6 in the plant
    assert np.array_equal(c["x1"], ref["x1"]) and np.array_equal(c["u"], ref["u"])
    fmpy = pytest.importorskip("fmpy")
    rows = np.loadtxt(os.path.join(out, "dobtsmc_vectors.csv"), delimiter=",", skiprows=1, ndmin=2)
    from dobtsmc.export.names import plant_signals

    names = [s.name for s in plant_signals(sc.plant)[0]]  # the FMU's inputs: the plant's signal names (its labels)
    signals = np.zeros(len(rows), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    signals["time"] = rows[:, 0]
    for j, n in enumerate(names):
        signals[n] = rows[:, 1 + j]
    res = fmpy.simulate_fmu(
        os.path.join(out, "dobtsmc.fmu"),
        start_time=0.0,
        stop_time=len(rows) * sc.dt,
        step_size=sc.dt,
        output_interval=sc.dt,
        input=signals,
        output=["u"],
    )
    assert np.array_equal(res["u"][1:], rows[:, -1])  # u_k recorded one sample late, bit for bit


def _mismatch_module():
    import importlib.util

    path = os.path.join(os.path.dirname(DATA), "..", "docs", "examples", "servo_mismatch.py")
    spec = importlib.util.spec_from_file_location("servo_mismatch", path)
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


@pytest.mark.slow
def test_the_worked_examples_tables_are_what_its_script_prints():
    doc = open(os.path.join(os.path.dirname(DATA), "..", "docs", "user_plant.md")).read()
    mod = _mismatch_module()
    assert mod.table(mod.bands()) in doc
    assert mod.table(mod.bands(mod.TUNED)) in doc


@pytest.mark.slow
def test_a_monte_carlo_over_a_user_plants_parameters_is_the_same_on_1_and_2_workers_and_dask(tmp_path):
    import pyarrow.parquet as pq

    study = os.path.join(os.path.dirname(DATA), "..", "docs", "examples", "servo-montecarlo.toml")
    text = open(study).read().replace("samples = 300", "samples = 12").replace('base = "servo.toml"', 'base = "s.toml"')
    shutil.copy(os.path.join(os.path.dirname(study), "servo.py"), tmp_path / "servo.py")
    base = open(os.path.join(os.path.dirname(study), "servo.toml")).read().replace("t_end = 10.0", "t_end = 6.0")
    (tmp_path / "s.toml").write_text(base)
    (tmp_path / "mc.toml").write_text(text)
    tables = []
    for name, how in (("w1", ["--workers", "1"]), ("w2", ["--workers", "2"]), ("dask", ["--dask", "local"])):
        if name == "dask":
            pytest.importorskip("distributed")
        r = _cli("sweep", str(tmp_path / "mc.toml"), "--out", str(tmp_path / name), "--no-progress", *how)
        assert r.returncode == 0, r.stderr
        tables.append(pq.read_table(tmp_path / name / "results.parquet"))
    first = tables[0]
    assert first.num_rows == 36 and {f"plant_dev.{q}" for q in ("J", "b", "K", "R", "L", "mgl")} <= set(
        first.column_names
    )
    dev = first["plant_dev.J"].to_numpy()
    assert np.all(np.abs(dev) <= 0.1 + 1e-12) and np.unique(dev).size == 12  # 12 plants within +-10 %
    for other in tables[1:]:
        for c in first.column_names:
            a, b = first[c].to_numpy(zero_copy_only=False), other[c].to_numpy(zero_copy_only=False)
            assert np.array_equal(a, b, equal_nan=True) if a.dtype.kind == "f" else (a == b).all(), c


def test_parameters_as_study_grid_and_random_axes(tmp_path):
    from dobtsmc.analysis.study import load_study

    shutil.copy(os.path.join(DATA, "arm.py"), tmp_path / "arm.py")
    shutil.copy(ARM, tmp_path / "arm.toml")
    (tmp_path / "st.toml").write_text(
        'name = "g"\nbase = "arm.toml"\nseed = 1\nsamples = 2\ncontrollers = ["dobtsmc"]\n'
        '[grid]\n"plant.params.m" = [0.4, 0.6]\n'
        '[[random]]\nkey = "plant.nominal.b"\ndistribution = "uniform"\nlow = 0.9\nhigh = 1.1\napply = "scale"\n'
    )
    st = load_study(str(tmp_path / "st.toml"))
    for i, m in enumerate((0.4, 0.4, 0.6, 0.6)):
        values, sets = st.run_values(i)
        sc = load_scenario(st.scenario, sets)
        b = values["plant.nominal.b"]
        assert sc.p[0] == m and sc.pn[0] == 0.5  # the grid moves the plant only
        assert sc.pn[2] == sc.p[2] == b and 0.09 <= b <= 0.11  # the nominal b moves both, scaled around 0.1


@pytest.mark.parametrize(
    "sets",
    [
        ["plant.params.mass=0.6"],
        ['plant.variance.m="-5%"'],
        ['plant.variance.b="100%"'],
        ["plant.variance.l=-0.01"],
        ["plant.params.l=0"],
    ],
)
def test_bad_parameter_values_from_the_command_line_are_one_line_exit_2_nothing_written(tmp_path, sets):
    out = tmp_path / "out"
    args = [a for s in sets for a in ("--set", s)]
    r = _cli("simulate", ARM, "--out", str(out), "--no-plots", *args)
    assert r.returncode == 2 and _one_line(r.stderr), r.stderr
    assert not out.exists()


@pytest.mark.slow  # loading a recipe checks its base design with a run
def test_parameters_as_tuning_variables(tmp_path):
    from dobtsmc.analysis.tune import load_recipe

    shutil.copy(os.path.join(DATA, "arm.py"), tmp_path / "arm.py")
    shutil.copy(ARM, tmp_path / "arm.toml")
    (tmp_path / "r.toml").write_text(
        'name = "r"\nbase = "arm.toml"\ncontroller = "dobtsmc"\ntrials = 2\n'
        '[[space]]\nkey = "plant.params.m"\nkind = "scale"\nlow = 0.8\nhigh = 1.2\n'
        '[[space]]\nkey = "plant.nominal.l"\nlow = 0.4\nhigh = 0.6\n'
        '[[space]]\nkey = "plant.variance.b"\nlow = 0.0\nhigh = 0.05\n'
        "[robustness]\nsamples = 1\n"
        '[objective]\nterms = [{ metric = "x1_band_abs", stat = "max" }]\n'
    )
    rec = load_recipe(str(tmp_path / "r.toml"))
    sets = dict(rec.sets({"plant.params.m:scale": 1.2, "plant.nominal.l": 0.45, "plant.variance.b": 0.01}))
    assert sets == {"plant.params.m": pytest.approx(0.6, abs=1e-15), "plant.nominal.l": 0.45, "plant.variance.b": 0.01}
    sc = load_scenario(rec.scenario, list(sets.items()) + ["plant.variation=listed"])
    np.testing.assert_allclose(sc.p, [0.6, 0.45, 0.11], rtol=0, atol=1e-15)
    np.testing.assert_array_equal(sc.pn, [0.5, 0.45, 0.1])
