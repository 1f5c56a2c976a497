"""The exported C computes what was simulated: golden vectors replayed, bad input refused.

The golden vectors come from the step API (the Python kernel), which itself must equal
the simulator's discrete-observer mode (checked inside ``golden_vectors``).  ISO C99
without FMA contraction, with the same libm calls in the same order, gives the same bits
as numba; the tolerance 1e-12 max|u| is there for a compiler that reorders nothing but
rounds a libm call differently, and a Remark-3 sign tie flipped by one rounding is the
only larger difference allowed (counted, at most 0.1 % of the samples).
"""

import where  # tests/where.py: the tests folder and the repository
import json
import os
import shutil
import subprocess

import numpy as np
import pytest

from dobtsmc import load_scenario
from dobtsmc.cli import main
from dobtsmc.controllers.discrete import DiscreteController
from dobtsmc.controllers.kernel import kernel_source, package_source
from dobtsmc.controllers.layout import Layout
from dobtsmc.errors import ConfigError
from dobtsmc.export import export_controller
from dobtsmc.plants.numerical_model import NUMERICAL
from dobtsmc.expr import expression_code

DATA = os.path.join(where.TESTS, "data")
STRICT = ["-std=c99", "-Wall", "-Wextra", "-Werror", "-pedantic", "-O2"]
CC = shutil.which("gcc") or shutil.which("cc")
pytestmark = pytest.mark.skipif(CC is None, reason="no C compiler")


def build_and_replay(folder, prefix="dobtsmc", flags=STRICT, env=None):
    exe = os.path.join(folder, "replay")
    subprocess.run(
        [CC, *flags, "-o", exe, f"{prefix}.c", f"{prefix}_test.c", "-lm"],
        cwd=folder,
        check=True,
        capture_output=True,
        text=True,
    )
    out = subprocess.run(
        [exe, f"{prefix}_vectors.csv", "replay.csv"], cwd=folder, check=True, capture_output=True, text=True, env=env
    )
    summary = json.loads(out.stdout)
    vec = np.loadtxt(os.path.join(folder, f"{prefix}_vectors.csv"), delimiter=",", skiprows=1)
    u_c = np.loadtxt(os.path.join(folder, "replay.csv"))
    return vec, u_c, summary, out.stderr


def agreement(u_ref, u_c):
    """Fraction of samples with |du| <= 1e-12 max|u|, and the number outside."""
    tol = 1e-12 * np.max(np.abs(u_ref))
    bad = int(np.sum(~(np.abs(u_c - u_ref) <= tol)))
    return 1.0 - bad / u_ref.size, bad


CASES = [("numerical", ["sim.t_end=2"])] + [("eha", ["sim.t_end=3", "controller.sign=remark3"])]


@pytest.mark.parametrize("controller", ["tsmc", "esosmc", "dobtsmc"])
@pytest.mark.parametrize("name,sets", CASES)
def test_double_export_replays_golden_vectors(tmp_path, name, sets, controller):
    sc = load_scenario(name, sets)
    export_controller(sc, controller, str(tmp_path / "c"))
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"))
    frac, bad = agreement(vec[:, -1], u_c)
    print(
        f"{name} {controller}: {summary['samples']} samples, {bad} beyond 1e-12 max|u|, "
        f"{int(np.sum(u_c == vec[:, -1]))} bit-identical"
    )
    assert summary["samples"] == min(sc.nsteps + 1, 20_000)  # the default --samples
    assert frac >= 0.999
    assert summary["twin_mismatch"] == 0


@pytest.mark.parametrize(
    "sets",
    [
        ["controller.sign_lag=8"],
        ["controller.sign=observer"],
        ["controller.compensate_matched=true", "plant.u_limit=1.6", "sim.delay=1"],
        ["controller.feedback=output"],
        ["controller.feedback=output", "controller.sign=observer"],
        ['sensors.measured=["x1"]'],  # the Kalman estimator
        ['sensors.measured=["x1"]', "controller.sign=observer", "noise.level=[0.01, 0.01]"],
    ],
)
def test_sensing_options_export_too(tmp_path, sets):
    sc = load_scenario("numerical", ["sim.t_end=1", "disturbance.d1_on=0.5"] + sets)
    export_controller(sc, "dobtsmc", str(tmp_path / "c"))
    vec, u_c, _, _ = build_and_replay(str(tmp_path / "c"))
    assert agreement(vec[:, -1], u_c)[0] >= 0.999


