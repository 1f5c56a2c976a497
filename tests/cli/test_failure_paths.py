"""The failure-path probe as a table.

Every case is one command (or one step-API call) that once gave a traceback, a silent
exit 0 or garbage.  Each must now end in one line naming what is wrong: exit 2 for bad
input, 3 for a divergence, 130 for Ctrl-C; no traceback, and nothing written (a result
folder that was there stays as it was).  The file runs against any source tree: with
``PYTHONPATH=/work/baseline/src`` the cases that were bugs there fail.
"""

from __future__ import annotations

import where  # tests/where.py: the tests folder and the repository
import contextlib
import io
import math
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario
from dobtsmc.cli import main

HERE = where.TESTS
SMALL_RECIPE = os.path.join(HERE, "data", "tune-small.toml")
FAST = ["--no-plots", "--format", "none", "--controller", "dobtsmc"]


def run_main(*args):
    """``main`` in-process: ``(exit code, stderr)``; argparse's SystemExit becomes its code."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:
            rc = exc.code
    return rc, err.getvalue()


def assert_one_line(err, *words):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert "Traceback" not in err, err[-2000:]
    assert len(lines) == 1, err[-2000:]
    for w in words:
        assert w in lines[0], lines[0]


def snapshot(folder):
    """Every file under ``folder`` with its bytes (``{}`` if it does not exist)."""
    found = {}
    for root, _, files in os.walk(folder):
        for name in files:
            path = os.path.join(root, name)
            with open(path, "rb") as fh:
                found[os.path.relpath(path, folder)] = fh.read()
    return found


# ----------------------------------------------------------------------------- simulate
# (sets, exit code, words of the one line); each on the numerical example, DOBTSMC alone
SIMULATE_CASES = {
    # item 3: a finite blow-up is divergence (a bound per plant state, docs/engine.md)
    "gain_1e308": (["controller.gain=1e308"], 3, ["diverged at t =", "plant state x1", "beyond its bound"]),
    "dob_L_1e12": (["observer.dob.L=1e12"], 3, ["diverged at t =", "plant state x"]),
    "dob_L_1e10": (["observer.dob.L=1e10"], 3, ["diverged at t =", "plant state x1", "beyond its bound"]),
    "gain_1e200": (["controller.gain=1e200", "sim.t_end=1"], 3, ["diverged at t =", "beyond its bound"]),
    # recorded at t = 0 and 20 s only: found at the end of the loop's first piece (32768 samples)
    "gain_1e308_sparse_record": (
        ["controller.gain=1e308", "sim.record_every=200000"],
        3,
        ["diverged at t = 3.2768 s", "beyond its bound"],
    ),
    # item 4: limits of the [sim] section
    "record_every_1e12": (["sim.record_every=1e12"], 2, ["sim.record_every", "at most the run's 200000 samples"]),
    "record_every_run_plus_1": (["sim.t_end=1", "sim.record_every=10001"], 2, ["sim.record_every", "10000"]),
    "delay_1e9": (["sim.delay=1000000000"], 2, ["sim.delay", "less than the run's 200000 samples"]),
    "delay_whole_run": (["sim.t_end=1", "sim.delay=10000"], 2, ["sim.delay", "never reaches the plant"]),
    # item 5: a run-time NaN names the disturbance that made it
    "log_t_nan": (['disturbance.d1="log(t - 0.1)"', "disturbance.d1_on=0"], 3, ["disturbance.d1", "nan"]),
    "log_t_after_switch_on": (['disturbance.d1="log(t - 6)"'], 3, ["disturbance.d1", "log(t - 6)"]),
    "sqrt_of_state": (['disturbance.d2="sqrt(x1 - 2)"'], 3, ["disturbance.d2", "sqrt(x1 - 2)"]),
    # item 5: an integer beyond Python's digit limit in --set
    "set_120kB_number": (["controller.gain=" + "1" * 120_000], 2, ["controller.gain = ", "120000 characters"]),
    # found by test_hardening's fuzzing: the base cannot change once merged in
    "set_base": (["base=[]"], 2, ["base = []", "the scenario's base"]),
    "set_base_eha": (["base='eha'"], 2, ["base = 'eha'", "the scenario's base"]),
    # the rerun probe: a reference calling a function with the wrong arguments was an unpacking traceback
    "reference_open_two_args": (["reference.r=\"open('x', 'w')\""], 2, ["reference.r", "open() is not allowed"]),
    "reference_atan2_one_arg": (['reference.r="atan2(t)"'], 2, ["reference.r", "atan2() with 1 arguments"]),
    # ... and a value nested thousands deep a RecursionError (repr of it, in the message)
    "set_nested_deep": (["a=" + "[" * 3000 + "]" * 3000], 2, ["a = "]),
}


@pytest.mark.parametrize("case", sorted(SIMULATE_CASES))
def test_simulate_failure_is_one_line(case, tmp_path):
    sets, code, words = SIMULATE_CASES[case]
    out = tmp_path / "out"
    args = ["simulate", "numerical", "--out", out, *FAST]
    for s in sets:
        args += ["--set", s]
    rc, err = run_main(*args)
    assert rc == code, err[-2000:]
    assert_one_line(err, *words)
    assert not out.exists()  # nothing written


def test_a_state_at_its_physical_limit_is_a_result(tmp_path):
    # Sec. 4.2: TSMC drives the EHA onto its end stop (x = 0.15 m) and rests there; the paper
    # reports that run, so the bound per state must not call it divergence.
    rc, err = run_main("simulate", "eha", "--out", tmp_path / "eha", "--no-plots", "--format", "none",
                       "--controller", "tsmc")  # fmt: skip
    assert rc == 0, err
    assert (tmp_path / "eha" / "metrics.json").exists()


def _user_plant(folder, scale_line):
    with open(os.path.join(HERE, "data", "myplant.py")) as fh:
        code = fh.read()
    (folder / "plant.py").write_text(code + "\n" + scale_line + "\n")
    (folder / "plant.toml").write_text('[plant]\nmodel = "user"\nfile = "plant.py"\nn = 2\nx0 = [1.0, -1.0]\n')
    return str(folder / "plant.toml")


def test_a_user_plant_declares_its_state_scale(tmp_path):
    # The numerical example as a user plant whose states are declared 1e-7 large: the bound is
    # 1e6 x 1e-7 = 0.1, and x1(0) = 1 is beyond it at once (the default scale, max(1, |x0|) = 1,
    # gives the ordinary run: test_core's user-plant test).
    from dobtsmc import SimulationDiverged, simulate

    sc = load_scenario(_user_plant(tmp_path, "STATE_SCALE = [1e-7, 1e-7]"), ["sim.t_end=0.01"])
    with pytest.raises(SimulationDiverged, match=r"at t = 0 s \(plant state x1 = 1, beyond its bound \+-0.1\)"):
        simulate(sc, "dobtsmc")


@pytest.mark.parametrize("line", ["STATE_SCALE = [1.0]", "STATE_SCALE = [1.0, -2.0]", "STATE_SCALE = 'big'"])
def test_a_bad_state_scale_is_one_line(line, tmp_path):
    rc, err = run_main("simulate", _user_plant(tmp_path, line), "--out", tmp_path / "out", *FAST)
    assert rc == 2
    assert_one_line(err, "STATE_SCALE", "2 positive numbers")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("source", ["/dev/zero", "folder"])
def test_a_scenario_that_is_not_a_regular_file(source, tmp_path):
    path = str(tmp_path) if source == "folder" else source
    rc, err = run_main("simulate", path, "--out", tmp_path / "out", *FAST)
    assert rc == 2
    assert_one_line(err, "scenario", "not a regular file")
    assert not (tmp_path / "out").exists()


HUGE_INT = "9" * 5000  # beyond Python's 4300-digit limit for int()


@pytest.mark.parametrize(
    "command,text,key",
    [
        ("simulate", f"[controller]\ngain = {HUGE_INT}\n", "scenario"),
        ("sweep", f'base = "numerical"\nsamples = {HUGE_INT}\n', "study"),
        ("tune", f'base = "numerical"\ntrials = {HUGE_INT}\n', "recipe"),
    ],
)
def test_a_file_with_a_5000_digit_integer(command, text, key, tmp_path):
    path = tmp_path / "huge.toml"
    path.write_text(text)
    rc, err = run_main(command, path, "--out", tmp_path / "out")
    assert rc == 2, err[-2000:]
    assert_one_line(err, "digit")
    assert not (tmp_path / "out").exists()


DEEP = "a = " + "[" * 3000 + "]" * 3000 + "\n"


@pytest.mark.parametrize(
    "command,text,key",
    [
        ("simulate", DEEP, "scenario"),
        ("show", "[sim." + ".".join(["a"] * 3000) + "]\nx = 1\n", "sim.a"),
        ("sweep", DEEP, "nested too deeply"),
        ("tune", DEEP, "recipe"),
    ],
)
def test_a_file_nested_thousands_deep(command, text, key, tmp_path):
    # the rerun probe: a RecursionError traceback from tomllib (or from the message's repr of the value)
    path = tmp_path / "deep.toml"
    path.write_text(text)
    rc, err = run_main(command, path, *([] if command == "show" else ["--out", tmp_path / "out"]))
    assert rc == 2, err[-2000:]
    assert_one_line(err, key)
    assert not (tmp_path / "out").exists()


def test_tune_refuses_bad_workers_before_writing(tmp_path):
    # the rerun probe: --workers 0 was refused only after tune.db, recipe.toml and trials/ had been made
    rc, err = run_main("tune", SMALL_RECIPE, "--out", tmp_path / "out", "--workers", "0", "--no-progress")
    assert rc == 2, err[-2000:]
    assert_one_line(err, "--workers")
    assert not (tmp_path / "out").exists()


@pytest.mark.parametrize("samples", ["1000000000", "200002", "1"])
def test_export_samples_beyond_the_run(samples, tmp_path):
    rc, err = run_main("export", "numerical", "--out", tmp_path / "ctl", "--samples", samples)
    assert rc == 2
    assert_one_line(err, "--samples")
    assert not (tmp_path / "ctl").exists()


def test_memory_check_honours_the_address_space_limit(tmp_path):
    # item 5: 3 x 2.4 GiB of records under `ulimit -v` 3 GB: refused before anything is allocated
    import resource

    limit = 3 * 10**9

    def cap():
        resource.setrlimit(resource.RLIMIT_AS, (limit, limit))

    out = tmp_path / "big"
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "dobtsmc.cli",
            "simulate",
            "numerical",
            "--set",
            "sim.t_end=2000",
            "--out",
            out,
            "--no-plots",
            "--format",
            "none",
        ],  # fmt: skip
        preexec_fn=cap,
        capture_output=True,
        text=True,
        timeout=600,
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert_one_line(proc.stderr, "sim.t_end", "ulimit -v")
    assert not out.exists()


SIMULATE_SHORT = ["simulate", "numerical", "--set", "sim.t_end=0.2", "--no-plots", "--no-report"]
SWEEP_FIG6 = ["sweep", "fig6", "--workers", "1", "--no-progress", "--no-report"]


@pytest.mark.parametrize(
    "limit, command", [(0, SIMULATE_SHORT), (4096, SIMULATE_SHORT), (0, SWEEP_FIG6), (4096, SWEEP_FIG6)]
)
def test_a_full_disk_leaves_nothing_behind(limit, command, tmp_path):
    # a file-size limit (RLIMIT_FSIZE) makes every write past `limit` bytes fail with EFBIG, as a full disk
    # fails with ENOSPC (Python ignores SIGXFSZ): at 0 B the temporary folder's marker itself cannot be
    # written, which once left an unmarked temporary folder beside --out that no later run removes (simulate) or
    # the new folder itself (sweep); at 4 kB a sweep's Parquet part fails, which once named neither --out nor a file
    import resource

    def cap():
        resource.setrlimit(resource.RLIMIT_FSIZE, (limit, limit))

    out = tmp_path / "out"
    args = [*command, "--out", out]
    proc = subprocess.run(
        [sys.executable, "-m", "dobtsmc.cli", *map(str, args)], preexec_fn=cap, capture_output=True, text=True
    )
    assert proc.returncode == 2, proc.stderr[-2000:]
    assert_one_line(proc.stderr, "--out", "File too large")
    assert sorted(os.listdir(tmp_path)) == [], os.listdir(tmp_path)


def test_memory_limits_read_the_address_space_limit():
    # what a run may allocate never exceeds the address-space limit (the machine has more free)
    code = (
        "import resource; resource.setrlimit(resource.RLIMIT_AS, (8 * 2**30, 8 * 2**30));"
        "from dobtsmc import scenario; print(scenario.available_memory() <= 8 * 2**30)"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=120)
    assert proc.stdout.strip() == "True", proc.stderr


# ----------------------------------------------------------------------------- tune --resume
def _tuning_folder(folder):
    """A tuning folder as ``tune`` leaves it: ``recipe.toml`` and an Optuna ``tune.db``."""
    import tomli_w

    from dobtsmc.analysis.tune import opened_study
    from dobtsmc.analysis.tune import load_recipe

    try:  # the manifest that marks the folder as tune's (dobtsmc.outdir; trees before it have none)
        from dobtsmc.outdir import open_store

        open_store(folder, "tune")
    except ImportError:
        os.makedirs(folder)
    with open(os.path.join(folder, "recipe.toml"), "w") as fh:
        fh.write(tomli_w.dumps(load_recipe(SMALL_RECIPE).to_dict()))
    with opened_study(folder):
        pass
    import sqlite3

    con = sqlite3.connect(os.path.join(folder, "tune.db"))  # everything into the main file
    con.execute("PRAGMA wal_checkpoint(TRUNCATE)")
    con.close()


def _truncate(db):
    size = os.path.getsize(db)
    with open(db, "r+b") as fh:
        fh.truncate(size // 3)


def _random(db):
    size = os.path.getsize(db)
    with open(db, "wb") as fh:
        fh.write(np.random.default_rng(0).bytes(size))


def _header(db):
    with open(db, "r+b") as fh:
        fh.write(b"\0" * 100)


def _recipe_latin1(folder):
    with open(os.path.join(folder, "recipe.toml"), "ab") as fh:
        fh.write(b"\n# r\xe9glage\n")


def _empty(db):
    open(db, "wb").close()


CORRUPTIONS = {"truncated": _truncate, "random_bytes": _random, "header_overwritten": _header, "empty": _empty}


@pytest.mark.parametrize("how", sorted(CORRUPTIONS) + ["recipe_not_utf8"])
def test_tune_resume_over_a_damaged_folder(how, tmp_path):
    folder = str(tmp_path / "tune")
    _tuning_folder(folder)
    if how == "recipe_not_utf8":
        _recipe_latin1(folder)
    else:
        CORRUPTIONS[how](os.path.join(folder, "tune.db"))
    before = snapshot(folder)
    rc, err = run_main("tune", SMALL_RECIPE, "--out", folder, "--resume", "--trials", "1", "--workers", "1")
    assert rc == 2, err[-3000:]
    assert_one_line(err, "--resume", "recipe.toml" if how == "recipe_not_utf8" else "tune.db")
    assert snapshot(folder) == before  # nothing written, nothing lost


def test_tune_resume_over_a_damaged_database_leaves_its_journal(tmp_path):
    # the rerun probe: a refused --resume opened tune.db read-write, so closing it checkpointed the WAL
    # (tune.db-wal, where SQLite keeps the latest trials) into the damaged file and deleted it
    folder = str(tmp_path / "tune")
    args = [SMALL_RECIPE, "--out", folder, "--trials", "1", "--workers", "1", "--no-progress", "--no-report"]
    subprocess.run([sys.executable, "-m", "dobtsmc.cli", "tune", *args], check=True, capture_output=True)
    db = os.path.join(folder, "tune.db")
    # a finished tuning closes tune.db (no WAL left); a killed one leaves its last commits in tune.db-wal:
    # a writer that dies without closing (os._exit) leaves the same
    killed = (
        "import os, sqlite3; con = sqlite3.connect(%r); con.execute('PRAGMA journal_mode=WAL'); "
        "con.execute('CREATE TABLE last_commit (x)'); con.commit(); os._exit(0)" % db
    )
    subprocess.run([sys.executable, "-c", killed], check=True)
    assert os.path.getsize(db + "-wal") > 0
    _truncate(db)
    before = {k: v for k, v in snapshot(folder).items() if not k.endswith("-shm")}  # -shm: SQLite's own index
    rc, err = run_main("tune", *args[:3], "--resume", "--trials", "2", "--workers", "1", "--no-progress")
    assert rc == 2, err[-3000:]
    assert_one_line(err, "--resume", "tune.db")
    assert {k: v for k, v in snapshot(folder).items() if not k.endswith("-shm")} == before


# ----------------------------------------------------------------------------- Ctrl-C
def _interrupt(args, after, sig=signal.SIGINT, **kw):
    proc = subprocess.Popen(
        [sys.executable, "-m", "dobtsmc.cli", *args],
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        start_new_session=True,
        **kw,
    )
    try:
        time.sleep(after)
        if proc.poll() is not None:
            pytest.skip(f"the command ended within {after} s, before the interrupt")
        os.killpg(proc.pid, sig)  # a terminal's Ctrl-C reaches the whole process group
        rc = proc.wait(timeout=60)
        time.sleep(1.0)  # a worker that outlives the command would write now
        return rc, proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()


# While the interpreter imports the package (the first ~1.2 s on a loaded machine, less on a quiet
# one).  Later, as the pool's workers start, a worker forked just before the interrupt could print a
# FileNotFoundError from multiprocessing's fork server after the sweep had gone (about 1 in 10 tries
# at 2 s).  The cause, a Ctrl-C inside the pool's start leaving a forked worker unregistered, is
# fixed at the source (executors.run_pool holds Ctrl-C while the workers start); the signature stays
# an expected failure in case another window shows it, and every other outcome is checked strictly.
FORKSERVER_RACE = ("multiprocessing/forkserver.py", "SemLock._rebuild", "FileNotFoundError")
# With an empty engine cache the interrupt can land in a numba compile, inside llvmlite's ctypes
# callback, which prints "Exception ignored" and swallows it (the sweep then ran on).  The CLI's
# unraisable hook now sends the signal again once the callback has returned (test below); a guard.
NUMBA_SWALLOWED = ("Exception ignored on calling ctypes callback", "KeyboardInterrupt")


LEAK = """
import os, sys
from dobtsmc.cli import QUIET_RESOURCE_TRACKER
from dobtsmc.analysis.study.executors import mp_context
if sys.argv[1] == "quiet":
    sys.warnoptions.append(QUIET_RESOURCE_TRACKER)  # what the console entry point does
