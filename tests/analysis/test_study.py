"""Studies: identical numbers on every executor, resume after SIGKILL, failed runs, bad input."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time

import numpy as np
import pyarrow.parquet as pq
import pytest

from dobtsmc.analysis.study import builtin_studies, load_study, run_study
from dobtsmc.cli import main
from dobtsmc.errors import ConfigError

SMALL = {
    "name": "small",
    "base": "numerical",
    "seed": 11,
    "samples": 3,
    "controllers": ["tsmc", "dobtsmc"],
    "set": {"sim.t_end": 1.0, "noise.level": [1e-3, 1e-3]},
    "grid": {"observer.dob.L": [1.0, 4.0]},
    "random": [
        {"key": "noise.seed", "distribution": "uniform", "low": 0, "high": 10**6, "integer": True},
        {"key": "plant.x0", "index": 0, "distribution": "normal", "mean": 1.0, "std": 0.1},
    ],
    "metrics": {"keep": ["settle_time_s", "x1_band", "d1_error_band", "u_tv_per_s", "x1_peak"]},
    "plots": {"enabled": False},
}


def assert_same_table(a, b):
    """Bit-identical values (NaN equal to NaN, null equal to null), same columns and types."""
    assert a.schema.equals(b.schema)
    assert a.num_rows == b.num_rows
    for name in a.column_names:
        x, y = a.column(name), b.column(name)
        assert x.null_count == y.null_count and x.is_null().equals(y.is_null()), name
        if x.type == "double":
            xa = x.to_numpy(zero_copy_only=False)
            ya = y.to_numpy(zero_copy_only=False)
            assert np.array_equal(xa.view(np.int64), ya.view(np.int64)) or np.array_equal(xa, ya, equal_nan=True), name
        else:
            assert x.equals(y), name


def live_in_group(pgid):
    """Processes of group ``pgid`` that are alive (zombies, left unreaped by a minimal init, do not count)."""
    if not os.path.isdir("/proc/self"):
        return []
    live = []
    for pid in filter(str.isdigit, os.listdir("/proc")):
        try:
            with open(f"/proc/{pid}/stat") as fh:
                fields = fh.read().rsplit(")", 1)[1].split()
        except OSError:
            continue
        if int(fields[2]) == pgid and fields[0] != "Z":
            live.append(int(pid))
    return live


@pytest.mark.slow
def test_same_table_with_1_worker_2_workers_and_dask(tmp_path):
    import distributed  # noqa: F401  (installed by the test extras: a missing install must fail, not skip)

    r1 = run_study(SMALL, tmp_path / "w1", workers=1, progress=False)
    r2 = run_study(SMALL, tmp_path / "w2", workers=2, progress=False)
    rd = run_study(SMALL, tmp_path / "dask", dask="local", workers=2, progress=False)
    assert r1.table.num_rows == 6 * 2 and r1.n_failed == 0
    assert_same_table(r1.table, r2.table)
    assert_same_table(r1.table, rd.table)
    assert_same_table(r1.table, pq.read_table(tmp_path / "dask" / "results.parquet"))
    # the draws are those of the run index alone, and shared across grid points (common_draws)
    st = load_study(SMALL)
    t = r1.table.to_pydict()
    for row in range(r1.table.num_rows):
        vals, _ = st.run_values(t["run"][row])
        assert t["noise.seed"][row] == vals["noise.seed"] and t["plant.x0[0]"][row] == vals["plant.x0[0]"]
    assert st.run_values(1)[0]["noise.seed"] == st.run_values(1 + st.samples)[0]["noise.seed"]
    assert st.run_values(0)[0]["noise.seed"] != st.run_values(1)[0]["noise.seed"]
    # a map-like callable (scipy style) gives the same table too
    rm = run_study(SMALL, tmp_path / "map", workers=map, progress=False)
    assert_same_table(r1.table, rm.table)
    for f in ("study.toml", "summary.csv", "summary.md"):
        assert (tmp_path / "w2" / f).is_file()
    assert load_study(str(tmp_path / "w2" / "study.toml")).prepared() == r2.study


@pytest.mark.slow
def test_sigkill_then_resume_runs_every_index_exactly_once(tmp_path):
    study = tmp_path / "slow.toml"
    study.write_text(
        textwrap.dedent("""
        name = "slow"
        base = "numerical"
        seed = 5
        samples = 24
        chunk = 1
        controllers = ["tsmc", "dobtsmc"]
        [set]
        "sim.t_end" = 2.0
        [[random]]
        key = "noise.seed"
        distribution = "uniform"
        low = 0
        high = 1000
        integer = true
        [metrics]
        keep = ["x1_band", "u_tv_per_s"]
        [plots]
        enabled = false
    """)
    )
    out = tmp_path / "out"
    parts = out / "parts"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dobtsmc.cli",
            "sweep",
            str(study),
            "--out",
            str(out),
            "--workers",
            "2",
            "--no-progress",
        ],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.time() + 60
        while time.time() < deadline and proc.poll() is None:
            if parts.is_dir() and any(p.suffix == ".parquet" for p in parts.iterdir()):
                break
            time.sleep(0.02)
        assert proc.poll() is None, proc.stderr.read().decode()
        os.kill(proc.pid, signal.SIGKILL)  # the parent only: its pool workers must exit by themselves
        proc.wait()
        deadline = time.time() + 15
        while live_in_group(proc.pid) and time.time() < deadline:
            time.sleep(0.1)
        assert not live_in_group(proc.pid), "pool workers outlived the killed sweep"
    finally:
        try:
            os.killpg(proc.pid, signal.SIGKILL)
        except ProcessLookupError:
            pass
        proc.stderr.close()
    before = {p.name: p.read_bytes() for p in parts.iterdir() if p.suffix == ".parquet"}
    done_before = {r for name in before for r in pq.read_table(parts / name).column("run").to_pylist()}
    assert 1 <= len(done_before) < 24
    assert not (out / "results.parquet").exists()

    with pytest.raises(ConfigError, match="--resume"):  # not without --resume
        run_study(str(study), out, workers=1, progress=False)
    res = run_study(str(study), out, workers=1, resume=True, progress=False)
    assert res.n_ran == 24 - len(done_before)
    runs = res.table.column("run").to_pylist()
    assert sorted(runs) == sorted(list(range(24)) * 2)  # every run exactly once per controller
    for name, data in before.items():  # finished parts were neither recomputed nor rewritten
        assert (parts / name).read_bytes() == data
    # the resumed numbers are those of an uninterrupted sweep
    fresh = run_study(str(study), tmp_path / "fresh", workers=1, progress=False)
    assert_same_table(res.table, fresh.table)
    # resuming a finished sweep computes nothing
    assert run_study(str(study), out, workers=1, resume=True, progress=False).n_ran == 0


def test_diverging_run_is_recorded_with_its_status(tmp_path):
    raw = {
        "name": "div",
        "base": "numerical",
        "controllers": ["tsmc", "dobtsmc"],
        "set": {"sim.t_end": 0.5},
        "grid": {"plant.x0": [[1.0, -1.0], [800.0, 0.0], [0.5, 0.0]]},  # exp(800) = inf in eq. (38)
        "metrics": {"keep": ["x1_band", "u_peak"]},
        "save_series": True,
    }
    res = run_study(raw, tmp_path / "o", workers=1, progress=False)
    t = res.table.to_pydict()
    status = dict(zip(zip(t["run"], t["controller"]), t["status"]))
    assert status == {
        (0, "tsmc"): "ok",
        (0, "dobtsmc"): "ok",
        (1, "tsmc"): "diverged",
        (1, "dobtsmc"): "diverged",
        (2, "tsmc"): "ok",
        (2, "dobtsmc"): "ok",
    }
    assert res.statuses["diverged"] == 2 and res.n_failed == 2
    reasons = [r for r, s in zip(t["reason"], t["status"]) if s == "diverged"]
    assert all("diverged" in r for r in reasons)
    assert all(v is None for v, s in zip(t["x1_band_lo"], t["status"]) if s == "failed")
    assert res.n_failed == 2
    series = sorted(os.listdir(tmp_path / "o" / "series"))
    assert series == ["run0000000-dobtsmc.csv", "run0000000-tsmc.csv", "run0000002-dobtsmc.csv", "run0000002-tsmc.csv"]
    for f in ("dist_x1_band_lo.png", "summary.md"):
        assert (tmp_path / "o" / f).is_file()


def test_invalid_draw_is_recorded_as_failed(tmp_path):
    raw = {
        "name": "bad-draws",
        "base": "numerical",
        "controllers": ["dobtsmc"],
        "seed": 1,
        "samples": 8,
        "set": {"sim.t_end": 0.2},
        "metrics": {"keep": ["u_peak"]},
        "plots": {"enabled": False},
        "random": [{"key": "observer.dob.L", "distribution": "normal", "mean": 0.5, "std": 1.0}],
    }
    res = run_study(raw, tmp_path / "o", workers=1, progress=False)
    t = res.table.to_pydict()
    for L, s, r in zip(t["observer.dob.L"], t["status"], t["reason"]):
        assert (s == "ok") == (L > 0), (L, s, r)
        assert s == "ok" or "invalid draw" in r and "observer.dob.L" in r
    assert 0 < res.n_failed < 8


@pytest.mark.parametrize(
    "text, where",
    [
        ('base = "numerical"\n[grid]\n"observer.dob.LL" = [1.0]\n', "observer.dob.LL"),
        ('base = "numerical"\n[grid]\n"observer.dob.L" = [1.0, -2.0]\n', "grid.observer.dob.L"),
        ('base = "numerical"\n[grid]\n"plant.x0[5]" = [1.0]\n', "grid.plant.x0[5]"),
        ('base = "numerical"\nsamples = 4\n[[random]]\nkey = "noise.seed"\ndistribution = "poisson"\n', "distribution"),
        (
            'base = "numerical"\n[[random]]\nkey = "noise.seed"\ndistribution = "uniform"\nlow = 0\nhigh = 9\n'
            "integer = true\n",
            "samples",
        ),
        (
            'base = "numerical"\nsamples = 2\n[[random]]\nkey = "noise.seed"\ndistribution = "uniform"\nlow = 0\n'
            "high = 9\n",
            "noise.seed = 4.5: must be an integer",
        ),
        ('base = "numerical"\ncontrollers = ["pdi"]\n', "controllers"),
        ('base = "nosuch"\n', "base"),
        ('base = "numerical"\ngird = {}\n', "gird"),
        ('base = "numerical"\n[metrics]\nkeep = ["x9_band"]\n', "metrics.keep"),
        ('base = "numerical"\n[grid\n', "TOML"),
    ],
)
def test_invalid_study_is_a_clear_error_with_exit_code_2(tmp_path, capsys, text, where):
    f = tmp_path / "bad.toml"
    f.write_text(text)
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("dobtsmc: error: ") and where in err, err
    assert not (tmp_path / "o" / "results.parquet").exists()


def test_bad_command_line_values(tmp_path, capsys):
    f = tmp_path / "ok.toml"
    f.write_text('base = "numerical"\n[set]\n"sim.t_end" = 0.01\n[plots]\nenabled = false\n')
    assert main(["sweep", str(tmp_path / "missing.toml"), "--out", str(tmp_path / "o")]) == 2
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--dask", "not an address"]) == 2
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "0"]) == 2
    assert "--workers" in capsys.readouterr().err
    assert main(["sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress"]) == 0
    other = tmp_path / "other.toml"
    other.write_text('base = "numerical"\nseed = 3\n[set]\n"sim.t_end" = 0.01\n[plots]\nenabled = false\n')
    assert main(["sweep", str(other), "--out", str(tmp_path / "o"), "--resume", "--no-progress"]) == 2
    assert "different study" in capsys.readouterr().err


def test_builtin_studies_validate():
    assert {"fig6", "eha-montecarlo"} <= set(builtin_studies())
    f6 = load_study("fig6")
    assert f6.n_runs == 60 and f6.controllers == ("dobtsmc",)
    assert [a.values for a in f6.grid] == [(1.0, 3.0, 5.0)]
    sc = f6.scenario
    assert sc["noise"]["level"] == [5e-3, 5e-3] and sc["noise"]["kind"] == "variance"
    assert sc["sim"]["dt"] == 0.01 and sc["observer"]["dob"]["z0"] == [1.0, 0.5, 0.0]
    mc = load_study("eha-montecarlo")
    assert mc.n_runs >= 1000 and set(mc.controllers) == {"tsmc", "esosmc", "dobtsmc"}
    assert mc.scenario["plant"]["variation"] == "random"
    assert {a.key for a in mc.random} == {"plant.variation_seed", "noise.seed"}
    # the resolved study round-trips through its TOML
    import tomllib

    assert load_study(tomllib.loads(mc.to_toml())) == mc


@pytest.mark.slow
def test_running_scheduler_address_returns_series_to_the_client(tmp_path):
    import distributed
    import logging

    raw = dict(SMALL, samples=2, save_series=True, controllers=["dobtsmc"])
    with distributed.LocalCluster(
        n_workers=2,
        threads_per_worker=1,
        processes=False,
        host="127.0.0.1",
        protocol="tcp",
        dashboard_address=None,
        silence_logs=logging.ERROR,
    ) as cluster:
        with pytest.raises(ConfigError, match="--workers"):
            run_study(raw, tmp_path / "x", dask=cluster.scheduler_address, workers=2, progress=False)
        rd = run_study(raw, tmp_path / "remote", dask=cluster.scheduler_address, progress=False)
    r1 = run_study(raw, tmp_path / "local", workers=1, progress=False)
    assert_same_table(r1.table, rd.table)
    names = sorted(os.listdir(tmp_path / "remote" / "series"))
    assert names == sorted(os.listdir(tmp_path / "local" / "series")) and len(names) == 4
    for n in names:  # written by the client from the results the workers sent back
        assert (tmp_path / "remote" / "series" / n).read_bytes() == (tmp_path / "local" / "series" / n).read_bytes()


@pytest.mark.slow
def test_fig6_claim(tmp_path):
    from dobtsmc.report.fig6 import FIGURE, fig6_claim

    c = fig6_claim(str(tmp_path), workers=2, progress=False)
    # the verdict follows from the table by the claim's rule, recomputed here from the rows: every run
    # ran, so it is comparable; reproduced iff, over L = 1, 3, 5, the median convergence time strictly
    # falls and the median peak and noise RMS strictly rise (the paper's ordering)
    t = pq.read_table(tmp_path / "fig6" / "results.parquet").to_pydict()
    medians = {
        m: [float(np.median([x for L_, x in zip(t["observer.dob.L"], t[m]) if L_ == L])) for L in (1, 3, 5)]
        for m in ("est_conv_time_s", "est_peak", "est_noise_rms")
    }
    assert {L: c["values"]["median_per_L"][L]["est_peak"] for L in ("1", "3", "5")} == dict(
        zip(("1", "3", "5"), medians["est_peak"])
    )
    ordered = medians["est_conv_time_s"][0] > medians["est_conv_time_s"][1] > medians["est_conv_time_s"][2] and all(
        medians[m][0] < medians[m][1] < medians[m][2] for m in ("est_peak", "est_noise_rms")
    )
    assert c["id"] == "num.L_tradeoff" and c["verdict"] == ("reproduced" if ordered else "not reproduced")
    assert set(c["values"]["median_per_L"]) == {"1", "3", "5"} and c["values"]["n_failed"] == 0
    assert (tmp_path / FIGURE).is_file() and (tmp_path / "fig6" / "results.parquet").is_file()
    assert pq.read_table(tmp_path / "fig6" / "results.parquet").num_rows == 60