@pytest.mark.parametrize("measured", ['["x"]', '["x", "P1", "P2"]'])
def test_eha_sensor_sets_export_bit_for_bit(tmp_path, measured):
    """The estimator's C (matrix-vector code, constant gains) replays the step API's golden vectors exactly,
    taking the measured signals alone (a position-only controller is not asked for a velocity it never reads)."""
    sc = load_scenario("eha", ["sim.t_end=1", f"sensors.measured={measured}"])
    export_controller(sc, "dobtsmc", str(tmp_path / "c"))
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"))
    assert summary["max_abs_diff"] == 0 and summary["twin_mismatch"] == 0
    names = json.loads(measured)
    assert (tmp_path / "c" / "dobtsmc_vectors.csv").read_text().splitlines()[0] == ",".join(["t", *names, "u"])
    assert f"#define dobtsmc_NY {len(names)}\n" in (tmp_path / "c" / "dobtsmc.h").read_text()
    assert (
        f"only the measured signals, in this order: {', '.join(names)})" in (tmp_path / "c" / "dobtsmc.h").read_text()
    )
    # the step API takes the same vector (the measured signals alone) and gives the same u
    ctl = DiscreteController(sc, "dobtsmc")
    ctl.reset(vec[0, 1:-1])
    assert np.array_equal([ctl.step(t, y) for t, y in zip(vec[:, 0], vec[:, 1:-1])], vec[:, -1])


def test_user_plant_exports(tmp_path):
    sc = load_scenario(os.path.join(DATA, "myplant.toml"), ["sim.t_end=1"])
    export_controller(sc, "dobtsmc", str(tmp_path / "c"), prefix="myplant")
    vec, u_c, _, _ = build_and_replay(str(tmp_path / "c"), prefix="myplant")
    assert agreement(vec[:, -1], u_c)[0] >= 0.999


@pytest.mark.parametrize("name,sets", CASES)
def test_sanitizers_find_nothing(tmp_path, name, sets):
    sc = load_scenario(name, sets + ["sim.t_end=0.5"])
    export_controller(sc, "dobtsmc", str(tmp_path / "c"))
    flags = [
        "-std=c99",
        "-O1",
        "-g",
        "-fno-omit-frame-pointer",
        "-fsanitize=address,undefined",
        "-fno-sanitize-recover=all",
    ]
    vec, u_c, _, err = build_and_replay(
        str(tmp_path / "c"), flags=flags, env=dict(os.environ, ASAN_OPTIONS="detect_leaks=1")
    )
    assert "runtime error" not in err and "ERROR" not in err
    assert agreement(vec[:, -1], u_c)[0] >= 0.999


TWO_INSTANCES = r"""
#include <stdio.h>
#include "dobtsmc.h"
int main(void) {
    dobtsmc_state_t a, b, c;
    dobtsmc_real_t ya[2] = {1.0, -1.0}, yb[2] = {0.3, 0.2};
    int k, bad = 0;
    dobtsmc_init(&a, ya); dobtsmc_init(&b, yb); dobtsmc_init(&c, ya);
    for (k = 0; k < 5000; ++k) {
        dobtsmc_real_t ua, ub, uc;
        ya[0] = 1.0 - 1e-4 * k; yb[1] = 0.2 + 1e-4 * k;
        ua = dobtsmc_step(&a, ya);
        ub = dobtsmc_step(&b, yb);  /* interleaved with a, fed other data */
        uc = dobtsmc_step(&c, ya);  /* a third instance fed as a */
        (void)ub;
        if (ua != uc) ++bad;
    }
    printf("%d\n", bad);
    return 0;
}
"""


def test_two_instances_in_one_program_equal_one(tmp_path):
    sc = load_scenario("numerical", ["sim.t_end=0.01"])
    folder = tmp_path / "c"
    export_controller(sc, "dobtsmc", str(folder))
    (folder / "two.c").write_text(TWO_INSTANCES)
    subprocess.run([CC, *STRICT, "-o", "two", "dobtsmc.c", "two.c", "-lm"], cwd=folder, check=True)
    out = subprocess.run(["./two"], cwd=folder, check=True, capture_output=True, text=True)
    assert out.stdout.strip() == "0"