lock = mp_context().Lock()  # a semaphore registered with the resource tracker, never unregistered
os._exit(0)
"""


@pytest.mark.parametrize("mode", ["loud", "quiet"])
def test_the_command_line_silences_the_resource_trackers_leak_warning(mode):
    # the CI failure this guards: a Ctrl-C in a sweep's pool start left a semaphore that the tracker
    # reported at exit in 4 lines of UserWarning after the one line of the interrupt
    # run() reads stderr to its end: the tracker holds it open until it has exited (and warned)
    out = subprocess.run([sys.executable, "-c", LEAK, mode], capture_output=True, text=True, timeout=120)
    err = out.stderr
    if mode == "loud":  # the test can fail: without the filter the tracker does warn
        assert "leaked semaphore" in err, err
    else:
        assert err.strip() == "", err


FORKSERVER_START = """
import os, signal, sys, time
from multiprocessing import forkserver
from dobtsmc.analysis.study.executors import mp_context, start_forkserver
real = forkserver.ensure_running
def ensure_running():
    os.kill(os.getpid(), signal.SIGINT)  # a Ctrl-C while the fork server starts
    real()
forkserver.ensure_running = ensure_running
try:
    start_forkserver(mp_context())
    time.sleep(0.5)
    print("lost")
except KeyboardInterrupt:
    print("raised")
