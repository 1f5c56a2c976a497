"""A physical plant file in a scenario: its keys, its defaults, bad input, ``dobtsmc show`` and ``dobtsmc check``.

Bad input is one line naming the key and what is allowed, exit code 2, nothing written (the CLI in a fresh
folder: the output folder must not appear).
"""

import json
import os
import subprocess
import sys

import numpy as np
import pytest
from physical_common import DATA, EXAMPLES

from dobtsmc import load_scenario
from dobtsmc.cli import main
from dobtsmc.controllers.spec import alpha_eq37

DC_TOML = os.path.join(EXAMPLES, "dc_motor.toml")
EHA_TOML = os.path.join(EXAMPLES, "eha_physical.toml")
EHA_PY = os.path.join(EXAMPLES, "eha_physical.py")


def _scenario(folder, file, x0, extra=""):
    path = os.path.join(folder, f"{os.path.splitext(os.path.basename(file))[0]}.toml")
    with open(path, "w") as fh:
        fh.write(f'[plant]\nmodel = "physical"\nfile = "{file}"\nx0 = {x0}\n{extra}\n[sim]\nt_end = 0.01\ndt = 1e-3\n')
    return path


def _refused(capsys, tmp_path, argv, *words):
    """``dobtsmc argv``: exit 2, one line on stderr holding ``words``, the output folder not made."""
    out = tmp_path / "out"
    code = main([*argv, "--out", str(out)] if argv[0] == "simulate" else argv)
    err = capsys.readouterr().err.strip()
    assert code == 2, err
    assert len(err.splitlines()) == 1 and err.startswith("dobtsmc: error: "), err
    for w in words:
        assert w in err, err
    assert not out.exists()
    return err


# ------------------------------------------------------------------ keys and defaults


def test_defaults_are_sized_by_the_derived_relative_degree():
    """The DC motor (r = 3) on the numerical base (n = 2 gains): c of (p + 1)(p + 2)(p + 3), eq. (37)'s alphas from
    3/5, the DOB's four lambdas and mus; the base's n = 2 disturbances d1, d2 are not keys of this plant."""
    data = {"plant": {"model": "physical", "file": os.path.join(EXAMPLES, "dc_motor.py"), "x0": [0.5, 0.0, 0.0]}}
    sc = load_scenario(data)
    assert sc.plant.n == 3 and sc.plant.state_names == ("theta", "omega", "i")
    assert sc.data["controller"]["c"] == [6.0, 11.0, 6.0]
    assert sc.data["controller"]["alpha"] == pytest.approx([float(a) for a in alpha_eq37(0.6, 3)], rel=1e-15)
    assert sc.data["observer"]["dob"]["lambda"] == [6.0, 11.0, 6.0, 3.0]
    assert sc.data["observer"]["dob"]["mu"] == [18.0, 6.0, 2.0, 1.0]
    assert set(sc.data["disturbance"]) == {"tau_load", "tau_load_on", "v_off", "v_off_on"}
    assert sc.data["plant"]["mismatched_channels"] == [2]  # tau_load enters x2' = x3 + d2
    for key in ("n", "f", "g", "state_names", "state_units"):
        assert key not in sc.data["plant"]
    assert sc.spec("dobtsmc").n == 3 and sc.spec("dobtsmc").channels == (1,)


def test_x0_as_a_table_by_state_name_and_the_round_trip_of_the_resolved_data():
    a = load_scenario(DC_TOML, ["plant.x0={theta = 0.5, omega = 0.0, i = 0.0}"])
    b = load_scenario(DC_TOML)
    assert np.array_equal(a.x0, b.x0)
    again = load_scenario(b.data)
    assert again.data == b.data and again.plant == b.plant


@pytest.mark.parametrize("key,value", [("plant.n", "3"), ("plant.state_names", '["a", "b", "c"]'),
                                       ("plant.state_units", '["m", "m", "m"]')])  # fmt: skip
