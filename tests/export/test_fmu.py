"""The FMI 2.0 co-simulation FMU (dobtsmc.export.fmu) replayed through FMPy.

Runs on a hand-written stand-in export (tests/standin_export.py: same C interface as
``dobtsmc export``, a trivial law) so it does not wait for the exporter; the last test
exports the numerical example with ``dobtsmc.export.export_controller`` once it exists.
"""

from __future__ import annotations

import importlib
import os
import shutil
import subprocess
import sys

import where  # tests/where.py: the tests folder and the repository
import zipfile

import numpy as np
import pytest

fmpy = pytest.importorskip("fmpy")
from fmpy.fmi2 import (  # noqa: E402
    FMU2Slave,
    fmi2CallbackAllocateMemoryTYPE,
    fmi2CallbackFreeMemoryTYPE,
    fmi2CallbackFunctions,
    fmi2CallbackLoggerTYPE,
)
from fmpy.validation import validate_fmu  # noqa: E402

from dobtsmc.errors import ConfigError  # noqa: E402
from dobtsmc.export.fmu import FmuBuildError, build_fmu  # noqa: E402

sys.path.insert(0, where.TESTS)
import standin_export  # noqa: E402


pytestmark = pytest.mark.skipif(shutil.which("gcc") is None, reason="building an FMU needs gcc")

PREFIX = "ctl"
REL = 1e-12


@pytest.fixture(scope="module", params=["double", "single"])
def standin(request, tmp_path_factory):
    """A stand-in export (P.h, P.c, P_vectors.csv) with its FMU built: (folder, fmu path, vectors)."""
    out = str(tmp_path_factory.mktemp(f"standin-{request.param}"))
    standin_export.write_standin(out, PREFIX, request.param)
    fmu = build_fmu(out, PREFIX, list(standin_export.NAMES), standin_export.TS, f"stand-in ({request.param})")
    return out, fmu, read_vectors(os.path.join(out, f"{PREFIX}_vectors.csv"))


def read_vectors(path: str) -> tuple[list[str], np.ndarray]:
    with open(path) as fh:
        header = fh.readline().strip().split(",")
    if header[0] != "t" or header[-1] != "u":
        raise ValueError(f"{path}: header {header} is not t,<y names...>,u")
    return header[1:-1], np.loadtxt(path, delimiter=",", skiprows=1, ndmin=2)


def replay(fmu: str, names: list[str], rows: np.ndarray, ts: float, **kw) -> np.ndarray:
    """FMPy's co-simulation of the FMU fed the golden y columns; returns the recorded u (t = 0..N Ts)."""
    signals = np.zeros(len(rows), dtype=[("time", np.float64)] + [(n, np.float64) for n in names])
    signals["time"] = rows[:, 0]
    for j, n in enumerate(names):
        signals[n] = rows[:, 1 + j]
    res = fmpy.simulate_fmu(
        fmu,
        start_time=0.0,
        stop_time=len(rows) * ts,
        step_size=ts,
        output_interval=ts,
        input=signals,
        output=["u"],
        **kw,
    )
    if len(res) != len(rows) + 1:
        raise AssertionError(f"FMPy recorded {len(res)} points for {len(rows)} samples")
    np.testing.assert_allclose(res["time"], np.arange(len(rows) + 1) * ts, rtol=0, atol=1e-9 * ts)
    return res["u"]


def rel_err(u: np.ndarray, ref: np.ndarray) -> float:
    """max |u - ref| over max |ref| (relative to the signal's peak, not per sample)."""
    return float(np.max(np.abs(u - ref)) / np.max(np.abs(ref)))


def test_validate_fmu_finds_no_problem(standin):
    _, fmu, _ = standin
    assert validate_fmu(fmu) == []