def test_single_precision_compiles_without_hidden_double_and_tracks_double(tmp_path):
    sc = load_scenario("numerical", ["sim.t_end=2"])
    export_controller(sc, "dobtsmc", str(tmp_path / "c"), precision="single")
    flags = STRICT + ["-Wdouble-promotion"]
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"), flags=flags)
    assert np.all(np.isfinite(u_c))
    # u_0 is the same law in float32 (relative resolution 6e-8); after it, open loop on the double
    # run's measurements, each Remark-3 sign decided by an increment of h below float32's resolution
    # may flip, so the sequences part: the closed loop (test_single_precision_closed_loop) is the test.
    assert abs(u_c[0] - vec[0, -1]) <= 1e-6 * abs(vec[0, -1])
    assert "typedef float dobtsmc_real_t;" in (tmp_path / "c" / "dobtsmc.h").read_text()


# ----------------------------------------------------------------------------- what is built from what
def test_layout_blocks_in_the_sources_are_what_layout_writes():
    core = package_source("controllers/core.py")
    block = core.split("# <layout>\n", 1)[1].split("# </layout>\n", 1)[0]
    assert block.split("\n", 1)[1] == Layout(2, 2, (0,)).python_constants()
    canon = package_source("plants/canonical.py")
    assert canon.split("# <plant>\n", 1)[1].split("# </plant>\n", 1)[0] == NUMERICAL.user_binding()


def test_deployed_controller_does_not_depend_on_disturbances_or_true_plant():
    a = load_scenario("eha", ["disturbance.delta2=sin(3*t)", "plant.variation=nominal"])
    b = load_scenario("eha", ["disturbance.delta2=x2*x2 + cos(t)", "plant.variation=listed"])
    ka = kernel_source(a.spec("dobtsmc").layout, a.plant)
    kb = kernel_source(b.spec("dobtsmc").layout, b.plant)
    assert ka == kb and "sin(3" not in ka
    assert DiscreteController(a, "dobtsmc")._k is DiscreteController(b, "dobtsmc")._k


def test_changing_a_number_in_an_expression_keeps_the_compiled_structure():
    a = load_scenario("numerical", ["disturbance.d1=1 + 0.3*cos(2*t) - sin(t)"])
    b = load_scenario("numerical", ["disturbance.d1=2.5 + 0.1*cos(3*t) - sin(t)"])
    (body_a, dc_a), (body_b, dc_b) = expression_code(a.plant, a.expressions), expression_code(b.plant, b.expressions)
    assert body_a == body_b
    assert list(dc_a[:3]) == [1.0, 0.3, 2.0] and list(dc_b[:3]) == [2.5, 0.1, 3.0]


def test_export_says_what_the_step_takes(tmp_path, capsys):
    """The CLI names the measured signals P_step takes, with units (the EHA measured in position only: x alone)."""
    assert main(["export", "eha-position", "--out", str(tmp_path / "c"), "--set", "sim.t_end=0.05"]) == 0
    assert (
        capsys.readouterr().out.splitlines()[-1]
        == "dobtsmc_step(s, y) takes y = [x (m)] measured at t_k; returns u (V)"
    )


# ----------------------------------------------------------------------------- bad input
def _run(argv, capsys):
    code = main(argv)
    err = capsys.readouterr().err.strip().splitlines()
    return code, err


def test_export_bad_input_exits_2_with_one_line_and_writes_nothing(tmp_path, capsys):
    out = tmp_path / "x"
    code, err = _run(["export", "numerical", "--controller", "pdi", "--out", str(out)], capsys)
    assert code == 2 and len(err) == 1 and "pdi" in err[0] and not out.exists()
    code, err = _run(["export", "eha", "--set", "controller.sign=exact", "--out", str(out)], capsys)  # idealised
    assert code == 2 and len(err) == 1 and "controller.sign" in err[0] and not out.exists()
    code, err = _run(["export", "numerical", "--out", "/proc/dobtsmc-export", "--set", "sim.t_end=0.01"], capsys)
    assert code == 2 and len(err) == 1 and "--out" in err[0]
    (tmp_path / "full").mkdir()
    (tmp_path / "full" / "keep.txt").write_text("mine")
    code, err = _run(["export", "numerical", "--out", str(tmp_path / "full"), "--set", "sim.t_end=0.01"], capsys)
    assert code == 2 and "--overwrite" in err[0] and (tmp_path / "full" / "keep.txt").read_text() == "mine"