def test_canonical_keys_are_refused_for_a_physical_plant(capsys, tmp_path, key, value):
    _refused(capsys, tmp_path, ["simulate", DC_TOML, "--set", f"{key}={value}"], key, "physical plant", "STATES")
    path = tmp_path / "with.toml"
    path.write_text(open(DC_TOML).read().replace("[plant]\n", f"[plant]\n{key.split('.')[1]} = {value}\n"))
    path.with_name("dc_motor.py").write_text(open(os.path.join(EXAMPLES, "dc_motor.py")).read())
    _refused(capsys, tmp_path, ["simulate", str(path)], key, "physical plant")


def test_a_set_plant_model_makes_the_builtin_eha_physical():
    """``--set plant.model=physical --set plant.file=...`` on the built-in eha (its gains, x0, Table-4 variances kept;
    the friction and leakage inputs given too) is the scenario of eha_physical.toml."""
    toml = load_scenario(EHA_TOML)
    f_fr, q_leak = toml.expressions["f_fr"], toml.expressions["q_leak"]
    sets = ["plant.model=physical", f"plant.file={os.path.relpath(EHA_PY)}", f"disturbance.f_fr={f_fr}"]
    sc = load_scenario("eha", sets + [f"disturbance.q_leak={q_leak}"])
    assert sc.plant == toml.plant and np.array_equal(sc.p, toml.p) and np.array_equal(sc.x0, toml.x0)
    assert sc.expressions == toml.expressions
    assert sc.data["controller"] == toml.data["controller"]


# ------------------------------------------------------------------ bad input: one line, exit 2, nothing written


@pytest.mark.parametrize(
    "name,x0,words",
    [
        ("nonaffine_u.py", "[0.1, 0.0]", ("not affine in the input F",)),
        ("reldeg1.py", "[0.1, 0.0]", ("relative degree", "is 1")),
        ("branch.py", "[0.1, 0.0]", ("branches on a symbolic value", "branch.py:7", "smooth form")),
        ("unreachable.py", "[0.1, 0.0, 0.0]", ("never reaches the output",)),
    ],
)
def test_a_plant_file_that_cannot_be_derived_is_one_line(capsys, tmp_path, name, x0, words):
    path = _scenario(str(tmp_path), os.path.join(DATA, name), x0)
    _refused(capsys, tmp_path, ["simulate", path], "plant.file", *words)


def test_a_singular_initial_state_is_one_line(capsys, tmp_path):
    """The maglev at zero current: g = -2 k i/(m L x^2) = 0."""
    mag = os.path.join(EXAMPLES, "maglev.toml")
    _refused(capsys, tmp_path, ["simulate", mag, "--set", "plant.x0=[0.01, 0.0, 0.0]"], "plant.x0", "singular", "g = ")


def test_a_disturbance_naming_an_unknown_signal_is_one_line(capsys, tmp_path):
    _refused(
        capsys, tmp_path, ["simulate", DC_TOML, "--set", 'disturbance.tau_load="0.1*omgea"'], "disturbance.tau_load"
    )


def test_states_not_matching_what_dynamics_unpacks_is_one_line(capsys, tmp_path):
    plant = tmp_path / "wrong.py"
    src = open(os.path.join(EXAMPLES, "dc_motor.py")).read()
    plant.write_text(
        src.replace('STATES = {"theta": "rad", "omega": "rad/s", "i": "A"}', 'STATES = {"theta": "rad", "i": "A"}')
    )
    path = _scenario(str(tmp_path), str(plant), "[0.0, 0.0]")
    _refused(capsys, tmp_path, ["simulate", path], "plant.file", "unpacks")


def test_a_state_named_like_a_record_column_is_one_line(capsys, tmp_path):
    plant = tmp_path / "clash.py"
    plant.write_text(
        open(os.path.join(EXAMPLES, "dc_motor.py")).read().replace('"omega"', '"sigma"').replace("omega", "sigma")
    )
    path = _scenario(str(tmp_path), str(plant), "[0.0, 0.0, 0.0]")
    _refused(capsys, tmp_path, ["simulate", path], "sigma", "record column")


