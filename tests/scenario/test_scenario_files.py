"""Scenario files that build on files (``base = "motor.toml"``), ``--unset KEY``, and long ``--set`` values."""

import os
import tomllib

import pytest

from dobtsmc import load_scenario
from dobtsmc.cli import main
from dobtsmc.errors import ConfigError
from dobtsmc.scenario import UNSET, resolve

PLANT = """
def f(x, t, k=2.0):
    return -k * x[0] - x[1]


def g(x, t):
    return 1.0
"""


def run_main(*argv):
    import contextlib
    import io

    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        rc = main(list(argv))
    return rc, out.getvalue(), err.getvalue()


def one_line(text):
    return len(text.strip().splitlines()) == 1


@pytest.fixture
def chain(tmp_path):
    """motor.toml (a user plant beside it) <- tracking/run.toml (a folder down, builds on ../motor.toml)."""
    (tmp_path / "motor.py").write_text(PLANT)
    (tmp_path / "motor.toml").write_text(
        'name = "motor"\ndescription = "a motor"\n[plant]\nmodel = "user"\nfile = "motor.py"\nx0 = [1.0, 0.0]\n'
        "[controller]\nc = [4.0, 4.0]\nalpha = [0.5, 0.6]\nT = 0.1\ngain = 2.0\n[sim]\nt_end = 2.0\ndt = 1e-3\n"
        "[metrics]\nsettle_band = 0.01\n"
    )
    (tmp_path / "tracking").mkdir()
    run = tmp_path / "tracking" / "run.toml"
    run.write_text('base = "../motor.toml"\n[reference]\nr = "0.5*sin(t)"\n[sim]\nt_end = 1.0\n')
    return tmp_path, run


def test_a_file_builds_on_a_file_relative_to_it(chain, monkeypatch):
    folder, run = chain
    monkeypatch.chdir(run.parent)  # not the folder of motor.toml: the base is relative to the file
    data = resolve(run.name)
    assert data["base"] == "numerical" and data["name"] == "run" and data["description"] == "a motor"
    assert data["plant"]["file"] == str(folder / "motor.py")  # relative to motor.toml, where it is set
    assert data["sim"] == dict(resolve("numerical")["sim"], t_end=1.0, dt=1e-3)  # run's t_end over motor's
    assert data["reference"] == {"r": "0.5*sin(t)"} and data["controller"]["c"] == [4.0, 4.0]
    sc = load_scenario(str(run))
    assert sc.plant.file == str(folder / "motor.py") and sc.sections.reference.kind == "expression"


def test_the_written_scenario_is_self_contained(chain, tmp_path):
    folder, run = chain
    out = tmp_path / "out"
    rc, _, err = run_main("simulate", str(run), "--controller", "tsmc", "--out", str(out), "--no-plots")
    assert rc == 0, err
    written = tomllib.loads((out / "scenario.toml").read_text())
    assert written["base"] == "numerical" and written["plant"]["file"] == os.path.join("..", "motor.py")
    elsewhere = tmp_path / "moved"
    os.makedirs(elsewhere)
    os.rename(out / "scenario.toml", elsewhere / "scenario.toml")
    os.rename(folder / "motor.py", tmp_path / "motor.py")  # the plant beside the folder, as it was to out/
    for f in (folder / "motor.toml", run):
        f.unlink()  # nothing it was built from is left
    moved = load_scenario(str(elsewhere / "scenario.toml"))
    assert moved.data["reference"] == {"r": "0.5*sin(t)"} and moved.data["sim"]["t_end"] == 1.0


def test_a_cycle_of_files_is_refused_in_one_line(tmp_path):
    (tmp_path / "a.toml").write_text('base = "b.toml"\n')
    (tmp_path / "b.toml").write_text('base = "sub/c.toml"\n')
    (tmp_path / "sub").mkdir()
    (tmp_path / "sub" / "c.toml").write_text('base = "../a.toml"\n')
    rc, out, err = run_main("show", str(tmp_path / "a.toml"))
    assert rc == 2 and one_line(err) and out == ""
    assert "cycle" in err and "a.toml -> b.toml -> c.toml -> a.toml" in err
    (tmp_path / "self.toml").write_text('base = "self.toml"\n')
    with pytest.raises(ConfigError, match=r"cycle of scenario files: self\.toml -> self\.toml"):
        resolve(str(tmp_path / "self.toml"))


def test_a_missing_base_file_names_the_file(tmp_path):
    (tmp_path / "a.toml").write_text('base = "nothere.toml"\n')
    rc, _, err = run_main("show", str(tmp_path / "a.toml"))
    assert rc == 2 and one_line(err) and "nothere.toml" in err and "no such file" in err
    (tmp_path / "b.toml").write_text('base = "numercal"\n')
    rc, _, err = run_main("show", str(tmp_path / "b.toml"))
    assert rc == 2 and one_line(err) and "did you mean 'numerical'" in err


def test_unset_switches_a_steps_reference_to_an_expression_in_one_command():
    rc, out, err = run_main(
        "show",
        "eha-steps",
        "--unset",
        "reference.steps",
        "--unset",
        "reference.bandwidth",
        "--set",
        'reference.r="0.02*sin(t)"',
    )
    assert rc == 0, err
    assert tomllib.loads(out.split("\n", 1)[1])["reference"] == {"r": "0.02*sin(t)"}


def test_unset_gives_the_rows_default_or_leaves_the_key_out():
    data = resolve("eha", [("noise.level", UNSET), ("controller.esosmc", UNSET), ("plant.nominal.m", UNSET)])
    assert data["noise"]["level"] == [0.0] * 4  # its default: zeros
    assert data["controller"]["esosmc"] == {}  # every own value left out: the shared ones
    assert data["plant"]["nominal"]["m"] == 9.32  # the declared value
    with_m = resolve("eha", ["plant.params.m=10"])
    assert "m" not in resolve(with_m, [("plant.params.m", UNSET)])["plant"]["params"]
    assert "reference" not in resolve("eha-tracking", [("reference", UNSET)])  # a whole table
    assert resolve("numerical", [("reference.r", UNSET)]) == resolve("numerical")  # not there: nothing to do
    load_scenario("eha-steps", [("reference", UNSET)])  # regulation


@pytest.mark.parametrize(
    "key,words",
    [
        ("sim.dt", ["sim.dt", "cannot be unset", "required"]),
        ("sim.dtt", ["sim.dtt", "not a known key", "did you mean 'sim.dt'"]),
        ("controller.c", ["controller.c", "required"]),
        ("sim", ["sim.dt", "required"]),
        ("base", ["base", "cannot be unset"]),
    ],
)
def test_bad_unset_is_one_line_and_exit_2(key, words, tmp_path):
    rc, out, err = run_main("simulate", "numerical", "--unset", key, "--out", str(tmp_path / "o"))
    assert rc == 2 and one_line(err) and not (tmp_path / "o").exists()
    assert all(w in err for w in words), err


def test_every_command_that_takes_set_takes_unset(tmp_path):
    for argv in (["show", "numerical"], ["check", "numerical"], ["export", "numerical", "--out", str(tmp_path / "x")]):
        rc, _, err = run_main(*argv, "--unset", "sim.dtt")
        assert rc == 2 and "sim.dtt" in err and one_line(err), argv


def test_a_huge_set_value_names_the_key_in_one_short_line():
    rc, out, err = run_main("show", "numerical", "--set", "sim.dt=" + "9" * 120_000)
    assert rc == 2 and out == "" and one_line(err) and len(err) < 300, err
    assert err.startswith("dobtsmc: error: sim.dt = '9999") and "--set" not in err and "120000 characters" in err
