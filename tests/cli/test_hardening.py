"""Every bad input gets one line and exit 2 (130 for an interrupt), found before compiling."""

import where  # tests/where.py: the tests folder and the repository
import contextlib
import io
import os
import textwrap
import time

import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from dobtsmc import ConfigError, load_scenario
from dobtsmc.cli import main


def ctrl_c(proc):
    """Ctrl-C to a running CLI subprocess (its whole process group): ``(exit code, seconds to exit, stderr)``."""
    import signal

    try:
        assert proc.poll() is None, "the command ended before the interrupt"
        os.killpg(proc.pid, signal.SIGINT)  # Ctrl-C reaches the whole process group
        t0 = time.time()
        rc = proc.wait(timeout=30)
        return rc, time.time() - t0, proc.stderr.read().decode()
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
        proc.stderr.close()


def run_main(*args):
    """``main`` in-process: (exit code, stdout, stderr); argparse's SystemExit becomes its code."""
    out, err = io.StringIO(), io.StringIO()
    with contextlib.redirect_stdout(out), contextlib.redirect_stderr(err):
        try:
            rc = main(list(args))
        except SystemExit as exc:
            rc = exc.code
    return rc, out.getvalue(), err.getvalue()


def one_line(err):
    lines = [ln for ln in err.splitlines() if ln.strip()]
    return len(lines) == 1 and "Traceback" not in err


# ----------------------------------------------------------------------------- user plants
PLANT_TOML = """\
[plant]
model = "user"
file = "{file}"
n = 2
x0 = [1.0, -1.0]
"""

BAD_PLANTS = {
    "reads_past_state": (
        "def f(x, t):\n    return -x[0] - x[2]\n\ndef g(x, t):\n    return 1.0\n",
        "plant.f",
        2,
        "IndexError",
    ),
    "name_error": (
        "def f(x, t):\n    return -x[0] - damping * x[1]\n\ndef g(x, t):\n    return 1.0\n",
        "plant.f",
        2,
        "NameError",
    ),
    "wrong_signature": ("def f(x):\n    return -x[0]\n\ndef g(x, t):\n    return 1.0\n", "plant.f", 1, "(x, t)"),
    "g_zero": ("def f(x, t):\n    return -x[0]\n\n\ndef g(x, t):\n    return 0.0\n", "plant.g", 5, "g != 0"),
    "nan": (
        "import math\n\ndef f(x, t):\n    return math.nan\n\ndef g(x, t):\n    return 1.0\n",
        "plant.f",
        3,
        "finite",
    ),
    "not_a_number": ("def f(x, t):\n    return x\n\ndef g(x, t):\n    return 1.0\n", "plant.f", 1, "one number"),
    "syntax": ("def f(x, t)\n    return 1.0\n", "plant.file", 1, "SyntaxError"),
    "raises_on_import": ("\n\nraise RuntimeError('no')\n", "plant.file", 3, "RuntimeError"),
}


@pytest.mark.parametrize("case", sorted(BAD_PLANTS))
def test_bad_user_plant_is_one_line_naming_file_and_line(tmp_path, case):
    code, key, line, what = BAD_PLANTS[case]
    plant = tmp_path / f"{case}.py"
    plant.write_text(code)
    scen = tmp_path / f"{case}.toml"
    scen.write_text(PLANT_TOML.format(file=plant.name))
    t0 = time.perf_counter()
    rc, out, err = run_main("simulate", str(scen), "--out", str(tmp_path / "out"))
    assert time.perf_counter() - t0 < 2.0  # found before compiling
    assert rc == 2 and one_line(err), err
    assert f"{key} = " in err and f"{plant}:{line}" in err and what in err
    assert not (tmp_path / "out").exists()


@pytest.mark.slow  # a compile attempt: about 10-40 s
def test_numba_compile_failure_is_one_line(tmp_path):
    plant = tmp_path / "numbafail.py"
    plant.write_text(
        "import fractions\n\n\ndef f(x, t):\n    return float(fractions.Fraction(1, 3)) * x[0]\n\n\n"
        "def g(x, t):\n    return 1.0\n"
    )
    scen = tmp_path / "numbafail.toml"
    scen.write_text(PLANT_TOML.format(file=plant.name) + "[sim]\nt_end = 0.01\n")
    rc, out, err = run_main("simulate", str(scen), "--controller", "tsmc", "--out", str(tmp_path / "out"))
    assert rc == 2 and one_line(err), err
    assert f"{plant}:5" in err and "numba cannot compile" in err and "Fraction" in err
    assert not (tmp_path / "out").exists()