def test_model_description(standin):
    _, fmu, _ = standin
    md = fmpy.read_model_description(fmu)
    assert md.fmiVersion == "2.0" and md.coSimulation.modelIdentifier == PREFIX
    assert md.coSimulation.canHandleVariableCommunicationStepSize is False
    assert float(md.defaultExperiment.stepSize) == standin_export.TS
    by_name = {v.name: v for v in md.modelVariables}
    for n in standin_export.NAMES:
        v = by_name[n]
        assert (v.causality, v.variability, float(v.start)) == ("input", "continuous", 0.0)
    assert by_name["u"].causality == "output"
    assert [o.variable.name for o in md.outputs] == ["u"]
    assert [o.variable.name for o in md.initialUnknowns] == ["u"]
    assert md.outputs[0].dependencies == []  # no direct feedthrough: u changes only in doStep
    assert float(by_name["Ts"].start) == standin_export.TS
    with zipfile.ZipFile(fmu) as zf:
        names = set(zf.namelist())
    assert {
        f"sources/{PREFIX}.c",
        f"sources/{PREFIX}.h",
        f"sources/{PREFIX}_fmi2.c",
        "sources/fmi2Functions.h",
        f"binaries/linux64/{PREFIX}.so",
        "modelDescription.xml",
    } <= names


def test_replay_reproduces_golden_u_one_sample_late(standin):
    """u_k computed in doStep(t_k) is recorded by FMPy at t_{k+1}: naive comparison is off by one sample."""
    _, fmu, (names, rows) = standin
    u = replay(fmu, names, rows, standin_export.TS)
    golden = rows[:, -1]
    assert u[0] == 0.0  # nothing computed before the first doStep
    assert rel_err(u[:-1], golden) > 1e-4  # naive, sample by sample: wrong
    assert rel_err(u[1:], golden) <= REL  # shifted by one sample: the golden u


def test_step_other_than_ts_is_refused_with_a_message(standin, tmp_path):
    _, fmu, (names, rows) = standin
    with pytest.raises(Exception, match="fmi2DoStep"):
        replay(fmu, names, rows, 2 * standin_export.TS)
    messages = []
    s = _slave(fmpy.extract(fmu, str(tmp_path / "fmu")), "h", messages)
    try:
        _start(s, rows[0, 1:3])
        with pytest.raises(Exception):
            s.doStep(currentCommunicationPoint=0.0, communicationStepSize=2 * standin_export.TS)
    finally:
        s.freeInstance()
    assert [m for st, m in messages if st == 3 and "sampled at Ts = 0.001 s" in m], messages


def test_nonfinite_input_is_passed_on_with_a_warning(standin, tmp_path):
    _, fmu, (_, rows) = standin
    ys = rows[:50, 1:3].copy()
    ys[10, 0] = np.nan
    messages = []
    s = _slave(fmpy.extract(fmu, str(tmp_path / "fmu")), "nan", messages)
    try:
        _start(s, ys[0])
        u = _run([s], [ys], len(ys))[0]
    finally:
        s.terminate()
        s.freeInstance()
    assert np.isnan(u[10]) and np.all(np.isfinite(u[:10]))  # the stand-in law propagates NaN: P_step decides
    assert [m for st, m in messages if st == 1 and "input 0 is not finite at t = 0.01" in m], messages


def _slave(unzipdir: str, name: str, messages: list | None = None) -> FMU2Slave:
    """An instance; with ``messages``, logging on and every (status, message) appended to it.

    The callbacks are our own, not FMPy's logger proxy: the proxy has one global slot,
    which keeps pointing at a freed callback once an instance given a logger is gone.
    """
    md = fmpy.read_model_description(unzipdir)
    s = FMU2Slave(guid=md.guid, unzipDirectory=unzipdir, modelIdentifier=PREFIX, instanceName=name)
    if messages is None:
        s.instantiate()
        return s

    def logger(env, instance, status, category, message):
        messages.append((status, message.decode()))

    cb = fmi2CallbackFunctions()
    cb.logger = fmi2CallbackLoggerTYPE(logger)
    cb.allocateMemory = fmi2CallbackAllocateMemoryTYPE(fmpy.calloc)
    cb.freeMemory = fmi2CallbackFreeMemoryTYPE(fmpy.free)
    s.instantiate(callbacks=cb, loggingOn=True)
    return s