"""


def test_a_ctrl_c_while_the_fork_server_starts_is_not_lost():
    # the CI failure this guards: Ctrl-C at 0.8 s into a sweep landed while the fork server started with
    # SIGINT ignored; it was dropped and the sweep ran to its end (exit 0).  One thread, as in the CLI.
    env = dict(os.environ, OPENBLAS_NUM_THREADS="1")
    out = subprocess.run([sys.executable, "-c", FORKSERVER_START], capture_output=True, text=True, env=env, timeout=120)
    assert out.stdout.strip() == "raised", out.stdout + out.stderr


@pytest.mark.parametrize("after", [0.3, 0.8])
def test_ctrl_c_in_the_first_second_of_a_sweep(after, tmp_path):
    rc, err = _interrupt(["sweep", "fig6", "--out", str(tmp_path / "sw"), "--no-progress", "--workers", "2"], after)
    if all(sig in err for sig in NUMBA_SWALLOWED):
        pytest.xfail("the known swallowed Ctrl-C: it arrived inside llvmlite's ctypes callback during a compile")
    assert rc == 130, err[-3000:]
    if all(sig in err for sig in FORKSERVER_RACE):
        pytest.xfail("the known fork-server race: a worker started just before the interrupt")
    assert_one_line(err, "dobtsmc: interrupted")


@pytest.mark.parametrize("command", ["simulate", "tune", "reproduce"])
def test_ctrl_c_while_a_command_starts(command, tmp_path):
    args = {
        "simulate": ["simulate", "eha", "--out", str(tmp_path / "o")],
        "tune": ["tune", SMALL_RECIPE, "--out", str(tmp_path / "o"), "--workers", "1"],
        "reproduce": ["reproduce", "numerical", "--out", str(tmp_path / "o"), "--quick"],
    }[command]
    rc, err = _interrupt(args, 0.5)
    assert rc == 130, err[-3000:]
    # reproduce has no --no-progress: on a quiet machine its first progress line ("[ 1/9] ...")
    # is out before 0.5 s; what is checked is that the interrupt itself adds one line, no traceback
    err = "\n".join(ln for ln in err.splitlines() if not ln.startswith("[")) if command == "reproduce" else err
    assert_one_line(err, "dobtsmc: interrupted")


@pytest.mark.parametrize("command", ["simulate", "sweep"])
def test_sigterm_cleans_up_as_ctrl_c_does(command, tmp_path):
    # the rerun probe: SIGTERM (a service manager, `timeout`, `kill`) killed the command outright: the sweep's
    # pool semaphores were left to the resource tracker's warning; now the cleanup of a Ctrl-C, exit 143
    out = tmp_path / "o"
    args = {
        "simulate": ["simulate", "eha", "--set", "sim.t_end=200", "--out", str(out), "--no-plots", "--no-report"],
        "sweep": ["sweep", "fig6", "--out", str(out), "--no-progress", "--workers", "2", "--no-report"],
    }[command]
    rc, err = _interrupt(args, {"simulate": 1.2, "sweep": 2.5}[command], sig=signal.SIGTERM, cwd=str(tmp_path))
    assert rc == 143, err[-3000:]
    assert_one_line(err, "dobtsmc: ")
    left = sorted(os.listdir(tmp_path))  # no temporary beside --out; --out absent, or complete (a quiet
    assert left == [] or (left == ["o"] and (out / ".dobtsmc.json").exists())  # machine's sweep ends by 2.5 s)


SWALLOWED_CTRL_C = """
import signal, sys, time, weakref
from dobtsmc import cli
sys.unraisablehook = cli._unraisable  # what cli.entry installs
class Thing:
    pass