def test_a_run_that_reaches_g_0_exits_5(capsys, tmp_path):
    sets = ['reference.r="0.028"', "controller.c=[8000.0, 1200.0, 60.0]", "controller.gain=50.0"]
    sets += ["controller.alpha=[0.3333333333333333, 0.42857142857142855, 0.6]", "sim.t_end=0.1"]
    argv = ["simulate", os.path.join(EXAMPLES, "maglev.toml"), "--controller", "tsmc", "--out", str(tmp_path / "o")]
    argv += [w for s in sets for w in ("--set", s)] + ["--no-plots", "--format", "none"]
    assert main(argv) == 5
    err = capsys.readouterr().err
    assert "chain form became singular" in err and not (tmp_path / "o").exists()


# ------------------------------------------------------------------ show and check


def test_show_prints_the_derived_chain_form_and_stays_loadable_toml(capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(["show", DC_TOML]) == 0
    out = capsys.readouterr().out
    for line in ("#   x3 = (Kt*i - b*omega)/J", "#   g = Kt/(J*L)", "#   d2 = -tau_load/J",
                 "#   d3 = Kt*v_off/(J*L) + b*tau_load/J**2", "# in the chain state: theta = x1, omega = x2, i = (J*x3 + b*x2)/Kt"):  # fmt: skip
        assert line in out.splitlines(), line
    (tmp_path / "shown.toml").write_text(out)
    assert load_scenario(str(tmp_path / "shown.toml")).data["controller"] == load_scenario(DC_TOML).data["controller"]


def test_show_prints_eq_47_for_the_physical_eha(capsys):
    assert main(["show", EHA_TOML]) == 0
    out = capsys.readouterr().out
    assert "#   x3 = (A1*P1 - A2*P2)/m" in out.splitlines()
    assert "#   g = A1*D1*Kdr*beta_e/(m*(A1*x1 + V10)) + A2*D1*Kdr*beta_e/(m*(-A2*x1 + V20))" in out.splitlines()


def _check_items(path, sets=()):
    from dobtsmc.analysis.check import check_design

    return {i.name: i for i in check_design(path, list(sets) + ["sim.t_end=0.5"], "dobtsmc").items}


def test_check_reports_the_internal_dynamics():
    """The EHA (4 states, r = 3) with friction and leakage as disturbances: one zero at 0 (marginal, a warning);
    the DC motor: none."""
    eha = _check_items(EHA_TOML)["internal_dynamics"]
    assert eha.status == "warn" and "marginal" in eha.summary and eha.measured["internal_states"] == 1
    assert np.allclose(eha.measured["eigenvalues"], [[0.0, 0.0]], atol=1e-6)
    dc = _check_items(DC_TOML)["internal_dynamics"]
    assert dc.status == "info" and "no internal dynamics" in dc.summary


def test_check_fails_unstable_zero_dynamics(tmp_path):
    """p'' = -2 p - 3 p' + u, q' = 2 q + u: with y = p held at 0 the internal q' = 2 q (eigenvalue c = 2 by hand)."""
    path = _scenario(str(tmp_path), os.path.join(DATA, "unstable_internal.py"), "[0.1, 0.0, 0.0]")
    item = _check_items(path)["internal_dynamics"]
    assert item.status == "fail" and "non-minimum phase" in item.summary
    assert np.allclose(item.measured["eigenvalues"], [[2.0, 0.0]], rtol=1e-9)


def test_f_of_an_internal_state_is_one_line(capsys, tmp_path):
    """x2' = -2 x1 - 3 x2 + q + u: f depends on q, which the chain state (x1, x2) does not give."""
    path = _scenario(str(tmp_path), os.path.join(DATA, "nonminphase.py"), "[0.1, 0.0, 0.0]")
    _refused(capsys, tmp_path, ["simulate", path], "plant.file", "f depends on q")


# ------------------------------------------------------------------ derived once per file content


def test_a_second_run_derives_and_compiles_nothing(tmp_path):
    """A second process on the same cache reads the chain form from the disk cache and writes no file there."""
    code = (
        "import sys, json\nfrom dobtsmc import load_scenario, simulate\n"
        "from dobtsmc.plants.physical.model import chain_of\n"
        f"sc = load_scenario({DC_TOML!r}, ['sim.t_end=0.01'])\nsimulate(sc, 'dobtsmc')\n"
        "print(json.dumps(chain_of(sc.plant).origin))\n"
    )
    cache = os.environ["DOBTSMC_CACHE_DIR"]

    def files():
        return {os.path.join(d, f) for d, _, fs in os.walk(cache) for f in fs}

    first = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before = files()
    second = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert json.loads(second.stdout.splitlines()[-1]) == "disk", second.stderr
    assert json.loads(first.stdout.splitlines()[-1]) in ("disk", "derived")
    assert files() == before


def test_a_changed_parameter_or_disturbance_number_compiles_nothing(tmp_path):
    """A third process with other nominal and true parameters and other disturbance numbers (the same structure) on
    the same cache: the same engine and plant module, no file written to the cache."""
    cache = os.environ["DOBTSMC_CACHE_DIR"]
    code = (
        "import sys\nfrom dobtsmc import load_scenario, simulate\n"
        f"sc = load_scenario({DC_TOML!r}, ['sim.t_end=0.01'] + sys.argv[1:])\nsimulate(sc, 'dobtsmc')\n"
    )
    subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    before = {os.path.join(d, f) for d, _, fs in os.walk(cache) for f in fs}
    sets = ["plant.nominal.J=2.2e-4", "plant.params.b=1.3e-4", 'disturbance.tau_load="0.05"']
    sets += ['disturbance.v_off="0.7*sin(0.25*t)"', "disturbance.tau_load_on=0.005"]
    out = subprocess.run([sys.executable, "-c", code, *sets], capture_output=True, text=True, check=True)
    assert "compiling" not in out.stderr + out.stdout
    assert {os.path.join(d, f) for d, _, fs in os.walk(cache) for f in fs} == before


# ------------------------------------------------------------------ the docs' example runs as written


def _block(text, lang, after):
    """The first ``lang`` code block of ``text`` after the line ``after``."""
    import re

    return re.search(rf"```{lang}\n(.*?)```", text.split(after, 1)[1], re.S).group(1)


def test_the_user_plant_docs_motor_is_the_example_file(tmp_path):
    """docs/user_plant.md's DC motor file and scenario blocks, written to a folder and loaded as they stand: the
    chain form of docs/examples/dc_motor.py (r = 3, the same map, f, g and channels) with the block's x0 and inputs."""
    import sympy

    from dobtsmc.plants.physical import derive

    text = open(os.path.join(EXAMPLES, "..", "user_plant.md")).read()
    head = "## A physical plant file: a DC motor position servo"
    (tmp_path / "dc_motor.py").write_text(_block(text, "python", head))
    (tmp_path / "dc_motor.toml").write_text(_block(text, "toml", head))
    sc = load_scenario(str(tmp_path / "dc_motor.toml"))
    assert sc.plant.n == 3 and sc.plant.state_names == ("theta", "omega", "i") and list(sc.x0) == [0.5, 0.0, 0.0]
    assert set(sc.expressions) == {"tau_load", "v_off"}
    doc, ex = derive(str(tmp_path / "dc_motor.py")), derive(os.path.join(EXAMPLES, "dc_motor.py"))
    pairs = [*zip(doc.map, ex.map), (doc.f, ex.f), (doc.g, ex.g)]
    pairs += [(a, b) for ra, rb in zip(doc.channels, ex.channels) for a, b in zip(ra, rb)]
    assert all(sympy.simplify(a - b) == 0 for a, b in pairs)