def _start(s: FMU2Slave, y0) -> None:
    s.setupExperiment(startTime=0.0)
    s.enterInitializationMode()
    s.setReal([0, 1], list(y0))
    s.exitInitializationMode()


def _run(slaves, inputs, n: int) -> list[list[float]]:
    """Step every slave n times, interleaved; slave i is fed inputs[i][k] at step k."""
    out = [[] for _ in slaves]
    for k in range(n):
        for i, s in enumerate(slaves):
            s.setReal([0, 1], list(inputs[i][k]))
            s.doStep(currentCommunicationPoint=k * standin_export.TS, communicationStepSize=standin_export.TS)
            out[i].append(s.getReal([2])[0])
    return out


def test_time_grid_checks(standin, tmp_path):
    """Rounded steps late in a long run pass; a step of 1.001 Ts or a skipped sample is refused."""
    _, fmu, (_, rows) = standin
    ts, t0 = standin_export.TS, 1e4
    s = _slave(fmpy.extract(fmu, str(tmp_path / "fmu")), "grid")
    try:
        s.setupExperiment(startTime=t0)
        s.enterInitializationMode()
        s.exitInitializationMode()
        for k in range(100):  # FMPy's grid: h = (t0 + (k+1) Ts) - (t0 + k Ts)
            s.doStep(currentCommunicationPoint=t0 + k * ts, communicationStepSize=(t0 + (k + 1) * ts) - (t0 + k * ts))
        with pytest.raises(Exception):
            s.doStep(currentCommunicationPoint=t0 + 100 * ts, communicationStepSize=1.001 * ts)
        with pytest.raises(Exception):
            s.doStep(currentCommunicationPoint=t0 + 101 * ts, communicationStepSize=ts)  # t_100 skipped
        s.doStep(currentCommunicationPoint=t0 + 100 * ts, communicationStepSize=ts)
    finally:
        s.terminate()
        s.freeInstance()


def _reference(ys: np.ndarray, precision: str) -> list[float]:
    init, step = standin_export._law(precision)
    st = init(ys[0])
    return [step(st, y) for y in ys]


def test_two_instances_do_not_interfere(standin, tmp_path):
    out, fmu, (_, rows) = standin
    precision = "single" if "single" in out else "double"
    unzipdir = fmpy.extract(fmu, str(tmp_path / "fmu"))
    n = 500
    ya, yb = rows[:n, 1:3], -3.0 * rows[:n, 1:3][::-1].copy()
    a, b = _slave(unzipdir, "a"), _slave(unzipdir, "b")
    try:
        _start(a, ya[0])
        _start(b, yb[0])
        ua, ub = _run([a, b], [ya, yb], n)
        assert ua == _reference(ya, precision) and ub == _reference(yb, precision)
        a.reset()  # reset restarts from a new first measurement
        _start(a, yb[0])
        assert _run([a], [yb], n)[0] == ub
    finally:
        for s in (a, b):
            s.terminate()
            s.freeInstance()


def test_closed_loop_cosimulation_reproduces_the_vectors(standin, tmp_path):
    """Controller FMU + the stand-in's plant (double integrator, ZOH) stepped by a master: the golden run."""
    _, fmu, (_, rows) = standin
    ts = standin_export.TS
    s = _slave(fmpy.extract(fmu, str(tmp_path / "fmu")), "loop")
    x1, x2 = standin_export.X0
    got = []
    try:
        _start(s, (x1, x2))
        for k in range(len(rows)):
            s.setReal([0, 1], [x1, x2])
            s.doStep(currentCommunicationPoint=k * ts, communicationStepSize=ts)
            u = s.getReal([2])[0]  # u_k, held over [t_k, t_k+1)
            got.append((k * ts, x1, x2, u))
            x1, x2 = x1 + ts * x2 + 0.5 * ts * ts * u, x2 + ts * u
    finally:
        s.terminate()
        s.freeInstance()
    assert np.array_equal(np.array(got), rows)


