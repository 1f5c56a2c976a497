"""Right-sized outputs, round trips, result folders that never lose data."""

import where  # tests/where.py: the tests folder and the repository
import errno
import json
import os
import subprocess
import sys
import time

import numpy as np
import pytest

from dobtsmc import SimulationResult, load_scenario, simulate
from dobtsmc.cli import main

HERE = where.TESTS


def one_line_error(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    return len(lines) == 1 and lines[0].startswith("dobtsmc: error: ") and "Traceback" not in err


def no_temporaries(folder):
    return not [p for p in os.listdir(folder) if p.startswith(".dobtsmc-")]


@pytest.fixture(scope="module")
def short_runs():
    num = load_scenario("numerical", ["sim.t_end=1", "noise.level=[1e-3, 1e-3]"])
    eha = load_scenario("eha", ["sim.t_end=0.2"])
    return {"num": simulate(num, "dobtsmc"), "eha": simulate(eha, "esosmc")}


# ----------------------------------------------------------------------------- round trips
@pytest.mark.parametrize("which", ["num", "eha"])
@pytest.mark.parametrize("fmt", ["parquet", "netcdf"])
def test_round_trip_is_exact(tmp_path, short_runs, which, fmt):
    res = short_runs[which]
    path = tmp_path / f"r.{fmt}"
    getattr(res, f"to_{fmt}")(str(path))
    back = getattr(SimulationResult, f"from_{fmt}")(str(path))
    assert back.names == res.names and back.controller == res.controller
    assert back.scenario == res.scenario and back.meta == res.meta
    assert back.data.dtype == np.float64 and np.array_equal(back.data, res.data)  # bit for bit
    assert back.equals(res)


def test_round_trip_detects_a_changed_sample(tmp_path, short_runs):
    res = short_runs["num"]
    res.to_parquet(str(tmp_path / "r.parquet"))
    back = SimulationResult.from_parquet(str(tmp_path / "r.parquet"))
    back.data[5, 1] = np.nextafter(back.data[5, 1], np.inf)
    assert not back.equals(res)


def test_netcdf_units_on_every_signal(tmp_path, short_runs):
    import h5netcdf

    expect = {
        "time": "s",
        "x1": "m",
        "x2": "m/s",
        "x3": "m/s^2",
        "plant_x": "m",
        "plant_xdot": "m/s",
        "plant_P1": "Pa",
        "plant_P2": "Pa",
        "u": "V",
        "d1": "m/s^2",
        "d1_hat": "m/s^2",
    }
    res = short_runs["eha"]
    res.to_netcdf(str(tmp_path / "e.nc"))
    with h5netcdf.File(str(tmp_path / "e.nc"), "r") as f:
        units = {n: f.variables[n].attrs["units"] for n in f.variables}
    assert set(units) == {"time"} | set(res.names)  # every signal has one
    for k, v in expect.items():
        assert units[k] == v, k
    res = short_runs["num"]
    res.to_netcdf(str(tmp_path / "n.nc"))
    with h5netcdf.File(str(tmp_path / "n.nc"), "r") as f:
        assert f.variables["time"].attrs["units"] == "s"
        assert {f.variables[n].attrs["units"] for n in res.names} == {"1"}  # the numerical example: dimensionless


def test_parquet_is_smaller_than_csv(tmp_path, short_runs):
    res = short_runs["num"]
    res.to_csv(str(tmp_path / "r.csv"))
    res.to_parquet(str(tmp_path / "r.parquet"))
    assert os.path.getsize(tmp_path / "r.parquet") < 0.6 * os.path.getsize(tmp_path / "r.csv")


# ----------------------------------------------------------------------------- the CLI's outputs
def sim(tmp_path, capsys, *extra, out="out"):
    rc = main(
        [
            "simulate",
            "numerical",
            "--controller",
            "tsmc",
            "--set",
            "sim.t_end=0.5",
            "--no-plots",
            "--no-report",
            "--out",
            str(tmp_path / out),
        ]
        + list(extra)
    )
    cap = capsys.readouterr()
    return rc, cap.out, cap.err


def test_default_is_parquet_and_the_cli_says_what_it_wrote(tmp_path, capsys):
    rc, out, err = sim(tmp_path, capsys)
    assert rc == 0, err
    files = sorted(n for n in os.listdir(tmp_path / "out") if not n.startswith("."))
    assert files == ["metrics.json", "scenario.toml", "tsmc.parquet"]
    size = os.path.getsize(tmp_path / "out" / "tsmc.parquet")
    line = [ln for ln in out.splitlines() if ln.startswith("wrote ")][0]
    assert "tsmc.parquet" in line and f"{size / 1000:.1f} kB" in line
    rc, out, err = sim(tmp_path, capsys, "--format", "none", out="none")
    assert rc == 0 and sorted(n for n in os.listdir(tmp_path / "none") if not n.startswith(".")) == [
        "metrics.json",
        "scenario.toml",
    ]


def test_non_empty_out_is_refused_before_anything_runs(tmp_path, capsys, monkeypatch):
    out = tmp_path / "out"
    out.mkdir()
    (out / "tsmc.csv").write_text("stale result of another scenario")
    import dobtsmc.runner as runner

    def boom(*a, **k):
        raise AssertionError("simulated although --out was refused")

    monkeypatch.setattr(runner, "simulate", boom)
    rc, _, err = sim(tmp_path, capsys)
    assert rc == 2 and one_line_error(err) and "not empty" in err and "--overwrite" in err
    assert os.listdir(out) == ["tsmc.csv"] and (out / "tsmc.csv").read_text().startswith("stale")
    assert no_temporaries(tmp_path)


def test_overwrite_replaces_a_previous_result_and_leaves_no_stale_file(tmp_path, capsys):
    rc, _, err = sim(tmp_path, capsys, "--format", "csv")
    assert rc == 0, err
    assert (tmp_path / "out" / "tsmc.csv").exists()
    rc, _, err = sim(tmp_path, capsys, "--overwrite")
    assert rc == 0, err
    names = set(os.listdir(tmp_path / "out"))
    assert "tsmc.parquet" in names and "tsmc.csv" not in names  # no stale file of the earlier run
    assert no_temporaries(tmp_path)


@pytest.mark.parametrize("overwrite", [False, True])
def test_existing_data_is_never_lost(tmp_path, capsys, overwrite):
    # the bug: a folder inside --out named like an output file was deleted and replaced
    out = tmp_path / "out"
    (out / "metrics.json").mkdir(parents=True)
    (out / "metrics.json" / "important.txt").write_text("keep me")
    rc, _, err = sim(tmp_path, capsys, *(["--overwrite"] if overwrite else []))
    assert rc == 2 and one_line_error(err) and "metrics.json" in err
    assert (out / "metrics.json" / "important.txt").read_text() == "keep me"
    assert no_temporaries(tmp_path)


def test_overwrite_keeps_a_users_file(tmp_path, capsys):
    rc, _, err = sim(tmp_path, capsys)
    assert rc == 0
    (tmp_path / "out" / "notes.txt").write_text("mine")
    rc, _, err = sim(tmp_path, capsys, "--overwrite")
    assert rc == 2 and one_line_error(err) and "notes.txt" in err
    assert (tmp_path / "out" / "notes.txt").read_text() == "mine"


def test_empty_existing_folder_is_fine(tmp_path, capsys):
    (tmp_path / "out").mkdir()
    rc, _, err = sim(tmp_path, capsys)
    assert rc == 0, err
    assert (tmp_path / "out" / "tsmc.parquet").exists()


@pytest.mark.parametrize("case", ["file", "under_file", "proc", "empty"])
def test_bad_out_is_one_line_and_writes_nothing(tmp_path, capsys, monkeypatch, case):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "afile").write_text("x")
    out = {
        "file": str(tmp_path / "afile"),
        "under_file": str(tmp_path / "afile" / "sub" / "out"),
        "proc": "/proc/dobtsmc-out",
        "empty": "",
    }[case]
    before = sorted(os.listdir(tmp_path))
    rc = main(["simulate", "numerical", "--controller", "tsmc", "--set", "sim.t_end=0.5", "--no-plots", "--out", out])
    err = capsys.readouterr().err
    assert rc == 2 and one_line_error(err) and "--out" in err
    assert sorted(os.listdir(tmp_path)) == before  # nothing written (not even into the current folder)
    assert (tmp_path / "afile").read_text() == "x"