def test_numba_compile_failure_from_the_python_api_is_one_error(tmp_path):
    from dobtsmc import simulate

    plant = tmp_path / "numbafail_api.py"
    plant.write_text(
        "import fractions\n\n\ndef f(x, t):\n    return float(fractions.Fraction(1, 7)) * x[0]\n\n\n"
        "def g(x, t):\n    return 1.0\n"
    )
    scen = tmp_path / "numbafail_api.toml"
    scen.write_text(PLANT_TOML.format(file=plant.name) + "[sim]\nt_end = 0.01\n")
    with pytest.raises(ConfigError) as info:
        simulate(load_scenario(str(scen)), "tsmc")
    msg = str(info.value)
    assert info.value.__cause__ is None and info.value.__suppress_context__  # not numba's traceback
    assert len(msg.splitlines()) == 1 and f"{plant}:5" in msg and "numba cannot compile" in msg and "Fraction" in msg


# ----------------------------------------------------------------------------- expressions and values
BAD_VALUES = [
    ("disturbance.d1=sin(t, 2)", "disturbance.d1", "takes 1 argument"),
    ("disturbance.d1=atan2(t)", "disturbance.d1", "takes 2 arguments"),
    ("disturbance.d1=1/0", "disturbance.d1", "divides by zero"),
    ("disturbance.d2=x1/(3-3)", "disturbance.d2", "divides by zero"),
    ("disturbance.d1=log(0)*t", "disturbance.d1", "domain"),
    ("disturbance.d1=exp(1000)", "disturbance.d1", "overflows"),
    ("disturbance.d1=" + "1" * 400, "disturbance.d1", "400 digits"),
    ("disturbance.d1=" + "+".join(["t"] * 2000), "disturbance.d1", "nested more than"),
    ("disturbance.d1=" + "(" * 300 + "t" + ")" * 300, "disturbance.d1", "nest"),
    ("disturbance.d1=" + "t+" * 6000 + "t", "disturbance.d1", "characters long"),
    ("sim.t_end=1e308", "sim.t_end", "RK4 steps"),
    ("sim.dt=1e-300", "sim.t_end", "RK4 steps"),
    ("sim.substeps=1e9", "sim.t_end", "RK4 steps"),
    ("sim.t_end=1e5", "sim.t_end", "RK4 steps"),
    ("sim.t_end=1.00005", "sim.t_end", "whole number of samples"),
    ("metrics.window=[30, 40]", "metrics.window", "no recorded sample"),
    ("sim.dtt=1", "sim.dtt", "did you mean 'sim.dt'"),
    ("controler.T=1", "controler.T", "did you mean 'controller'"),
]


@pytest.mark.parametrize("item,key,what", BAD_VALUES)
def test_bad_value_is_one_line_at_load(item, key, what):
    rc, out, err = run_main("show", "numerical", "--set", item)
    assert rc == 2 and one_line(err), err
    assert err.startswith(f"dobtsmc: error: {key} = ") and what in err
    assert len(err) < 1200  # the value is quoted in part only


def test_t_end_not_whole_samples_is_refused_not_rounded():
    with pytest.raises(ConfigError, match="use 0.6 or 1.2"):
        load_scenario("numerical", ["sim.t_end=1", "sim.dt=0.6"])
    assert load_scenario("numerical", ["sim.t_end=1.2", "sim.dt=0.6"]).nsteps == 2


def test_many_steps_with_record_every_are_refused():
    with pytest.raises(ConfigError, match="RK4 steps"):
        load_scenario("numerical", ["sim.t_end=1e5", "sim.record_every=1000"])


def test_memory_is_checked_before_allocating(monkeypatch):
    import dobtsmc.scenario.memory as memory

    monkeypatch.setattr(memory, "available_memory", lambda: 100 * 2**20)  # 100 MiB
    with pytest.raises(ConfigError) as exc:
        load_scenario("numerical", ["sim.t_end=100"])  # 1e6 samples x 15 columns = 114 MiB
    msg = str(exc.value)
    assert "GiB" in msg and "available" in msg and "sim.record_every = " in msg
    load_scenario("numerical", ["sim.t_end=100", "sim.record_every=10"])  # what it suggests fits


def test_huge_value_is_quoted_in_part():
    rc, out, err = run_main("show", "numerical", "--set", "sim.observer=" + "x" * 1_000_000)
    assert rc == 2 and one_line(err) and len(err) < 1500 and "1000002 characters" in err