@pytest.mark.skipif(shutil.which("cmake") is None, reason="fmpy.build needs cmake")
def test_fmpy_rebuilds_the_binary_from_sources(standin, tmp_path):
    from fmpy.build import build_platform_binary

    _, fmu, (names, rows) = standin
    unzipdir = fmpy.extract(fmu, str(tmp_path / "fmu"))
    shutil.rmtree(os.path.join(unzipdir, "binaries"))
    (tmp_path / "build").mkdir()
    build_platform_binary(unzipdir, build_dir=str(tmp_path / "build"))
    assert os.path.isfile(os.path.join(unzipdir, "binaries", "linux64", f"{PREFIX}.so"))
    u = replay(unzipdir, names, rows, standin_export.TS)
    assert rel_err(u[1:], rows[:, -1]) <= REL


def test_sources_compile_cleanly(standin, tmp_path):
    _, fmu, _ = standin
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(tmp_path)
    src = tmp_path / "sources"
    proc = subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-Wall",
            "-Wextra",
            "-pedantic",
            "-Werror",
            "-fsyntax-only",
            "-I",
            str(src),
            str(src / f"{PREFIX}_fmi2.c"),
            str(src / f"{PREFIX}.c"),
        ],
        capture_output=True,
        text=True,
    )
    assert proc.returncode == 0, proc.stderr


DRIVER = r"""
#include <math.h>
#include <stdio.h>
#include <stdlib.h>
#include "fmi2Functions.h"
static void logger(fmi2ComponentEnvironment e, fmi2String n, fmi2Status s, fmi2String c, fmi2String m, ...) {
    (void)e; (void)n; (void)c; printf("log %d %s\n", (int)s, m);
}
int main(int argc, char **argv) {
    fmi2CallbackFunctions cb = {logger, calloc, free, NULL, NULL};
    FILE *f = fopen(argv[2], "r");
    char line[512];
    double t, y[2], ug, u, worst = 0.0, yb[2];
    const fmi2ValueReference vin[2] = {0, 1}, vu = 2, bad = 99;
    fmi2FMUstate st = NULL;
    long k = 0;
    fmi2Component a, b;
    (void)argc;
    if (fmi2Instantiate("x", fmi2CoSimulation, "{wrong}", "", &cb, 0, 1) != NULL) return 10;
    a = fmi2Instantiate("a", fmi2CoSimulation, argv[1], "", &cb, 0, 1);
    b = fmi2Instantiate("b", fmi2CoSimulation, argv[1], "", &cb, 0, 1);
    if (a == NULL || b == NULL || f == NULL || fgets(line, sizeof line, f) == NULL) return 11;
    if (fmi2DoStep(a, 0.0, 1e-3, fmi2True) != fmi2Error) return 12;           /* before initialization */
    while (fscanf(f, "%lf,%lf,%lf,%lf", &t, &y[0], &y[1], &ug) == 4) {
        yb[0] = -y[1]; yb[1] = 2.0 * y[0];
        if (k == 0) {
            fmi2SetupExperiment(a, fmi2False, 0.0, 0.0, fmi2False, 0.0);
            fmi2SetupExperiment(b, fmi2False, 0.0, 0.0, fmi2False, 0.0);
            fmi2EnterInitializationMode(a); fmi2EnterInitializationMode(b);
            fmi2SetReal(a, vin, 2, y); fmi2SetReal(b, vin, 2, yb);
            fmi2ExitInitializationMode(a); fmi2ExitInitializationMode(b);
        }
        fmi2SetReal(a, vin, 2, y); fmi2SetReal(b, vin, 2, yb);
        if (fmi2DoStep(b, t, 1e-3, fmi2True) != fmi2OK || fmi2DoStep(a, t, 1e-3, fmi2True) != fmi2OK) return 13;
        fmi2GetReal(a, &vu, 1, &u);
        if (!(fabs(u - ug) <= worst)) worst = fabs(u - ug);
        ++k;
    }
    if (fmi2DoStep(a, t + 1e-3, 2e-3, fmi2True) != fmi2Error) return 14;
    if (fmi2GetReal(a, &bad, 1, &u) != fmi2Error || fmi2SetReal(a, &vu, 1, &u) != fmi2Error) return 15;
    if (fmi2GetFMUstate(a, &st) != fmi2Error) return 16;
    if (fmi2Reset(a) != fmi2OK || fmi2DoStep(a, 0.0, 1e-3, fmi2True) != fmi2Error) return 17;
    fmi2Terminate(a); fmi2Terminate(b);
    fmi2FreeInstance(a); fmi2FreeInstance(b);
    fclose(f);
    printf("samples %ld max_abs_diff %.17g\n", k, worst);
    return 0;
}
"""