thing = Thing()
ref = weakref.ref(thing, lambda _: signal.raise_signal(signal.SIGINT))  # Ctrl-C lands in a weakref callback
try:
    del thing
    for _ in range(200):
        time.sleep(0.01)
    print("ran on")
except KeyboardInterrupt:
    print("interrupted")
"""


def test_a_ctrl_c_python_cannot_raise_is_delivered_again():
    # the rerun probe: Ctrl-C at 4 s in `tune` landed in SQLAlchemy's weakref callback (and NUMBA_SWALLOWED
    # above: in llvmlite's ctypes callback while numba compiles); Python prints "Exception ignored" and
    # the command ran on.  The CLI's unraisable hook sends the signal again once that code has returned.
    proc = subprocess.run([sys.executable, "-c", SWALLOWED_CTRL_C], capture_output=True, text=True, timeout=120)
    assert proc.stdout.strip() == "interrupted", proc.stdout + proc.stderr
    assert "Traceback" not in proc.stderr and "Exception ignored" not in proc.stderr, proc.stderr


@pytest.mark.slow
@pytest.mark.parametrize("after", [3.0, 4.5])
def test_ctrl_c_on_dask(after, tmp_path):
    pytest.importorskip("distributed")
    # Where the signal lands among Dask's starting processes varies from run to run (a known residual
    # race): up to 3 attempts; a deterministic regression still fails all three.
    failures = []
    for attempt in range(3):
        args = ["sweep", "fig6", "--out", str(tmp_path / f"sw{attempt}"), "--no-progress", "--dask", "local"]
        rc, err = _interrupt(args + ["--workers", "1"], after)
        mine = [ln for ln in err.splitlines() if ln.startswith("dobtsmc")]
        clean = rc == 130 and "Traceback" not in err and len(mine) == 1 and mine[0].startswith("dobtsmc: interrupted")
        if clean:
            return
        failures.append((rc, err[-1500:]))
    pytest.fail(f"3 attempts, none clean: {failures}")


# ----------------------------------------------------------------------------- the step API (5a)
@pytest.fixture(scope="module")
def numerical():
    return load_scenario("numerical")


def _controller(sc, **kw):
    from dobtsmc.controllers.discrete import DiscreteController

    return DiscreteController(sc, "dobtsmc", **kw)


def _fresh(sc):
    ctl = _controller(sc)
    ctl.reset(np.array([1.0, -1.0]))
    return ctl


STEP_CASES = {
    "scenario_as_string": (lambda sc: _controller("numerical"), "scenario"),
    "state_before_reset": (lambda sc: _controller(sc).state, "state"),
    "huge_measurement": (lambda sc: _fresh(sc).step(0.0, [1e308, 0.0]), "y"),
    "set_state_nan": (lambda sc: _fresh(sc).set_state(np.full(_fresh(sc).state.size, math.nan)), "state"),
    "sign_exact": (lambda sc: _controller(load_scenario("numerical", ["controller.sign='exact'"])), "controller.sign"),
    "complex_measurement": (lambda sc: _fresh(sc).step(0.0, [1 + 2j, 0.0]), "y"),
    "dict_measurement": (lambda sc: _fresh(sc).step(0.0, {"x1": 1.0, "x2": 0.0}), "y"),
    "string_measurement": (lambda sc: _fresh(sc).step(0.0, "1.0, 0.0"), "y"),
    "string_time": (lambda sc: _fresh(sc).step("0", [1.0, 0.0]), "t"),
    "nan_time": (lambda sc: _fresh(sc).step(math.nan, [1.0, 0.0]), "t"),
    "complex_first_measurement": (lambda sc: _controller(sc).reset([1j, 0.0]), "y0"),
    # the rerun probe (benchmarks/probe_failure_paths.py): a state whose ring-buffer position is out of range
    # made the kernel write past the state (heap corruption, a crash at random later); t0, r; a name for simulate
    "set_state_ring_position_huge": (lambda sc: _with_ring_position(sc, 1e308), "state"),
    "set_state_ring_position_fraction": (lambda sc: _with_ring_position(sc, 0.5), "state"),
    "set_state_ring_position_negative": (lambda sc: _with_ring_position(sc, -1.0), "state"),
    "reset_t0_nan": (lambda sc: _controller(sc).reset([1.0, -1.0], math.nan), "t0"),
    "r_without_a_reference": (lambda sc: _fresh(sc).step(0.0, [1.0, -1.0], r=0.5), "r"),
    "simulate_a_name": (lambda sc: _simulate_name(), "scenario"),
}


def _with_ring_position(sc, k):
    ctl = _fresh(sc)
    state = ctl.state
    state[ctl.layout.constants()["S_HIDX"]] = k
    ctl.set_state(state)


def _simulate_name():
    from dobtsmc import simulate

    simulate("numerical", "dobtsmc")


@pytest.mark.parametrize("case", sorted(STEP_CASES))
def test_step_api_bad_argument_is_one_line(case, numerical):
    call, name = STEP_CASES[case]
    with pytest.raises(ConfigError) as info:
        call(numerical)
    assert info.value.key == name
    assert "\n" not in str(info.value)


def test_step_api_huge_measurement_leaves_the_state(numerical):
    ctl = _fresh(numerical)
    u0 = ctl.step(0.0, np.array([1.0, -1.0]))
    before = ctl.state
    with pytest.raises(ConfigError):
        ctl.step(1e-4, np.array([1e308, 0.0]))
    assert np.array_equal(ctl.state, before)  # refused whole: the next good sample continues
    hold = _controller(numerical, on_nonfinite="hold")
    hold.reset(np.array([1.0, -1.0]))
    assert hold.step(0.0, np.array([1.0, -1.0])) == u0
    assert hold.step(1e-4, np.array([1e308, 0.0])) == u0  # the last good u
    assert math.isfinite(hold.step(2e-4, np.array([1.0, -1.0])))


# ----------------------------------------------------------------------------- the loops outside the engine
def test_python_control_loop_has_the_bound():
    ct = pytest.importorskip("control")
    from dobtsmc import SimulationDiverged
    from dobtsmc.interop.control import closed_loop

    sc = load_scenario("numerical", ["controller.gain=1e308", "sim.t_end=0.01", "sim.observer=discrete"])
    sys_, x0 = closed_loop(sc, "dobtsmc")
    with pytest.raises(SimulationDiverged, match="beyond its bound"):
        ct.input_output_response(sys_, np.arange(sc.nsteps + 1) * sc.dt, 0, x0)
