"""Cases of the failure-path probe's newer families (benchmarks/probe_cases_new.py: design, physical plants,
the PID and the input limits, reference profiles and tables, the exports' reference input) that once gave a
traceback, a Python warning on stderr or a refusal in more than one line; one representative case per fix.
"""

from __future__ import annotations

import where  # noqa: F401 (tests/where.py: the tests folder and the repository)
import contextlib
import io
import warnings

import pytest

from dobtsmc.cli import main

FAST = ["--no-plots", "--no-report", "--format", "none"]


def run_main(*args):
    """``main`` in-process: ``(exit code, stderr, the warnings raised)``."""
    out, err = io.StringIO(), io.StringIO()
    with (
        warnings.catch_warnings(record=True) as caught,
        contextlib.redirect_stdout(out),
        contextlib.redirect_stderr(err),
    ):
        warnings.simplefilter("always")
        try:
            rc = main([str(a) for a in args])
        except SystemExit as exc:
            rc = exc.code
    return rc, err.getvalue(), [w for w in caught if issubclass(w.category, RuntimeWarning)]


@pytest.mark.parametrize(
    "controller, sets",
    [
        ("pid", ["controller.kp=1e300"]),  # u overflows at the first sample
        ("dobtsmc", ["reference.profile=[[0.0, 0.0], [0.2, 1e300]]", "reference.bandwidth=20.0"]),
    ],
)
def test_a_run_that_diverges_to_the_float_limit_has_its_metrics_without_a_warning(controller, sets, tmp_path):
    args = ["simulate", "numerical", "--out", tmp_path / "o", *FAST, "--controller", controller]
    for s in ["sim.t_end=0.05", *sets]:
        args += ["--set", s]
    rc, err, warned = run_main(*args)
    assert rc == 3, err
    assert not warned, [str(w.message) for w in warned]
    assert (tmp_path / "o" / "metrics.json").exists()


@pytest.mark.parametrize("sets", [["design.bandwidth=1e-300"], ["design.bandwidth=1e-150"],
                                  ["design.bandwidth=0", "design.settle_time=1e300"]])  # fmt: skip
def test_a_design_bandwidth_whose_defaults_underflow_is_one_line_naming_it(sets, tmp_path):
    _design_refused(sets, tmp_path)


def _design_refused(sets: list, tmp_path) -> str:
    """``dobtsmc design numerical`` with ``sets``: one line naming the last set's key, exit 2, nothing written."""
    args = ["design", "numerical", "--out", tmp_path / "d", "--quiet", "--set", "sim.t_end=0.5"]
    for s in ["design.robust_samples=0", *sets]:
        args += ["--set", s]
    rc, err, _ = run_main(*args)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err[-1500:]
    assert lines[0].startswith(f"dobtsmc: error: {sets[-1].split('=')[0]} = "), lines[0]
    assert not (tmp_path / "d").exists()
    return lines[0]


PHYSICAL = """STATES = {"pos": "m", "vel": "m/s"}
INPUT = {"F": "N"}
DISTURBANCES = {"load": "N"}


def dynamics(x, u, w, t, m=1.0, k=2.0):
    pos, vel = x
    (load,) = w
    return [vel, (-k * pos + u + load) / m + BODY]


def output(x, t):
    return x[0]
"""
PHYSICAL_TOML = '[plant]\nmodel = "physical"\nfile = "phys.py"\nx0 = [0.5, 0.0]\n\n[sim]\nt_end = 0.2\ndt = 1e-3\n'


def test_a_physical_plant_too_deep_for_pythons_parser_is_one_line_naming_the_file(tmp_path):
    (tmp_path / "phys.py").write_text(PHYSICAL.replace("BODY", " + ".join(f"{k}.0 * pos" for k in range(20000))))
    (tmp_path / "sc.toml").write_text(PHYSICAL_TOML)
    rc, err, _ = run_main("show", tmp_path / "sc.toml")
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1 and "Traceback" not in err, err[-1500:]
    assert "plant.file" in lines[0] and "phys.py" in lines[0] and "could not be parsed" in lines[0], lines[0]


@pytest.mark.parametrize("command", ["show", "design"])
@pytest.mark.parametrize("file", ["gone.py", "sub"])
def test_a_physical_plant_file_missing_is_named_not_the_disturbance_it_would_declare(command, file, tmp_path):
    (tmp_path / "sub").mkdir()
    toml = PHYSICAL_TOML.replace("phys.py", file) + '\n[disturbance]\nload = "0.1*sin(t)"\n'
    (tmp_path / "sc.toml").write_text(toml)
    args = [command, tmp_path / "sc.toml"] + (["--out", tmp_path / "d"] if command == "design" else [])
    rc, err, _ = run_main(*args)
    lines = [ln for ln in err.splitlines() if ln.strip()]
    assert rc == 2 and len(lines) == 1, err[-1500:]
    assert lines[0].startswith("dobtsmc: error: plant.file = ") and file in lines[0], lines[0]
    assert not (tmp_path / "d").exists()


@pytest.mark.parametrize("sets", [["design.bandwidth=1e12"], ["design.bandwidth=0", "design.settle_time=1e-9"]])
def test_a_design_wish_beyond_the_sampling_is_refused_naming_it(sets, tmp_path):
    # numerical samples at 1e-4 s: a wish above 1 / Ts = 1e4 rad/s has no sampled design
    assert "1 / sim.dt = 1e+04 rad/s" in _design_refused(sets, tmp_path)