@pytest.mark.skipif(os.geteuid() == 0 if hasattr(os, "geteuid") else True, reason="root may write anywhere")
def test_unwritable_out(tmp_path, capsys):
    ro = tmp_path / "ro"
    ro.mkdir()
    ro.chmod(0o500)
    try:
        rc = main(["simulate", "numerical", "--out", str(ro / "out")])
        assert rc == 2 and one_line_error(capsys.readouterr().err)
    finally:
        ro.chmod(0o700)


def test_full_disk_is_one_line_and_leaves_nothing(tmp_path, capsys, monkeypatch):
    def full(self, path):
        with open(path, "wb") as fh:
            fh.write(b"partial")
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), path)

    monkeypatch.setattr(SimulationResult, "to_parquet", full)
    rc, _, err = sim(tmp_path, capsys)
    assert rc == 2 and one_line_error(err) and "No space left on device" in err
    assert not (tmp_path / "out").exists() and no_temporaries(tmp_path)


def test_stale_temporaries_of_killed_runs_are_cleaned(tmp_path, capsys):
    # a temporary folder is known by its marker (not its name or age); see tests/outdir/test_outdir.py
    from dobtsmc.outdir import TMP_MARKER, make_temporary

    p = subprocess.Popen([sys.executable, "-c", "pass"])
    p.wait()  # a pid that no longer runs
    dead = make_temporary(str(tmp_path), "simulate")
    os.makedirs(os.path.join(dead, "sub"))
    with open(os.path.join(dead, TMP_MARKER)) as fh:
        marker = json.load(fh)
    with open(os.path.join(dead, TMP_MARKER), "w") as fh:
        json.dump(dict(marker, pid=p.pid), fh)  # as a run killed by SIGKILL leaves it
    unmarked = tmp_path / f".dobtsmc-{p.pid}-abc"  # named like one, but no marker: a user's, kept
    unmarked.mkdir()
    alive = make_temporary(str(tmp_path), "simulate")  # a run still in progress: kept
    rc, _, err = sim(tmp_path, capsys)
    assert rc == 0, err
    assert not os.path.exists(dead) and unmarked.exists() and os.path.exists(alive)