def test_scenario_not_utf8(tmp_path):
    f = tmp_path / "latin1.toml"
    f.write_bytes('description = "Régulation"\n'.encode("latin-1"))
    rc, out, err = run_main("show", str(f))
    assert rc == 2 and one_line(err) and "UTF-8" in err and str(f) in err


def test_unknown_scenario_and_controller_get_did_you_mean(tmp_path):
    rc, _, err = run_main("show", "numercal")
    assert rc == 2 and "did you mean 'numerical'" in err
    rc, _, err = run_main("simulate", "numerical", "--controller", "dobsmc", "--out", str(tmp_path / "o"))
    assert rc == 2 and "did you mean 'dobtsmc'" in err


# ----------------------------------------------------------------------------- small things
def test_version_and_study_listing():
    from dobtsmc import __version__

    rc, out, _ = run_main("--version")
    assert rc == 0 and out.strip() == f"dobtsmc {__version__}"
    rc, out, _ = run_main("sweep", "--list")
    assert rc == 0 and "fig6" in out and "eha-montecarlo" in out
    rc, out, _ = run_main("sweep", "--help")
    assert rc == 0 and "fig6" in out and "eha-montecarlo" in out
    rc, out, _ = run_main("sweep", "--show", "fig6")
    assert rc == 0 and 'base = "numerical"' in out


def test_docs_name_no_source_paths_and_no_machine_paths():
    root = os.path.join(where.TESTS, "..")
    docs = [
        os.path.join("docs", f)
        for f in os.listdir(os.path.join(root, "docs"))
        if os.path.isfile(os.path.join(root, "docs", f))
    ]
    for name in ["README.md"] + docs:
        text = open(os.path.join(root, name)).read()
        assert "src/dobtsmc/studies" not in text and "src/dobtsmc/scenarios" not in text, name
        assert "/work/" not in text and "/home/" not in text, name


def test_interrupt_is_printed_once(monkeypatch, tmp_path):
    import dobtsmc.analysis.study as study

    def interrupted(payload, make_chunks):
        raise KeyboardInterrupt
        yield  # a generator, like the real executors

    monkeypatch.setattr(study.executors, "run_serial", interrupted)
    f = tmp_path / "s.toml"
    f.write_text('base = "numerical"\ncontrollers = ["tsmc"]\n[set]\n"sim.t_end" = 0.01\n[plots]\nenabled = false\n')
    rc, out, err = run_main("sweep", str(f), "--out", str(tmp_path / "o"), "--workers", "1", "--no-progress")
    assert rc == 130
    assert err.count("interrupted") == 1 and one_line(err), err


# ----------------------------------------------------------------------------- sweeps
TINY = (
    'base = "numerical"\ncontrollers = ["tsmc"]\n[set]\n"sim.t_end" = 0.01\n'
    '[grid]\n"observer.dob.L" = [1.0, 2.0]\n[plots]\nenabled = false\n'
)


def tiny_sweep(tmp_path, *extra):
    f = tmp_path / "tiny.toml"
    f.write_text(TINY)
    return run_main("sweep", str(f), "--out", str(tmp_path / "sw"), "--workers", "1", "--no-progress", *extra)


def test_sweep_folder_lock_refuses_a_second_sweep(tmp_path):
    import fcntl

    rc, out, err = tiny_sweep(tmp_path)  # a sweep folder (its manifest says so; a user's folder is refused)
    assert rc == 0, err
    with open(tmp_path / "sw" / ".lock", "w") as fh:
        fh.write("4242")
        fh.flush()
        fcntl.flock(fh.fileno(), fcntl.LOCK_EX | fcntl.LOCK_NB)  # as a running sweep holds it
        rc, out, err = tiny_sweep(tmp_path, "--resume")
    assert rc == 2 and one_line(err) and "in use by another sweep (process 4242)" in err
    rc, out, err = tiny_sweep(tmp_path, "--resume")  # released: runs
    assert rc == 0, err


def test_truncated_part_on_resume_names_the_way_out(tmp_path):
    rc, out, err = tiny_sweep(tmp_path)
    assert rc == 0, err
    part = sorted((tmp_path / "sw" / "parts").iterdir())[0]
    part.write_bytes(part.read_bytes()[:40])
    rc, out, err = tiny_sweep(tmp_path, "--resume")
    assert rc == 2 and one_line(err) and str(part) in err and "delete it" in err


