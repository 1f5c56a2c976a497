"""The command line: outputs, round trips, and every kind of bad input (exit 2, no files)."""

import json
import os
import subprocess
import sys

import pytest

from dobtsmc import ConfigError, SimulationDiverged, load_scenario, simulate
from dobtsmc.cli import main
from dobtsmc.sim.result import SimulationResult

BAD_SETS = [
    ("controller.c=[5, -1]", "controller.c"),
    ("controller.alpha=[0.5, 1.2]", "controller.alpha"),
    ("controller.alpha=[0.0, 0.6]", "controller.alpha"),
    ("observer.dob.L=0", "observer.dob.L"),
    ("observer.dob.lambda=[6, 0, 6]", "observer.dob.lambda"),
    ("observer.dob.mu=[18, 6]", "observer.dob.mu"),
    ("controller.T=0", "controller.T"),
    ("controller.gain=-3", "controller.gain"),
    ("sim.dt=0", "sim.dt"),
    ("sim.t_end=-1", "sim.t_end"),
    ("plant.x0=[1, 2, 3]", "plant.x0"),
    ("plant.colour=1", "plant.colour"),
    ("controller.esosmc.gain=0", "controller.esosmc.gain"),
    ("metrics.window=[5, 1]", "metrics.window"),
    ("disturbance.d1=__import__('os').getcwd()", "disturbance.d1"),
    ("disturbance.d1=x3 + t", "disturbance.d1"),
    ("disturbance.d2=sin(t", "disturbance.d2"),
    ("disturbance.d2=t.real", "disturbance.d2"),
    ("disturbance.d2=[k for k in range(3)]", "disturbance.d2"),
    ("disturbance.d2=(lambda: 1)()", "disturbance.d2"),
    ("disturbance.d2=t if t else 0", "disturbance.d2"),
]


def run_cli(tmp_path, capsys, *args):
    out = tmp_path / "out"
    rc = main(list(args) + ["--out", str(out)])
    err = capsys.readouterr().err
    return rc, err, out


@pytest.mark.parametrize("item,key", BAD_SETS)
def test_bad_set_values(tmp_path, capsys, item, key):
    rc, err, out = run_cli(tmp_path, capsys, "simulate", "numerical", "--set", item)
    assert rc == 2
    assert err.startswith("dobtsmc: error: ") and key in err and "Traceback" not in err
    value = item.split("=", 1)[1]
    assert value.split(",")[0].strip("[ ")[:3] in err  # names the value
    assert not out.exists()
    assert not [p for p in os.listdir(tmp_path) if p.startswith(".dobtsmc-")]  # no half-written folder


def test_hurwitz_is_checked_for_a_third_order_plant(tmp_path):
    # With n = 2 every positive c is Hurwitz; with n = 3, p^3 + p^2 + p + 10 is not.
    from dobtsmc.controllers.spec import ControllerSpec

    with pytest.raises(ConfigError, match="Hurwitz"):
        ControllerSpec(
            kind="dobtsmc",
            n=3,
            c=(10.0, 1.0, 1.0),
            alpha=(0.2, 0.25, 1 / 3),
            T=0.1,
            gain=1.0,
            Ts=1e-3,
            channels=(1,),
            dob_lambda=(1, 1, 1, 1),
            dob_mu=(1, 1, 1, 1),
        )


def test_bad_files(tmp_path, capsys):
    bad = tmp_path / "bad.toml"
    bad.write_text("[sim\ndt = 1")
    rc, err, out = run_cli(tmp_path, capsys, "simulate", str(bad))
    assert rc == 2 and "not valid TOML" in err and str(bad) in err and not out.exists()
    unknown = tmp_path / "unknown.toml"
    unknown.write_text("[sim]\ndtt = 1e-4\n")
    rc, err, out = run_cli(tmp_path, capsys, "simulate", str(unknown))
    assert rc == 2 and "sim.dtt" in err and "allowed keys" in err and not out.exists()
    rc, err, out = run_cli(tmp_path, capsys, "simulate", str(tmp_path / "missing.toml"))
    assert rc == 2 and "no such file" in err and not out.exists()
    rc, err, out = run_cli(tmp_path, capsys, "simulate", "no-such-builtin")
    assert rc == 2 and "no-such-builtin" in err
    rc, err, out = run_cli(tmp_path, capsys, "simulate", "numerical", "--controller", "pdi")
    assert rc == 2 and "pdi" in err and not out.exists()


def test_cli_exit_code_2_without_traceback_in_a_subprocess(tmp_path):
    p = subprocess.run(
        [
            sys.executable,
            "-m",
            "dobtsmc.cli",
            "simulate",
            "numerical",
            "--set",
            "sim.dt=-1",
            "--out",
            str(tmp_path / "o"),
        ],
        capture_output=True,
        text=True,
    )
    assert p.returncode == 2
    assert "sim.dt = -1" in p.stderr and "Traceback" not in p.stderr
    p = subprocess.run([sys.executable, "-m", "dobtsmc.cli", "simulate"], capture_output=True, text=True)
    assert p.returncode == 2 and "Traceback" not in p.stderr