def test_written_scenario_is_portable(tmp_path, capsys):
    rc = main(
        [
            "simulate",
            os.path.join(HERE, "data", "myplant.toml"),
            "--controller",
            "tsmc",
            "--set",
            "sim.t_end=0.5",
            "--format",
            "none",
            "--no-plots",
            "--out",
            str(tmp_path / "res"),
        ]
    )
    assert rc == 0, capsys.readouterr().err
    import tomllib

    saved = tomllib.loads((tmp_path / "res" / "scenario.toml").read_text())
    plant_file = os.path.abspath(os.path.join(HERE, "data", "myplant.py"))
    assert not os.path.isabs(saved["plant"]["file"])  # relative to the result folder
    assert os.path.normpath(os.path.join(tmp_path, "res", saved["plant"]["file"])) == plant_file
    desc = saved["description"]
    assert "myplant.py" in desc and "sim.t_end = 0.5" in desc and "Numerical example" not in desc
    sc = load_scenario(str(tmp_path / "res" / "scenario.toml"))
    assert sc.plant.file == plant_file and sc.t_end == 0.5


def test_metric_notes_say_why_settle_time_is_nan(tmp_path, capsys):
    rc = main(
        [
            "simulate",
            "numerical",
            "--controller",
            "tsmc",
            "--set",
            "sim.t_end=6",
            "--set",
            "metrics.settle_band=1e-9",
            "--no-plots",
            "--format",
            "none",
            "--out",
            str(tmp_path / "o"),
        ]
    )
    out = capsys.readouterr().out
    assert rc == 0
    m = json.loads((tmp_path / "o" / "metrics.json").read_text())["tsmc"]
    assert m["settle_time_s"] != m["settle_time_s"]  # NaN: 1e-9 is never reached by TSMC
    note = m["notes"][0]
    assert "settle_time_s is NaN" in note and "t = 5 s" in note and "disturbance.d1_on = 5" in note
    assert "note (tsmc): settle_time_s is NaN" in out


def test_comparison_figure_panels_log_x1_and_units(short_runs):
    from dobtsmc.plotting import axis_label, comparison_panels

    panels = comparison_panels({"esosmc": short_runs["eha"]})
    title, unit, log, lines = panels[0]
    assert title == "|x1|" and log and unit == "m" and axis_label(title, unit) == "|x1| (m)"
    assert all((ys >= 0).all() for _, _, ys in lines)  # absolute values on the log axis
    assert [p[1] for p in panels[1:4]] == ["m/s", "V", "m/s^3"]
    assert not any(p[2] for p in panels[1:])


def test_plot_helper_failure_falls_back_to_drawing_here(tmp_path, short_runs, monkeypatch):
    import sys as _sys

    from dobtsmc import plotting as plots

    monkeypatch.setattr(_sys, "executable", "/bin/false")  # the helper process exits at once with 1
    helper = plots.PlotProcess()
    try:
        helper.draw({"dobtsmc": short_runs["num"]}, str(tmp_path))()
    finally:
        helper.close()
    assert (tmp_path / "comparison.png").stat().st_size > 1000


def test_reproduce_refuses_a_non_empty_folder_before_running(tmp_path, capsys):
    out = tmp_path / "rep"
    out.mkdir()
    (out / "mine.txt").write_text("x")
    t0 = time.perf_counter()
    rc = main(["reproduce", "numerical", "--quick", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and one_line_error(err) and "not empty" in err and time.perf_counter() - t0 < 2.0
    assert os.listdir(out) == ["mine.txt"]
    rc = main(["reproduce", "numerical", "--quick", "--overwrite", "--out", str(out)])
    err = capsys.readouterr().err
    assert rc == 2 and one_line_error(err) and "mine.txt" in err  # not ours: never deleted