def test_corrupt_study_toml_on_resume(tmp_path):
    rc, out, err = tiny_sweep(tmp_path)
    assert rc == 0
    (tmp_path / "sw" / "study.toml").write_text("name = [unclosed\n")
    rc, out, err = tiny_sweep(tmp_path, "--resume")
    assert rc == 2 and one_line(err) and "study.toml" in err and "not a readable study" in err


def test_failed_dask_connection_leaves_no_folder(tmp_path, monkeypatch):
    distributed = pytest.importorskip("distributed")

    def refuse(*a, **k):
        raise OSError("Timed out trying to connect")

    monkeypatch.setattr(distributed, "Client", refuse)
    rc, out, err = run_main(
        "sweep",
        str(_write_tiny(tmp_path)),
        "--out",
        str(tmp_path / "sw"),
        "--dask",
        "tcp://127.0.0.1:9",
        "--no-progress",
    )
    assert rc == 2 and one_line(err) and "cannot connect" in err
    assert not (tmp_path / "sw").exists()  # so the retry is not refused


def _write_tiny(tmp_path):
    f = tmp_path / "tiny.toml"
    f.write_text(TINY)
    return f


def test_huge_grid_is_refused_by_size_first(tmp_path):
    f = tmp_path / "huge.toml"
    values = ", ".join(str(float(i + 1)) for i in range(50_000))
    f.write_text(f'base = "numerical"\n[grid]\n"observer.dob.L" = [{values}]\n"controller.T" = [{values}]\n')
    t0 = time.perf_counter()
    rc, out, err = run_main("sweep", str(f), "--out", str(tmp_path / "o"), "--no-progress")
    assert time.perf_counter() - t0 < 5.0
    assert rc == 2 and one_line(err) and "2.5e+09 runs" in err and not (tmp_path / "o").exists()


# ----------------------------------------------------------------------------- fuzz
KEYS = [
    "sim.dt",
    "sim.t_end",
    "sim.substeps",
    "sim.record_every",
    "sim.observer",
    "plant.x0",
    "controller.c",
    "controller.alpha",
    "controller.T",
    "controller.gain",
    "controller.sign",
    "controller.run",
    "observer.dob.L",
    "observer.dob.lambda",
    "observer.dob.z0",
    "observer.eso.a1",
    "noise.level",
    "noise.kind",
    "noise.seed",
    "metrics.window",
    "metrics.settle_band",
    "metrics.settle_until",
    "disturbance.d1",
    "disturbance.d2",
    "disturbance.d1_on",
    "controller.dobtsmc.T",
    "plant.model",
    "base",
    "sim",
    "sim.dt.x",
    "nosuch.key",
    "plant.n",
    "plant.file",
    "plant.f",
    "plant.mismatched_channels",
    "plant.nominal.m",
    "plant.variation",
    "plant.variation_signs",
    "plant.variation_seed",
    "disturbance.delta2",
    "observer.eso.z0",
    "controller.esosmc.alpha",
]
NUMBERS = st.one_of(
    st.integers(min_value=-(10**30), max_value=10**30),
    st.floats(allow_nan=True, allow_infinity=True),
    st.sampled_from(["1e308", "1e-300", "-0.0", "nan", "inf", "1e9", "0"]),
)
ATOMS = st.one_of(
    st.sampled_from(["t", "x1", "x2", "x3", "pi", "e", "0", "1", "2.5", "1e308", "1" * 30, "y"]),
    st.integers(min_value=0, max_value=10**6).map(str),
)
FUNCS = ["sin", "cos", "exp", "log", "sqrt", "atan2", "min", "max", "abs", "sign", "floor", "open", "__import__"]


def _expr(children):
    return st.one_of(
        st.tuples(children, st.sampled_from(["+", "-", "*", "/", "**", "%", "//", "<<", " if t else "]), children).map(
            lambda p: f"({p[0]}{p[1]}{p[2]})"
        ),
        st.tuples(st.sampled_from(FUNCS), st.lists(children, min_size=0, max_size=3)).map(
            lambda p: f"{p[0]}({', '.join(p[1])})"
        ),
        children.map(lambda c: f"-{c}"),
    )


EXPRESSIONS = st.recursive(ATOMS, _expr, max_leaves=12)
VALUES = st.one_of(
    NUMBERS.map(str),
    EXPRESSIONS,
    st.lists(NUMBERS, max_size=4).map(lambda v: "[" + ", ".join(str(x) for x in v) + "]"),
    st.text(max_size=20),
    st.sampled_from(
        [
            '"exact"',
            '"remark3"',
            "[]",
            "{a = 1}",
            "true",
            "[[1, 2], [3]]",
            '"user"',
            '"random"',
            '"signs"',
            "3",
            '"x.py"',
        ]
    ),
)