def test_divergence_is_reported():
    sc = load_scenario("numerical", ["disturbance.d2=exp(200*t)", "sim.t_end=5"])
    with pytest.raises(SimulationDiverged) as exc:
        simulate(sc, "tsmc")
    assert 0.0 < exc.value.t < 5.0
    assert exc.value.signal  # names the first non-finite signal
    assert str(exc.value.t)[:4] in str(exc.value)


def test_nan_stops_the_run_at_once():
    # sqrt(t - 1) is NaN for t < 1: the first RK4 step makes the plant state NaN (x2 through
    # d2, x1 through the later RK4 stages), so the run stops after that step and names the
    # first non-finite plant state (sgn(NaN) = 0 would otherwise hide it).
    sc = load_scenario("numerical", ["disturbance.d2=sqrt(t - 1)", "sim.t_end=2"])
    with pytest.raises(SimulationDiverged) as exc:
        simulate(sc, "dobtsmc")
    assert exc.value.t == pytest.approx(sc.dt)
    assert exc.value.signal.startswith("plant state x")


def test_divergence_cli(tmp_path, capsys):
    rc, err, out = run_cli(
        tmp_path, capsys, "simulate", "numerical", "--set", "disturbance.d2=exp(200*t)", "--set", "sim.t_end=5"
    )
    assert rc == 3 and "diverged at t = " in err
    m = json.loads((out / "metrics.json").read_text())  # each controller's partial record, with its status
    assert {k: v["status"] for k, v in m.items()} == dict.fromkeys(("tsmc", "esosmc", "dobtsmc"), "diverged")
    assert all("diverged at t = " in v["status_reason"] for v in m.values())
    # one line per run, naming its controller once ("dobtsmc: esosmc: diverged: simulation diverged at ..."; the
    # reason repeated the name: "dobtsmc: esosmc: diverged: esosmc: simulation ...")
    for c in m:
        assert f"dobtsmc: {c}: diverged: simulation diverged at t = " in err
        assert not m[c]["status_reason"].startswith(f"{c}:")
    res = SimulationResult.from_parquet(str(out / "dobtsmc.parquet"))
    assert res.status == "diverged" and 0 < res.t[-1] < 5.0


def test_simulate_writes_everything(tmp_path, capsys):
    rc, err, out = run_cli(
        tmp_path, capsys, "simulate", "numerical", "--set", "sim.t_end=6", "--set", "metrics.window=[5.5, 6]"
    )
    assert rc == 0, err
    files = set(os.listdir(out))
    # Parquet is the default time-series format (was CSV)
    assert {
        "tsmc.parquet",
        "esosmc.parquet",
        "dobtsmc.parquet",
        "metrics.json",
        "scenario.toml",
        "comparison.png",
    } <= files
    m = json.loads((out / "metrics.json").read_text())
    assert set(m) == {"tsmc", "esosmc", "dobtsmc"}
    for v in m.values():
        for k in ("settle_time_s", "x1_band", "d1_error_band", "sigma_band", "u_band", "u_tv_per_s", "window_s"):
            assert k in v
        assert v["window_s"] == [5.5, 6.0]
    assert m["tsmc"]["d1_error_band"] is None and len(m["dobtsmc"]["d1_error_band"]) == 2
    # the saved scenario reproduces the run
    again = load_scenario(str(out / "scenario.toml"))
    assert again.data == load_scenario("numerical", ["sim.t_end=6", "metrics.window=[5.5, 6]"]).data | {
        "name": again.data["name"],
        "description": again.data["description"],
    }
    # the description says what differs from the base
    assert "sim.t_end = 6" in again.data["description"] and "metrics.window" in again.data["description"]


def test_controller_subset_and_netcdf(tmp_path, capsys):
    rc, err, out = run_cli(
        tmp_path,
        capsys,
        "simulate",
        "numerical",
        "--controller",
        "dobtsmc",
        "--set",
        "sim.t_end=1",
        "--format",
        "netcdf",
        "--no-plots",
        "--no-report",
    )
    assert rc == 0
    # hidden .dobtsmc.json (the manifest that --overwrite checks) is not a result file
    assert sorted(n for n in os.listdir(out) if not n.startswith(".")) == [
        "dobtsmc.nc",
        "metrics.json",
        "scenario.toml",
    ]


def test_show_round_trips(tmp_path, capsys):
    assert main(["show", "numerical", "--set", "controller.T=0.2"]) == 0
    text = capsys.readouterr().out
    f = tmp_path / "s.toml"
    f.write_text(text)
    sc = load_scenario(str(f))
    assert sc.data["controller"]["T"] == 0.2
    assert sc.spec("dobtsmc").T == 0.2


def test_set_value_parsing():
    from dobtsmc.scenario import parse_set

    assert parse_set("sim.dt=1e-3") == ("sim.dt", 1e-3)
    assert parse_set("plant.x0=[1, 2]") == ("plant.x0", [1, 2])
    assert parse_set("disturbance.d1=sin(t)") == ("disturbance.d1", "sin(t)")  # not TOML -> string
    assert parse_set('controller.sign="exact"') == ("controller.sign", "exact")
    with pytest.raises(ConfigError):
        parse_set("novalue")