@pytest.mark.parametrize("prefix", ["_ctl", "__x", "_X", "9lives", "my-plant", "a" * 41, "pr\u00e9fixe"])
def test_export_refuses_a_prefix_c_reserves_or_cannot_spell(tmp_path, capsys, prefix):
    # C99 7.1.3: an identifier beginning with _ is reserved at file scope, where every exported name is
    out = tmp_path / "x"
    code, err = _run(["export", "numerical", "--prefix", prefix, "--out", str(out)], capsys)
    assert code == 2 and len(err) == 1 and "--prefix" in err[0] and not out.exists(), err
    from dobtsmc.export.fmu import build_fmu

    with pytest.raises(ConfigError, match="prefix"):
        build_fmu(str(tmp_path), prefix, ["x1", "x2"], 0.01, "d")


def test_unsupported_construct_in_a_user_plant_names_file_and_line(tmp_path, capsys):
    (tmp_path / "bad.py").write_text(
        "import math\n\n\ndef f(x, t):\n    return sum([x[0], x[1]])\n\n\ndef g(x, t):\n    return 1.0\n"
    )
    (tmp_path / "bad.toml").write_text(
        '[plant]\nmodel = "user"\nfile = "bad.py"\nn = 2\nx0 = [1.0, -1.0]\n[sim]\nt_end = 0.01\n'
    )
    out = tmp_path / "o"
    code, err = _run(["export", str(tmp_path / "bad.toml"), "--out", str(out)], capsys)
    assert code == 2 and len(err) == 1
    assert "bad.py:5" in err[0] and "sum" in err[0] and not out.exists()


# ----------------------------------------------------------------------------- with a reference
STEPS = ["reference.steps=[[0.1, 0.4], [1.0, -0.2]]", "reference.bandwidth=8.0", "sim.t_end=2"]
REFERENCE_CASES = [
    *(("numerical-tracking", ["sim.t_end=2"], c) for c in ("tsmc", "esosmc", "dobtsmc")),
    ("numerical-tracking", ["sim.t_end=1", "controller.feedback=output", "controller.sign=observer"], "dobtsmc"),
    ("numerical", STEPS, "dobtsmc"),
    ("numerical", [*STEPS, "controller.sign=observer"], "esosmc"),
    ("eha-tracking", ["sim.t_end=2"], "dobtsmc"),
    ("eha-steps", ["sim.t_end=3"], "dobtsmc"),
    ("eha-steps", ["sim.t_end=3"], "tsmc"),
]


@pytest.mark.parametrize("name,sets,controller", REFERENCE_CASES)
def test_reference_export_replays_golden_vectors_bit_for_bit(tmp_path, name, sets, controller):
    """An expression reference computed in C, a steps command through the C prefilter: the step API's u,
    every sample to the last bit (glibc's sin/cos/pow in both; the rule of the regulation test holds too)."""
    sc = load_scenario(name, sets)
    export_controller(sc, controller, str(tmp_path / "c"))
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"))
    header = (tmp_path / "c" / "dobtsmc_vectors.csv").read_text().splitlines()[0].split(",")
    measured = ["x1"] if "controller.feedback=output" in sets else list(sc.plant.state_names)  # what P_step takes
    assert header == ["t", *measured, *(["r_cmd"] if "steps" in sc.data["reference"] else []), "u"]
    assert agreement(vec[:, -1], u_c)[0] >= 0.999 and summary["twin_mismatch"] == 0
    assert np.array_equal(u_c, vec[:, -1]), f"{int(np.sum(u_c != vec[:, -1]))} of {u_c.size} samples differ"
    assert summary["samples"] == min(sc.nsteps + 1, 20_000) and np.ptp(vec[:, -1]) > 0