@settings(max_examples=300, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(
    st.sampled_from(["numerical", "eha"]), st.lists(st.tuples(st.sampled_from(KEYS), VALUES), min_size=1, max_size=3)
)
def test_fuzz_scenario_values_and_expressions(base, items):
    args = ["show", base]
    for key, value in items:
        args += ["--set", f"{key}={value}"]
    rc, out, err = run_main(*args)
    assert rc in (0, 2, 3), (rc, err)
    assert "Traceback" not in err and "Traceback" not in out
    if rc == 2:
        assert one_line(err), err


@settings(max_examples=150, deadline=None)
@given(EXPRESSIONS)
def test_fuzz_expressions_parse_or_refuse(text):
    from dobtsmc.expr import compile_expression

    try:
        src = compile_expression("disturbance.d1", text, 2)
    except ConfigError as exc:
        assert "\n" not in str(exc) and str(exc).startswith("disturbance.d1 = ")
        return
    compile(src, "<expr>", "eval")  # valid Python source for the engine


def test_fuzz_scenario_files(tmp_path):
    """Random bytes and near-TOML as a scenario file: one line, exit 2, never a traceback."""
    import random

    rng = random.Random(11)
    base = textwrap.dedent("""\
        base = "numerical"
        [sim]
        t_end = 6.0
        dt = 1e-3
        [disturbance]
        d1 = "1 + 0.3*cos(2*t) - sin(t)"
        d1_on = 2.0
        [metrics]
        window = [3.0, 6.0]
        """).encode()
    for i in range(60):
        data = bytearray(base)
        for _ in range(rng.randint(1, 6)):
            pos = rng.randrange(len(data))
            data[pos : pos + 1] = bytes([rng.randrange(256)])
        f = tmp_path / f"f{i}.toml"
        f.write_bytes(bytes(data))
        rc, out, err = run_main("show", str(f))
        assert rc in (0, 2) and "Traceback" not in err, (bytes(data), err)
        if rc == 2:
            assert one_line(err), err


@pytest.mark.slow
def test_stopping_the_pool_does_not_wait_for_busy_workers():
    """Closing the pool generator mid-sweep (as Ctrl-C does) terminates the workers within the bound."""
    import dobtsmc.analysis.study as study

    st_ = study.load_study(
        {
            "base": "numerical",
            "controllers": ["dobtsmc"],
            "chunk": 1,
            "set": {"sim.t_end": 100.0, "sim.record_every": 1000},
            "grid": {"observer.dob.L": [1.0, 2.0, 3.0, 4.0, 5.0, 6.0]},
            "plots": {"enabled": False},
        }
    ).prepared()
    payload = {
        "study": st_.to_toml(),
        "metric_columns": list(st_.metric_columns),
        "plant_param_names": [],
        "series_dir": None,
        "return_series": False,
    }
    it = study.run_pool(payload, lambda n: [[i] for i in range(st_.n_runs)], 2)
    first = next(it)  # one chunk done, the others running (each takes about a second)
    assert first["rows"][0]["status"] == "ok"
    t0 = time.perf_counter()
    it.close()
    took = time.perf_counter() - t0
    assert took < study.POOL_STOP_S + 1.0
    assert took < 0.5 * first["busy_s"], (took, first["busy_s"])  # terminated, not waited for


def test_study_keys_get_did_you_mean(tmp_path):
    f = tmp_path / "s.toml"
    f.write_text('base = "numerical"\nsampels = 3\n')
    rc, _, err = run_main("sweep", str(f), "--out", str(tmp_path / "o"))
    assert rc == 2 and one_line(err) and "did you mean 'samples'" in err
    f.write_text('base = "numerical"\n[grid]\n"observer.dob.LL" = [1.0]\n')
    rc, _, err = run_main("sweep", str(f), "--out", str(tmp_path / "o"))
    assert rc == 2 and one_line(err) and "did you mean 'L'" in err
    rc, _, err = run_main("sweep", "fig7", "--out", str(tmp_path / "o"))
    assert rc == 2 and "did you mean 'fig6'" in err and not (tmp_path / "o").exists()


@pytest.mark.slow
def test_ctrl_c_on_a_running_sweep_exits_130_printed_once(tmp_path):
    import subprocess
    import sys

    f = tmp_path / "slow.toml"
    f.write_text(
        'base = "numerical"\ncontrollers = ["dobtsmc"]\nchunk = 1\n[set]\n"sim.t_end" = 40.0\n'
        '"sim.record_every" = 100\n[grid]\n"observer.dob.L" = [1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 7.0, 8.0]\n'
        "[plots]\nenabled = false\n"
    )
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [sys.executable, "-m", "dobtsmc.cli", "sweep", str(f), "--out", str(out), "--workers", "2", "--no-progress"],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.time() + 90
        while time.time() < deadline and proc.poll() is None:
            if (out / "parts").is_dir() and any(p.suffix == ".parquet" for p in (out / "parts").iterdir()):
                break
            time.sleep(0.02)
    finally:
        rc, took, err = ctrl_c(proc)
    assert rc == 130 and took < 10, (rc, took, err)
    assert err.count("interrupted") == 1 and "Traceback" not in err and "--resume" in err, err


def test_ctrl_c_inside_one_run_exits_130_within_a_second(tmp_path):
    import subprocess
    import sys

    from dobtsmc import simulate

    simulate(load_scenario("numerical", ["sim.t_end=0.01"]), "dobtsmc")  # the engine is compiled: the loop runs
    out = tmp_path / "out"
    proc = subprocess.Popen(
        [
            sys.executable,
            "-m",
            "dobtsmc.cli",
            "simulate",
            "numerical",
            "--controller",
            "dobtsmc",
            "--set",
            "sim.t_end=5000",
            "--set",
            "sim.record_every=1000",
            "--no-plots",
            "--out",
            str(out),
        ],
        start_new_session=True,
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
    )
    try:
        deadline = time.time() + 60
        while time.time() < deadline and not [p for p in tmp_path.iterdir() if p.name.startswith(".dobtsmc")]:
            time.sleep(0.02)  # the result folder is reserved just before the engine loads
        time.sleep(1.5)  # loaded and inside the compiled loop (5 * 10^7 samples: tens of seconds)
    finally:
        rc, took, err = ctrl_c(proc)
    assert rc == 130 and took < 1.5, (rc, took, err)
    assert one_line(err) and "interrupted" in err, err
    assert not out.exists() and not [p for p in tmp_path.iterdir() if p.name.startswith(".dobtsmc")]


def test_sweep_series_as_parquet_read_back(tmp_path):
    from dobtsmc import SimulationResult

    f = tmp_path / "series.toml"
    f.write_text('save_series = true\nseries_format = "parquet"\n' + TINY)
    rc, out, err = run_main("sweep", str(f), "--out", str(tmp_path / "sw"), "--workers", "1", "--no-progress")
    assert rc == 0, err
    files = sorted((tmp_path / "sw" / "series").iterdir())
    assert [p.name for p in files] == ["run0000000-tsmc.parquet", "run0000001-tsmc.parquet"]
    res = SimulationResult.from_parquet(str(files[1]))
    assert res.controller == "tsmc" and res.scenario["observer"]["dob"]["L"] == 2.0 and res.t[-1] == 0.01


def test_division_by_zero_during_the_run_is_one_line(tmp_path):
    # not constant, so not found when loaded: t - 1 reaches 0 at the sample t = 1 (numba raises)
    rc, out, err = run_main(
        "simulate",
        "numerical",
        "--controller",
        "tsmc",
        "--set",
        "disturbance.d2=1/(t-1)",
        "--set",
        "sim.t_end=2",
        "--no-plots",
        "--out",
        str(tmp_path / "o"),
    )
    assert rc == 2 and one_line(err), err
    assert "disturbance.d2 = '1/(t-1)'" in err and "divided by zero" in err and not (tmp_path / "o").exists()


def test_divergence_from_an_infinite_disturbance_names_it(tmp_path):
    rc, out, err = run_main(
        "simulate",
        "numerical",
        "--controller",
        "tsmc",
        "--set",
        "disturbance.d2=1e300*exp(t)",
        "--set",
        "sim.t_end=1",
        "--no-plots",
        "--out",
        str(tmp_path / "o"),
    )
    assert rc == 3 and one_line(err), err
    assert "caused by disturbance.d2 = '1e300*exp(t)'" in err and not (tmp_path / "o").exists()
    from dobtsmc.expr import value_at

    assert value_at("1 + 0.3*cos(2*t) - sin(t)", 0.0) == 1.3 and value_at("x1 + t", 1.0) is None
    assert value_at("exp(1000*t)", 1.0) == float("inf")