@pytest.mark.skipif(sys.platform != "linux", reason="sanitizers as set up on Linux")
def test_wrapper_under_address_and_ub_sanitizers(standin, tmp_path):
    """The wrapper's C, driven directly (two instances, misuse) under -fsanitize=address,undefined."""
    out, fmu, (_, rows) = standin
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(tmp_path)
    src = tmp_path / "sources"
    (tmp_path / "driver.c").write_text(DRIVER)
    exe = tmp_path / "driver"
    build = subprocess.run(
        [
            "gcc",
            "-std=c99",
            "-g",
            "-fsanitize=address,undefined",
            "-fno-sanitize-recover=all",
            "-I",
            str(src),
            "-o",
            str(exe),
            str(tmp_path / "driver.c"),
            str(src / f"{PREFIX}_fmi2.c"),
            str(src / f"{PREFIX}.c"),
            "-lm",
        ],
        capture_output=True,
        text=True,
    )
    if build.returncode != 0 and "asan" in build.stderr.lower():
        pytest.skip(f"no sanitizer runtime: {build.stderr[-200:]}")
    assert build.returncode == 0, build.stderr
    guid = fmpy.read_model_description(fmu).guid
    run = subprocess.run([str(exe), guid, os.path.join(out, f"{PREFIX}_vectors.csv")], capture_output=True, text=True)
    assert run.returncode == 0, run.stdout + run.stderr
    assert f"samples {len(rows)} max_abs_diff 0\n" in run.stdout
    assert "fmuGUID does not match" in run.stdout and "sampled at Ts" in run.stdout


def test_build_checks_the_header(tmp_path):
    out = standin_export.write_standin(str(tmp_path), PREFIX, "double", n=10)
    with pytest.raises(ConfigError, match="_NY = 2"):
        build_fmu(out, PREFIX, ["x1"], standin_export.TS, "")
    with pytest.raises(ConfigError, match="_TS"):
        build_fmu(out, PREFIX, ["x1", "x2"], 2 * standin_export.TS, "")
    with pytest.raises(ConfigError, match="unique"):
        build_fmu(out, PREFIX, ["x1", "u"], standin_export.TS, "")
    with pytest.raises(ConfigError, match="must contain"):
        build_fmu(out, "other", ["x1", "x2"], standin_export.TS, "")
    with open(os.path.join(out, f"{PREFIX}.c"), "a") as fh:
        fh.write("this is not C\n")
    with pytest.raises(FmuBuildError, match="compiling"):
        build_fmu(out, PREFIX, ["x1", "x2"], standin_export.TS, "")
    assert not os.path.exists(os.path.join(out, f"{PREFIX}.fmu"))


def _export_controller():
    try:
        mod = importlib.import_module("dobtsmc.export")
    except ImportError:
        return None
    return getattr(mod, "export_controller", None)