def test_the_command_column_is_the_scenarios_steps(tmp_path):
    sc = load_scenario("numerical", STEPS)
    export_controller(sc, "dobtsmc", str(tmp_path / "c"), samples=2001)
    vec = np.loadtxt(tmp_path / "c" / "dobtsmc_vectors.csv", delimiter=",", skiprows=1)
    t, cmd = vec[:, 0], vec[:, -2]
    want = np.where(t >= 1.0, -0.2, np.where(t >= 0.1, 0.4, 0.0))  # [[0.1, 0.4], [1.0, -0.2]] by hand
    assert np.array_equal(cmd, want)


def test_the_c_command_input_is_the_step_apis_r(tmp_path):
    """Any command sequence (not the scenario's): P_set_command + P_step equals DiscreteController.step(t, y, r)."""
    sc = load_scenario("numerical", STEPS)
    folder = tmp_path / "c"
    export_controller(sc, "dobtsmc", str(folder), samples=3000)
    vec = np.loadtxt(folder / "dobtsmc_vectors.csv", delimiter=",", skiprows=1)
    u_scenario = vec[:, -1].copy()
    rng = np.random.default_rng(5)
    cmd = np.repeat(rng.uniform(-0.5, 0.5, 30), 100)  # a new command every 100 samples
    vec[:, -2] = cmd
    ctl = DiscreteController(sc, "dobtsmc")
    ctl.reset(vec[0, 1:3])
    vec[:, -1] = [ctl.step(vec[k, 0], vec[k, 1:3], cmd[k]) for k in range(len(vec))]
    with open(folder / "dobtsmc_vectors.csv", "w") as fh:
        fh.write("t,x1,x2,r_cmd,u\n")
        for row in vec:
            fh.write(",".join(repr(float(v)) for v in row) + "\n")
    _, u_c, _, _ = build_and_replay(str(folder))
    assert np.array_equal(u_c, vec[:, -1])
    assert np.max(np.abs(u_c - u_scenario)) > 1e-3  # the command input is what the C used


def test_regulation_c_carries_no_reference_and_tracking_c_does():
    from dobtsmc.export import translate

    h, c = translate(load_scenario("numerical", ["sim.t_end=0.01"]), "dobtsmc")
    assert "W_REF]" not in c and "W_REF +" not in c and "prefilter" not in c and "set_command" not in h + c
    h, c = translate(load_scenario("numerical-tracking", ["sim.t_end=0.01"]), "dobtsmc")
    assert "dobtsmc_k_reference(t, w);" in c and "sin(t)" in c and "prefilter_update" not in c
    assert "r(t) = 0.5*sin(t)" in h and "HAS_COMMAND" not in h
    h, c = translate(load_scenario("numerical", STEPS), "dobtsmc")
    assert "prefilter_update" in c and "void dobtsmc_set_command(dobtsmc_state_t *s, dobtsmc_real_t cmd);" in h
    assert "#define dobtsmc_HAS_COMMAND 1" in h and "k_reference" not in c


@pytest.mark.parametrize("name,sets", [("numerical-tracking", ["sim.t_end=0.5"]), ("eha-steps", ["sim.t_end=1.5"])])
def test_reference_single_precision_compiles_without_hidden_double(tmp_path, name, sets):
    sc = load_scenario(name, sets)
    export_controller(sc, "dobtsmc", str(tmp_path / "c"), precision="single")
    vec, u_c, _, _ = build_and_replay(str(tmp_path / "c"), flags=STRICT + ["-Wdouble-promotion"])
    assert np.all(np.isfinite(u_c)) and abs(u_c[0] - vec[0, -1]) <= 1e-5 * max(1.0, abs(vec[0, -1]))


@pytest.mark.parametrize("name", ["numerical-tracking", "eha-steps"])
def test_reference_sanitizers_find_nothing(tmp_path, name):
    sc = load_scenario(name, ["sim.t_end=1.2"])
    export_controller(sc, "dobtsmc", str(tmp_path / "c"))
    flags = ["-std=c99", "-O1", "-g", "-fsanitize=address,undefined", "-fno-sanitize-recover=all"]
    vec, u_c, _, err = build_and_replay(str(tmp_path / "c"), flags=flags)
    assert "runtime error" not in err and "ERROR" not in err and np.array_equal(u_c, vec[:, -1])