@pytest.mark.skipif(_export_controller() is None, reason="dobtsmc.export.export_controller is not there yet")
def test_exported_numerical_example_replays_through_its_fmu(tmp_path):
    from dobtsmc import load_scenario

    sc = load_scenario("numerical", ["sim.t_end=1.0"])
    _export_controller()(sc, "dobtsmc", str(tmp_path), prefix="dobtsmc", precision="double", fmu=True)
    fmu = tmp_path / "dobtsmc.fmu"
    assert fmu.is_file(), "export_controller(..., fmu=True) wrote no dobtsmc.fmu"
    assert validate_fmu(str(fmu)) == []
    names, rows = read_vectors(str(tmp_path / "dobtsmc_vectors.csv"))
    u = replay(str(fmu), names, rows, sc.dt)
    assert rel_err(u[1:], rows[:, -1]) <= REL


# ----------------------------------------------------------------------------- with a reference
@pytest.mark.skipif(_export_controller() is None, reason="dobtsmc.export.export_controller is not there yet")
@pytest.mark.parametrize(
    "name,sets,inputs",
    [
        ("eha-steps", ["sim.t_end=2.5"], ["x", "xdot", "P1", "P2", "r_cmd"]),  # the command input r_cmd
        ("numerical-tracking", ["sim.t_end=1.0"], ["x1", "x2"]),  # the expression reference: computed inside
        ("numerical-pid", ["sim.t_end=1.0", 'controller.run=["pid"]'], ["x1", "x2"]),  # the PID baseline
        (  # a profile through the prefilter: its command comes in
            "numerical",
            ["sim.t_end=1.0", "reference.profile=[[0.1, 0.0], [0.6, 0.4]]", "reference.bandwidth=8.0"],
            ["x1", "x2", "r_cmd"],
        ),
    ],
)
def test_an_fmu_with_a_reference_replays_its_vectors(tmp_path, name, sets, inputs):
    from dobtsmc import load_scenario

    controller = "pid" if name.endswith("-pid") else "dobtsmc"
    sc = load_scenario(name.replace("-pid", "-tracking"), sets)
    _export_controller()(sc, controller, str(tmp_path), fmu=True)
    fmu = str(tmp_path / "dobtsmc.fmu")
    assert validate_fmu(fmu) == []
    md = fmpy.read_model_description(fmu)
    assert [v.name for v in md.modelVariables if v.causality == "input"] == inputs
    names, rows = read_vectors(str(tmp_path / "dobtsmc_vectors.csv"))
    assert names == inputs
    u = replay(fmu, names, rows, sc.dt)
    assert np.array_equal(u[1:], rows[:, -1])  # u_k at t_{k+1}, to the last bit
    with zipfile.ZipFile(fmu) as zf:
        zf.extractall(tmp_path / "unzipped")
    src = tmp_path / "unzipped" / "sources"
    strict = ["gcc", "-std=c99", "-Wall", "-Wextra", "-pedantic", "-Werror", "-fsyntax-only", "-I", str(src)]
    proc = subprocess.run(
        [*strict, str(src / "dobtsmc_fmi2.c"), str(src / "dobtsmc.c")], capture_output=True, text=True
    )
    assert proc.returncode == 0, proc.stderr
    if "r_cmd" in names:  # the command matters: held at 0 instead, the FMU computes another u
        rows0 = rows.copy()
        rows0[:, names.index("r_cmd") + 1] = 0.0
        assert not np.array_equal(replay(fmu, names, rows0, sc.dt)[1:], rows[:, -1])


def test_the_command_input_must_match_the_header(tmp_path):
    out = standin_export.write_standin(str(tmp_path), PREFIX, "double")
    with pytest.raises(ConfigError, match="has no step-command input"):
        build_fmu(out, PREFIX, list(standin_export.NAMES), standin_export.TS, "", command="r_cmd")
    with pytest.raises(ConfigError, match="command"):
        build_fmu(out, PREFIX, list(standin_export.NAMES), standin_export.TS, "", command="x1")
    header = os.path.join(out, f"{PREFIX}.h")
    text = open(header).read().replace("#include <stdint.h>", "#include <stdint.h>\n#define ctl_HAS_COMMAND 1")
    with open(header, "w") as fh:
        fh.write(text)
    with pytest.raises(ConfigError, match="has step-command input"):
        build_fmu(out, PREFIX, list(standin_export.NAMES), standin_export.TS, "")
