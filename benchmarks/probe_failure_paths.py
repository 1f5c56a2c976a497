"""The failure-path probe: several hundred cases from tables, through the CLI and the Python API.

    nice -n 10 python benchmarks/probe_failure_paths.py [--jobs 2] [--only SUBSTRING] [--list] [--json FILE]

Every case has an expected outcome, and "clean" means all of it holds:

* the exit code is one of the case's allowed codes (0 done, 1 a check failed, 2 bad input,
  3 a run diverged, 130 Ctrl-C; a SIGTERM may also end the process by the signal);
* a failure says so in exactly one line on stderr (argparse's usage block before
  ``dobtsmc: error:`` aside; progress lines are turned off or told apart), never a
  traceback, and never a Python warning;
* nothing is left half-written: a new ``--out`` does not exist after a failure, a folder
  that was there (the user's files, a previous result) is byte for byte as it was, and no
  temporary is left beside it (after a SIGTERM, one that carries its marker is allowed:
  the next run removes it, docs/outdir);
* a success wrote what it says (the files are there, the metrics finite where asserted);
* no expression ever runs code (a canary file that an executed attack would create stays absent).

Cases are generated from tables: bad values per scenario key family, expression attacks,
broken user plants, divergence, output folders, corrupt files, signals, tuning, export,
the step API and determinism.  CLI cases run ``python -m dobtsmc.cli`` in a fresh process
each; API cases run in one child process per family.  Prints one line per case that is not
clean and the count clean / total; ``--json`` writes every case's outcome.  Not a test
(it takes minutes); tests/cli/test_failure_paths.py holds one representative case per fix.
"""

from __future__ import annotations

import argparse
import dataclasses
import json
import math
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from concurrent.futures import ThreadPoolExecutor
from typing import Callable

import probe_cases_more
import probe_cases_new

HERE = os.path.dirname(os.path.abspath(__file__))
REPO = os.path.dirname(HERE)
DATA = os.path.join(REPO, "tests", "data")
SMALL_RECIPE = os.path.join(DATA, "tune-small.toml")
SHORT = ["--set", "sim.t_end=0.5"]
QUIET = ["--no-plots", "--no-report"]
CANARY = "PROBE_CANARY"  # an executed attack would create this file in the case's folder


@dataclasses.dataclass
class Case:
    """One probe case: a CLI command (``args``, ``{out}`` / ``{dir}`` filled in) or an API call (``api``)."""

    name: str
    args: list = dataclasses.field(default_factory=list)
    codes: tuple = (2,)
    words: tuple = ()  # each must appear in the one error line (or in stderr + stdout for exit 0)
    files: tuple = ()  # with exit 0: these exist in --out
    prepare: "Callable[[str], None] | None" = None  # prepare(case_dir) before the run
    check: "Callable[[str, int, str, str], str | None] | None" = None  # extra check: a reason if not clean
    out_exists: bool = False  # --out is there before (prepared): it must be unchanged after a failure
    signal_after: "float | None" = None  # send SIGINT (or sig) to the process group after this many seconds
    sig: int = signal.SIGINT
    timeout: float = 600.0
    api: "str | None" = None  # Python source of an API case (run in a child): prints a JSON verdict
    family: str = ""
    fsize: "int | None" = None  # RLIMIT_FSIZE of the command (bytes per file): a disk that fills up
    results: tuple = ()  # exit codes that are a finished result like 0 (design's 3, 4, 5): written, "dobtsmc:" lines
    cleanup: "Callable[[str], None] | None" = None  # cleanup(case_dir) after the run (a read-only folder made writable)


# ----------------------------------------------------------------------------- scenario key families
BAD_NUMBER = ["abc", "nan", "inf", "-inf", "[1, 2]", "true", "{a = 1}", "''", "1e400"]
BAD_POSITIVE = ["0", "-1", "-1e-300"]
BAD_LIST2 = ["[]", "[1.0]", "[1.0, 2.0, 3.0]", "['a', 'b']", "[nan, 1.0]", "[inf, 0.0]", "1.0", "'x'", "[[1.0], [2.0]]"]
BAD_STRING = ["1", "[]", "true", "'nonsense'", "''", "'" + "x" * 5000 + "'"]

SCALARS_POSITIVE = [
    "sim.dt",
    "sim.t_end",
    "controller.T",
    "observer.dob.L",
    "observer.dob2.L",
    "observer.output.L",
    "metrics.settle_band",
    "observer.eso.a1",
    "observer.eso.a2",
    "observer.eso.b",
]
SCALARS = ["controller.gain", "disturbance.d1_on", "disturbance.d2_on", "plant.u_limit", "metrics.settle_dwell"]
INTEGERS = ["sim.substeps", "sim.record_every", "sim.delay", "controller.sign_lag", "observer.substeps", "noise.seed"]
BAD_INTEGER = ["1.5", "-1", "abc", "1e30", "[1]", "true", "nan"]
LISTS2 = ["plant.x0", "controller.c", "controller.alpha", "noise.level", "noise.quantum"]
LISTS3 = ["observer.dob.lambda", "observer.dob.mu", "observer.dob2.lambda", "observer.dob2.mu"]
STRINGS = {
    "sim.observer": "'continuous'",
    "sim.integral": "'sample'",
    "controller.sign": "'remark3'",
    "controller.feedback": "'state'",
    "noise.kind": "'std'",
    "plant.model": "'numerical-v1'",
}
WINDOWS = ["[5.0]", "[2.0, 1.0]", "[0.1, 0.1]", "[-1.0, 0.2]", "['a', 'b']", "[nan, 0.2]", "3.0"]
# values that are valid (or a clean divergence): the neighbours of the bad ones; exit 0 or 3
GOOD_NEIGHBOURS = {
    "controller.gain": ["0.5", "30.0", "1e6"],
    "observer.dob.L": ["0.1", "100.0"],
    "sim.dt": ["1e-3", "2e-4"],
    "sim.substeps": ["2", "4"],
    "sim.record_every": ["2", "5000"],
    "sim.delay": ["1", "10"],
    "controller.sign_lag": ["2"],
    "controller.sign": ["'exact'", "'observer'"],
    "sim.observer": ["'discrete'"],
    "sim.integral": ["'rk4'"],
    "controller.feedback": ["'output'"],
    "noise.level": ["[1e-4, 1e-4]"],
    "noise.kind": ["'variance'"],
    "noise.quantum": ["[1e-4, 0.0]"],
    "metrics.window": ["[0.1, 0.5]", "[0.0, 0.5]", "[0.0, 1e9]"],
    "controller.compensate_matched": ["true"],
    "plant.u_limit": ["5.0"],
    "disturbance.d1_on": ["0.0", "0.25"],
}


def _sim(name, sets, codes, words=(), files=("metrics.json",), family="values", extra=()):
    args = ["simulate", "numerical", "--out", "{out}", *QUIET, "--controller", "dobtsmc", "--format", "none"]
    args += list(extra)
    for s in ["sim.t_end=0.5", *sets] if not any(s.startswith("sim.t_end=") for s in sets) else sets:
        args += ["--set", s]
    return Case(name, args, codes, tuple(words), files if 0 in codes else (), family=family, check=_finite_metrics)


def _finite_metrics(d, rc, out, err):
    """With exit 0: ``x1_band`` finite (a run that succeeds is never silently garbage)."""
    if rc != 0:
        return None
    path = os.path.join(d, "out", "metrics.json")
    if not os.path.exists(path):
        return None
    with open(path) as fh:
        m = json.load(fh)
    for ctl, vals in m.items():
        band = vals.get("x1_band")
        if band is None or not all(isinstance(v, (int, float)) and math.isfinite(v) for v in band):
            return f"{ctl}: x1_band {band} is not finite with exit 0"
    return None


def value_cases() -> list:
    cases = []
    for key in SCALARS_POSITIVE:
        for v in BAD_NUMBER + BAD_POSITIVE:
            cases.append(_sim(f"value {key}={v}", [f"{key}={v}"], (2,), [key.split(".")[-1]]))
    for key in SCALARS:
        for v in BAD_NUMBER:
            if key == "plant.u_limit" and v == "[1, 2]":
                continue  # a range [u_min, u_max]: valid (the pid family probes the bad ranges)
            cases.append(_sim(f"value {key}={v}", [f"{key}={v}"], (2,), [key.split(".")[-1]]))
    for key in INTEGERS:
        for v in BAD_INTEGER:
            if key == "noise.seed" and v in ("-1", "1e30"):
                continue  # numpy refuses a negative seed: checked below as its own case
            cases.append(_sim(f"value {key}={v}", [f"{key}={v}"], (2,), [key.split(".")[-1]]))
    cases.append(_sim("value noise.seed=-1", ["noise.seed=-1"], (0, 2)))
    cases.append(_sim("value noise.seed=1e30 (an integral float)", ["noise.seed=1e30"], (0, 2)))
    for key in LISTS2:
        for v in BAD_LIST2:
            cases.append(_sim(f"value {key}={v}", [f"{key}={v}"], (2,), [key.split(".")[-1]]))
    for key in LISTS3:
        for v in ["[]", "[1.0, 2.0]", "[1.0, 2.0, nan]", "[-1.0, 1.0, 1.0]", "'x'", "[1.0, 2.0, 3.0, 4.0, 5.0]"]:
            cases.append(_sim(f"value {key}={v}", [f"{key}={v}"], (2,), [key.split(".")[-1]]))
    for key, good in STRINGS.items():
        for v in BAD_STRING:
            cases.append(_sim(f"value {key}={v[:20]}", [f"{key}={v}"], (2,), [key.split(".")[-1]]))
        cases.append(_sim(f"value {key}={good} (itself)", [f"{key}={good}"], (0,)))
    for v in WINDOWS:
        cases.append(_sim(f"value metrics.window={v}", [f"metrics.window={v}"], (2,), ["metrics.window"]))
    for v in ["'yes'", "1", "[]", "0.0"]:
        cases.append(_sim(f"value controller.compensate_matched={v}", [f"controller.compensate_matched={v}"], (2,)))
    for v in ["[]", "['nope']", "'tsmc'", "[1]", "['tsmc', 'tsmc']"]:
        cases.append(_sim(f"value controller.run={v}", [f"controller.run={v}"], (0, 2)))
    for v in ["[0]", "[3]", "[]", "['a']", "[1, 1]", "1"]:
        cases.append(_sim(f"value plant.mismatched_channels={v}", [f"plant.mismatched_channels={v}"], (0, 2)))
    # keys that do not exist, and malformed --set
    for s in ["nosuch.key=1", "sim.nosuch=1", "sim=1", "controller.gain", "=1", "controller.gain=", "a..b=1",
              "controller.gain=1=2", "controller.tsmc.nosuch=1", "controller.gain=[1,", "sim.dt=0x10"]:  # fmt: skip
        cases.append(_sim(f"set {s!r}", [s], (2,), ["dobtsmc: error"]))
    for key, values in GOOD_NEIGHBOURS.items():
        for v in values:
            cases.append(_sim(f"neighbour {key}={v}", [f"{key}={v}"], (0, 3)))
    # per-controller overrides
    for s in ["controller.dobtsmc.gain=abc", "controller.dobtsmc.gain=-1", "controller.esosmc.T=0",
              "controller.dobtsmc.nosuch=1", "controller.dobtsmc=1"]:  # fmt: skip
        cases.append(_sim(f"override {s}", [s], (2,)))
    cases.append(_sim("override controller.dobtsmc.gain=4.0", ["controller.dobtsmc.gain=4.0"], (0,)))
    return cases


# ----------------------------------------------------------------------------- expressions
def _canary_absent(d, rc, out, err):
    return "an expression ran code (the canary file exists)" if os.path.exists(os.path.join(d, CANARY)) else None


ATTACKS = [
    f"__import__('os').system('touch {CANARY}')",
    f"open('{CANARY}', 'w')",
    "().__class__.__bases__[0].__subclasses__()",
    "t.__class__",
    "x1.__class__.__mro__",
    "(lambda: 0)()",
    "[t for t in (1, 2)]",
    "{'a': 1}",
    "exec('1')",
    "eval('1')",
    "getattr(t, 'real')",
    "t.real",
    "globals()",
    "__builtins__",
    "sin.__globals__",
    "9**9**9**9",
    "t**1e308",
    "10**400",
    "2**100000",
    "(" * 200 + "t" + ")" * 200,
    "(" * 5000 + "t" + ")" * 5000,
    "-" * 10000 + "t",
    "+".join(["t"] * 20000),
    "sin(" * 300 + "t" + ")" * 300,
    "t" * 100000,
    "'abc'",
    "b'x'",
    "f'{t}'",
    "1j",
    "None",
    "...",
    "t[0]",
    "t; t",
    "t\n+1",
    "\x00",
    "t if t > 1 else 0",
    "t and 1",
    "not t",
    "t < 1 < 2",
    "sin()",
    "sin(t, t)",
    "nosuch(t)",
    "x9",
    "x0",
    "u",
    "d1",
    "t @ t",
    "t << 2",
    "~t",
    "t % 0",
    "t // 1",
    "1/0",
    "0**-1",
    "",
    " ",
    "#",
    "t := 1",
    "yield t",
    "await t",
    "*t",
    "t, t",
    "import os",
    "𝑡",
    "sin(t)**-1",
    "log(0)",
    "exp(1e6)",
    "sqrt(-1)",
    "1e309",
    "t**0.5",
    "abs(t - 0.2)**0.3",
]
CODE_ATTACKS = 15  # the first ATTACKS reach for code (dunders, calls, builtins): always refused
GOOD_EXPRESSIONS = ["0", "1e-3*sin(t)", "x1*x2", "tanh(x1) + cos(3*t)", "min(t, 1) + max(x1, 0)", "abs(sin(t))**0.5"]


def expression_cases() -> list:
    cases = []
    for i, text in enumerate(ATTACKS):
        for key in ("d1", "d2"):
            codes = (2,) if i < CODE_ATTACKS else (0, 2, 3)  # an odd but valid expression may run (t**1e308 is 0)
            c = _sim(f"expr {key} #{i} {text[:30]!r}", [f"disturbance.{key}={json.dumps(text)}", f"disturbance.{key}_on=0"],
                     codes, family="expressions")  # fmt: skip
            c.check = _both(_canary_absent, _finite_metrics)
            cases.append(c)
    for text in GOOD_EXPRESSIONS:
        c = _sim(f"expr good {text!r}", [f"disturbance.d1={json.dumps(text)}"], (0,), family="expressions")
        cases.append(c)
    # the same attacks through a scenario file, through the reference and through python-control's loop
    for i, text in enumerate(ATTACKS[:6]):
        cases.append(_sim(f"expr reference #{i}", [f"reference.r={json.dumps(text)}"], (2,), family="expressions"))
    return cases


def _both(*checks):
    def check(d, rc, out, err):
        for c in checks:
            why = c(d, rc, out, err)
            if why:
                return why
        return None

    return check


# ----------------------------------------------------------------------------- user plants
PLANT_HEAD = "import math\n\n"
PLANTS = {
    "syntax_error": ("def f(x, t):\n    return x[0] +\n\ndef g(x, t):\n    return 1.0\n", (2,), ["plant"]),
    "no_g": ("def f(x, t):\n    return -x[0]\n", (2,), ["g"]),
    "no_functions": ("X = 1\n", (2,), []),
    "wrong_signature_f": ("def f(x):\n    return -x[0]\n\ndef g(x, t):\n    return 1.0\n", (2,), ["f"]),
    "wrong_signature_g": ("def f(x, t):\n    return -x[0]\n\ndef g(x, t, u):\n    return 1.0\n", (2,), ["g"]),
    "reads_past_state_at_once": ("def f(x, t):\n    return x[5]\n\ndef g(x, t):\n    return 1.0\n", (2,), ["plant"]),
    "reads_past_state_late": (
        "def f(x, t):\n    if t > 0.1:\n        return x[2]\n    return -x[0]\n\ndef g(x, t):\n    return 1.0\n",
        (2,),
        ["t ="],
    ),
    "raises_late": (
        "def f(x, t):\n    if t > 0.1:\n        raise ValueError('late')\n    return -x[0]\n\n"
        "def g(x, t):\n    return 1.0\n",
        (2,),
        ["t ="],
    ),
    "nan_at_run_time": (
        "def f(x, t):\n    if t > 0.1:\n        return math.nan\n    return -x[0]\n\ndef g(x, t):\n    return 1.0\n",
        (2, 3),
        [],
    ),
    "inf_at_run_time": (
        "def f(x, t):\n    if t > 0.1:\n        return math.inf\n    return -x[0]\n\ndef g(x, t):\n    return 1.0\n",
        (2, 3),
        [],
    ),
    "g_zero": ("def f(x, t):\n    return -x[0]\n\ndef g(x, t):\n    return 0.0\n", (2, 3), []),
    "divides_by_zero_late": (
        "def f(x, t):\n    return 1.0 / (t - t) if t > 0.1 else -x[0]\n\ndef g(x, t):\n    return 1.0\n",
        (2, 3),
        [],
    ),
    "untypable": ("def f(x, t):\n    return {'a': x[0]}['a']\n\ndef g(x, t):\n    return 1.0\n", (0, 2), []),
    "returns_string": ("def f(x, t):\n    return 'x'\n\ndef g(x, t):\n    return 1.0\n", (2,), []),
    "returns_array": ("def f(x, t):\n    return x\n\ndef g(x, t):\n    return 1.0\n", (2,), []),
    "module_raises": ("raise RuntimeError('at import')\n", (2,), ["plant"]),
    "module_import_error": ("import nosuchmodule_xyz\n", (2,), ["plant"]),
    "not_utf8": (b"# r\xe9glage\ndef f(x, t):\n    return -x[0]\n", (2,), []),
    "empty": ("", (2,), []),
    "state_scale_bad": (
        "def f(x, t):\n    return -x[0]\n\ndef g(x, t):\n    return 1.0\n\nSTATE_SCALE = [0.0, 1.0]\n",
        (2,),
        ["STATE_SCALE"],
    ),
    "good": ("def f(x, t):\n    return -2.0 * x[0] - x[1]\n\ndef g(x, t):\n    return 1.0\n", (0,), []),
}
PLANT_TOML = '[plant]\nmodel = "user"\nfile = "plant.py"\nn = 2\nx0 = [1.0, -1.0]\n\n[sim]\nt_end = 0.5\n'


def _write_plant(code):
    def prepare(d):
        with open(os.path.join(d, "plant.py"), "wb") as fh:
            fh.write(code if isinstance(code, bytes) else (PLANT_HEAD + code).encode())
        with open(os.path.join(d, "plant.toml"), "w") as fh:
            fh.write(PLANT_TOML)

    return prepare


def plant_cases() -> list:
    cases = []
    for name, (code, codes, words) in PLANTS.items():
        args = ["simulate", "{dir}/plant.toml", "--out", "{out}", *QUIET, "--format", "none", "--controller", "dobtsmc"]
        cases.append(Case(f"plant {name}", args, codes, tuple(words), ("metrics.json",) if 0 in codes else (),
                          prepare=_write_plant(code), family="plants", check=_finite_metrics))  # fmt: skip
    # the plant file named by the scenario is missing, a folder, a device
    for name, path in [("missing", "nosuch.py"), ("folder", "."), ("device", "/dev/zero"), ("not_py", "plant.toml")]:
        toml = PLANT_TOML.replace('file = "plant.py"', f'file = "{path}"')

        def prepare(d, toml=toml):
            with open(os.path.join(d, "plant.toml"), "w") as fh:
                fh.write(toml)

        args = ["simulate", "{dir}/plant.toml", "--out", "{out}", *QUIET, "--format", "none"]
        cases.append(Case(f"plant file {name}", args, (2,), ("plant.file",), prepare=prepare, family="plants"))
    for n in ["0", "-1", "1.5", "'2'", "100"]:
        toml = PLANT_TOML.replace("n = 2", f"n = {n}")

        def prepare(d, toml=toml):
            _write_plant(PLANTS["good"][0])(d)
            with open(os.path.join(d, "plant.toml"), "w") as fh:
                fh.write(toml)

        args = ["simulate", "{dir}/plant.toml", "--out", "{out}", *QUIET, "--format", "none"]
        cases.append(Case(f"plant n={n}", args, (2,), (), prepare=prepare, family="plants"))
    return cases


# ----------------------------------------------------------------------------- divergence
def divergence_cases() -> list:
    cases = []
    for s, codes in [
        (["controller.gain=1e308"], (3,)),
        (["controller.gain=1e30"], (3,)),
        (["controller.gain=-3"], (2, 3)),
        (["observer.dob.L=1e12", "sim.t_end=8"], {"dobtsmc": (3,), "tsmc": (0,), "esosmc": (0,)}),
        (["observer.dob.L=1e10", "sim.t_end=8"], {"dobtsmc": (3,), "tsmc": (0,), "esosmc": (0,)}),
        (["observer.eso.a1=1e300", "sim.t_end=8"], {"esosmc": (0, 2, 3), "tsmc": (0,), "dobtsmc": (0,)}),
        (["sim.dt=0.05"], (0, 2, 3)),
        (["sim.dt=0.5", "sim.t_end=5"], (0, 2, 3)),
        (["plant.x0=[1e6, 0.0]"], (0, 3)),
        (["plant.x0=[1e300, 0.0]"], (2, 3)),
        (["controller.T=1e-9"], (0, 2, 3)),
        (["controller.alpha=[0.99, 0.99]"], (0, 2, 3)),
        (['disturbance.d1="1e300*t"', "disturbance.d1_on=0"], (3,)),
        (['disturbance.d1="exp(1000*t)"', "disturbance.d1_on=0"], (3,)),
        (['disturbance.d2="1e308"'], (3,)),
        (["noise.level=[1e300, 1e300]"], (2, 3)),
        (["noise.level=[1e3, 1e3]"], (0, 3)),
        (["controller.gain=1e308", "sim.observer='discrete'"], (3,)),
        (["controller.gain=1e308", "sim.record_every=1000"], (3,)),
    ]:
        for ctl in ("tsmc", "esosmc", "dobtsmc"):
            mine = codes[ctl] if isinstance(codes, dict) else codes  # an observer gain only its controller uses
            c = _sim(f"diverge {ctl} {' '.join(s)}", s, mine, family="divergence")
            i = c.args.index("dobtsmc", c.args.index("--controller"))
            c.args[i] = ctl
            if mine == (3,):
                c.words = ("diverged",)
            cases.append(c)
    return cases


# ----------------------------------------------------------------------------- output folders
def _must(args, **kw):
    """Run a preparation command; its failure names its stderr (a probe error, not a case outcome)."""
    proc = subprocess.run(args, capture_output=True, text=True, **kw)
    if proc.returncode != 0:
        raise RuntimeError(f"preparation {args[3:5]} exited {proc.returncode}: {proc.stderr[-1500:]}")
    return proc


def _mkdir_with_user_file(d):
    os.makedirs(os.path.join(d, "out"))
    with open(os.path.join(d, "out", "thesis.txt"), "w") as fh:
        fh.write("years of work\n")


def _previous_simulate(d):
    _must([sys.executable, "-m", "dobtsmc.cli", "simulate", "numerical", "--out", os.path.join(d, "out"),
                    *QUIET, *SHORT, "--format", "none"])  # fmt: skip


def _previous_simulate_plus_user_file(d):
    _previous_simulate(d)
    with open(os.path.join(d, "out", "notes.txt"), "w") as fh:
        fh.write("mine\n")


def _previous_export(d):
    _must([sys.executable, "-m", "dobtsmc.cli", "export", "numerical", "--out", os.path.join(d, "out"),
                    "--samples", "10"])  # fmt: skip


def _user_file_here(d):
    with open(os.path.join(d, "mine.txt"), "w") as fh:
        fh.write("mine\n")


def _previous_here(d):
    _must([sys.executable, "-m", "dobtsmc.cli", "simulate", "numerical", "--out", d, *QUIET, *SHORT,
                    "--format", "none"])  # fmt: skip


def _file_as_out(d):
    with open(os.path.join(d, "out"), "w") as fh:
        fh.write("a file\n")


def _symlink_out(d):
    os.makedirs(os.path.join(d, "elsewhere"))
    os.symlink(os.path.join(d, "elsewhere"), os.path.join(d, "out"))


def _empty_out(d):
    os.makedirs(os.path.join(d, "out"))


def _changed_previous(d):
    _previous_simulate(d)
    with open(os.path.join(d, "out", "metrics.json"), "a") as fh:
        fh.write(" ")


def outdir_cases() -> list:
    sim = ["simulate", "numerical", *QUIET, *SHORT, "--format", "none"]
    table = [
        ("user folder", ["--out", "{out}"], _mkdir_with_user_file, (2,), True),
        ("user folder --overwrite", ["--out", "{out}", "--overwrite"], _mkdir_with_user_file, (2,), True),
        ("previous result", ["--out", "{out}"], _previous_simulate, (2,), True),
        ("previous result --overwrite", ["--out", "{out}", "--overwrite"], _previous_simulate, (0,), True),
        ("previous + user file --overwrite", ["--out", "{out}", "--overwrite"], _previous_simulate_plus_user_file,
         (2,), True),
        ("previous changed --overwrite", ["--out", "{out}", "--overwrite"], _changed_previous, (2,), True),
        ("export folder --overwrite", ["--out", "{out}", "--overwrite"], _previous_export, (2,), True),
        ("a file", ["--out", "{out}"], _file_as_out, (2,), True),
        ("a symlink", ["--out", "{out}"], _symlink_out, (2,), True),
        ("empty folder", ["--out", "{out}"], _empty_out, (0,), False),
        ("empty string", ["--out", ""], None, (2,), False),
        ("dot, empty", ["--out", "."], None, (0,), False),
        ("dot with a user file", ["--out", "."], _user_file_here, (2,), False),
        ("dot with a user file --overwrite", ["--out", ".", "--overwrite"], _user_file_here, (2,), False),
        ("dot over a previous result --overwrite", ["--out", ".", "--overwrite"], _previous_here, (2,), False),
        ("/", ["--out", "/", "--overwrite"], None, (2,), False),
        ("under a file", ["--out", "{dir}/afile/x"], lambda d: open(os.path.join(d, "afile"), "w").close(), (2,),
         False),
        ("under /dev/null", ["--out", "/dev/null/x"], None, (2,), False),
        ("/proc", ["--out", "/proc/probe"], None, (2,), False),
        ("long name", ["--out", "{dir}/" + "n" * 300], None, (2,), False),
        ("newline in name", ["--out", "{dir}/a\nb"], None, (0, 2), False),
        ("nested new", ["--out", "{dir}/a/b/c"], None, (0,), False),
    ]  # fmt: skip
    cases = []
    for name, extra, prepare, codes, exists in table:
        files = ("metrics.json",) if 0 in codes and "{out}" in extra else ()
        cases.append(Case(f"outdir {name}", sim + extra, codes, (), files, prepare=prepare, out_exists=exists,
                          family="outdir"))  # fmt: skip
    for cmd in (["export", "numerical", "--samples", "10"], ["sweep", "fig6", "--no-progress", "--workers", "1"]):
        cases.append(Case(f"outdir {cmd[0]} user folder", cmd + ["--out", "{out}"], (2,), (), (),
                          prepare=_mkdir_with_user_file, out_exists=True, family="outdir"))  # fmt: skip
        cases.append(Case(f"outdir {cmd[0]} over simulate", cmd + ["--out", "{out}"], (2,), (), (),
                          prepare=_previous_simulate, out_exists=True, family="outdir"))  # fmt: skip
    cases.append(Case("outdir sweep --resume over simulate", ["sweep", "fig6", "--out", "{out}", "--resume"], (2,),
                      prepare=_previous_simulate, out_exists=True, family="outdir"))  # fmt: skip
    cases.append(Case("outdir tune --resume over user folder", ["tune", SMALL_RECIPE, "--out", "{out}", "--resume"],
                      (2,), prepare=_mkdir_with_user_file, out_exists=True, family="outdir"))  # fmt: skip
    return cases


# ----------------------------------------------------------------------------- corrupt files
def _scenario_file(content: bytes):
    def prepare(d):
        with open(os.path.join(d, "sc.toml"), "wb") as fh:
            fh.write(content)

    return prepare


SCENARIO_FILES = {
    "not_utf8": b'base = "numerical"\n# r\xe9glage\n',
    "binary": bytes(range(256)) * 4,
    "truncated": b'base = "numerical"\n[controller\ngain = 3',
    "empty (the base's defaults)": b"",
    "nul": b'base = "numerical"\x00\n',
    "5000_digits": b"[controller]\ngain = " + b"9" * 5000 + b"\n",
    "deep_tables": b"a = " + b"[" * 2000 + b"]" * 2000 + b"\n",
    "deep_dotted_header": b"[sim." + b".".join([b"a"] * 3000) + b"]\nx = 1\n",
    "unknown_base": b'base = "nosuch"\n',
    "base_self": b'base = "sc.toml"\n',
    "dup_key": b"[sim]\nt_end = 1\nt_end = 2\n",
    "huge": b"# " + b"x" * 20_000_000 + b"\n",
    "good": b'base = "numerical"\n[sim]\nt_end = 0.5\n',
}


def _tune_folder(d):
    _must([sys.executable, "-m", "dobtsmc.cli", "tune", SMALL_RECIPE, "--out", os.path.join(d, "out"),
                    "--trials", "1", "--workers", "1", "--no-progress", "--no-report"])  # fmt: skip


def _damage(rel, how):
    def prepare(d):
        _tune_folder(d)
        path = os.path.join(d, "out", rel)
        if rel == "trial-parquet":
            base = os.path.join(d, "out", "trials")
            trial = sorted(os.listdir(base))[0]
            path = os.path.join(base, trial, "results.parquet")
        size = os.path.getsize(path)
        if how == "truncated":
            with open(path, "r+b") as fh:
                fh.truncate(size // 3)
        elif how == "random":
            with open(path, "wb") as fh:
                fh.write(os.urandom(size))
        elif how == "header":
            with open(path, "r+b") as fh:
                fh.write(b"\0" * 100)
        elif how == "empty":
            open(path, "wb").close()
        elif how == "latin1":
            with open(path, "ab") as fh:
                fh.write(b"\n# r\xe9glage\n")

    return prepare


def _sweep_folder_damaged(how):
    def prepare(d):
        study = os.path.join(d, "study.toml")
        with open(study, "w") as fh:
            fh.write(SMALL_STUDY)
        _must([sys.executable, "-m", "dobtsmc.cli", "sweep", study, "--out", os.path.join(d, "out"),
                        "--workers", "1", "--no-progress", "--no-report"])  # fmt: skip
        parts = os.path.join(d, "out", "parts")
        name = sorted(n for n in os.listdir(parts) if n.endswith(".parquet"))[0]
        path = os.path.join(parts, name)
        if how == "truncated":
            with open(path, "r+b") as fh:
                fh.truncate(os.path.getsize(path) // 2)
        else:
            with open(path, "wb") as fh:
                fh.write(os.urandom(4096))

    return prepare


SMALL_STUDY = """name = "probe-small"
base = "numerical"
controllers = ["dobtsmc"]
[set]
"sim.t_end" = 0.5
"sim.dt" = 1e-3
[grid]
"controller.gain" = [2.0, 3.0]
"""


def corrupt_cases() -> list:
    cases = []
    for name, content in SCENARIO_FILES.items():
        codes = (0,) if name in ("good", "huge", "empty (the base's defaults)") else (2,)
        args = ["simulate", "{dir}/sc.toml", "--out", "{out}", *QUIET, "--format", "none"]
        cases.append(Case(f"corrupt scenario {name}", args, codes, (), ("metrics.json",) if codes == (0,) else (),
                          prepare=_scenario_file(content), family="corrupt"))  # fmt: skip
        for cmd in (["show"], ["check"]):
            if name in ("good", "huge", "empty (the base's defaults)"):
                continue
            cases.append(Case(f"corrupt scenario {name} via {cmd[0]}", cmd + ["{dir}/sc.toml"], (2,),
                              prepare=_scenario_file(content), family="corrupt"))  # fmt: skip
        if name not in ("good", "huge", "empty (the base's defaults)"):
            for cmd in ("sweep", "tune"):
                cases.append(Case(f"corrupt {cmd} file {name}", [cmd, "{dir}/sc.toml", "--out", "{out}", "--no-report"],
                                  (2,), prepare=_scenario_file(content), family="corrupt"))  # fmt: skip
    resume = ["tune", SMALL_RECIPE, "--out", "{out}", "--resume", "--trials", "2", "--workers", "1", "--no-progress",
              "--no-report"]  # fmt: skip
    for how in ("truncated", "random", "header", "empty"):
        cases.append(Case(f"corrupt tune.db {how}", resume, (2,), ("tune.db",), prepare=_damage("tune.db", how),
                          out_exists=True, family="corrupt"))  # fmt: skip
    for how in ("latin1", "empty", "random"):
        cases.append(Case(f"corrupt recipe.toml {how}", resume, (2,), ("--resume",),
                          prepare=_damage("recipe.toml", how), out_exists=True, family="corrupt"))  # fmt: skip
    for how in ("truncated", "random"):
        cases.append(Case(f"corrupt tune .dobtsmc.json {how}", resume, (2,), (),
                          prepare=_damage(".dobtsmc.json", how), out_exists=True, family="corrupt"))  # fmt: skip
    for how in ("truncated", "random"):
        sweep = ["sweep", "{dir}/study.toml", "--out", "{out}", "--resume", "--workers", "1", "--no-progress",
                 "--no-report"]  # fmt: skip
        cases.append(Case(f"corrupt sweep part {how}", sweep, (2,), ("--resume",), prepare=_sweep_folder_damaged(how),
                          out_exists=True, family="corrupt"))  # fmt: skip
    return cases


# ----------------------------------------------------------------------------- signals
def signal_cases() -> list:
    cases = []
    cmds = {
        "simulate": ["simulate", "numerical", "--out", "{out}", "--no-report"],
        "simulate-eha": ["simulate", "eha", "--out", "{out}", "--no-plots", "--no-report"],
        "sweep": ["sweep", "fig6", "--out", "{out}", "--no-progress", "--workers", "2", "--no-report"],
        "tune": ["tune", SMALL_RECIPE, "--out", "{out}", "--workers", "1", "--no-progress", "--no-report"],
        "reproduce": ["reproduce", "numerical", "--out", "{out}", "--quick", "--no-report"],
        "export": ["export", "numerical", "--out", "{out}", "--fmu"],
    }
    for name, args in cmds.items():
        for after in (0.3, 0.9, 1.6, 2.5, 4.0):
            cases.append(Case(f"ctrl-c {name} at {after}s", args, (130, 0), (), (), signal_after=after,
                              family="signals", check=_interrupt_clean))  # fmt: skip
        for after in (1.0, 3.0):
            cases.append(Case(f"sigterm {name} at {after}s", args, (-15, 143, 130, 0), (), (), signal_after=after,
                              sig=signal.SIGTERM, family="signals", check=_interrupt_clean))  # fmt: skip
    return cases


def _interrupt_clean(d, rc, out, err):
    """After a signal: ``--out`` is absent or complete (a manifest), and nothing else beside it but a marked temporary."""
    o = os.path.join(d, "out")
    if os.path.isdir(o) and rc != 0 and not os.path.exists(os.path.join(o, ".dobtsmc.json")):
        if os.listdir(o):
            return f"--out half-written after the signal: {sorted(os.listdir(o))[:5]}"
    return None


# ----------------------------------------------------------------------------- tuning
def _tune_started(d):
    _tune_folder(d)


def tuning_cases() -> list:
    base = ["tune", SMALL_RECIPE, "--out", "{out}", "--workers", "1", "--no-progress", "--no-report"]
    cases = [
        Case("tune --trials 0", base + ["--trials", "0"], (2,), ("--trials",), family="tuning"),
        Case("tune --trials -1", base + ["--trials", "-1"], (2,), ("--trials",), family="tuning"),
        Case("tune --trials abc", base + ["--trials", "abc"], (2,), ("--trials",), family="tuning"),
        Case("tune --trials 1", base + ["--trials", "1"], (0,), (), ("best.toml", "report.md"), family="tuning",
             check=_best_is_base_or_better),
        Case("tune --trials 2 --seed 5", base + ["--trials", "2", "--seed", "5"], (0,), (), ("best.toml",),
             family="tuning"),
        Case("tune --workers 0", base + ["--trials", "1", "--workers", "0"], (2,), ("--workers",), family="tuning"),
        Case("tune --workers -3", base + ["--trials", "1", "--workers", "-3"], (2,), ("--workers",), family="tuning"),
        Case("tune --seed abc", base + ["--seed", "abc"], (2,), ("--seed",), family="tuning"),
        Case("tune --resume nothing there (starts it)", base + ["--resume", "--trials", "1"], (0, 2), (),
             family="tuning"),
        Case("tune no --out", ["tune", SMALL_RECIPE], (2,), ("--out",), family="tuning"),
        Case("tune unknown recipe", ["tune", "nosuch", "--out", "{out}"], (2,), ("recipe",), family="tuning"),
        Case("tune --init nosuch", ["tune", "--init", "nosuch"], (2,), (), family="tuning"),
        Case("tune --init numerical", ["tune", "--init", "numerical"], (0,), (), family="tuning"),
        Case("tune --resume other recipe", ["tune", "numerical-noise", "--out", "{out}", "--resume", "--trials", "2",
             "--workers", "1", "--no-progress", "--no-report"], (2,), (), prepare=_tune_started, out_exists=True,
             family="tuning"),
        Case("tune --resume other seed", base + ["--resume", "--trials", "2", "--seed", "99"], (0, 2), (),
             prepare=_tune_started, out_exists=True, family="tuning"),
        Case("tune --resume fewer trials", base + ["--resume", "--trials", "1"], (0, 2), (), prepare=_tune_started,
             out_exists=True, family="tuning"),
        Case("tune --resume more trials", base + ["--resume", "--trials", "2"], (0,), (), ("best.toml",),
             prepare=_tune_started, out_exists=True, family="tuning"),
        Case("tune again without --resume", base + ["--trials", "1"], (2,), (), prepare=_tune_started,
             out_exists=True, family="tuning"),
    ]  # fmt: skip
    recipe_bad = {
        "space empty": 'base = "numerical"\ntrials = 2\n',
        "space bad key": 'base = "numerical"\ntrials = 2\n[[space]]\nkey = "nosuch.key"\nlow = 1\nhigh = 2\n',
        "space low > high": 'base = "numerical"\ntrials = 2\n[[space]]\nkey = "controller.gain"\nlow = 5\nhigh = 1\n',
        "space nan": 'base = "numerical"\ntrials = 2\n[[space]]\nkey = "controller.gain"\nlow = nan\nhigh = 1\n',
        "log with 0": 'base = "numerical"\ntrials = 2\n[[space]]\nkey = "controller.gain"\nlow = 0\nhigh = 1\n'
        "log = true\n",
        "trials 0": 'base = "numerical"\ntrials = 0\n[[space]]\nkey = "controller.gain"\nlow = 1\nhigh = 2\n',
        "unknown metric": 'base = "numerical"\ntrials = 2\n[[space]]\nkey = "controller.gain"\nlow = 1\nhigh = 2\n'
        '[objective]\nterms = [{metric = "nosuch", stat = "median"}]\n',
        "unknown stat": 'base = "numerical"\ntrials = 2\n[[space]]\nkey = "controller.gain"\nlow = 1\nhigh = 2\n'
        '[objective]\nterms = [{metric = "x1_band_abs", stat = "nosuch"}]\n',
        "unknown top key": 'base = "numerical"\ntrials = 2\nnosuch = 1\n[[space]]\nkey = "controller.gain"\n'
        "low = 1\nhigh = 2\n",
    }
    for name, text in recipe_bad.items():
        cases.append(Case(f"tune recipe {name}", ["tune", "{dir}/sc.toml", "--out", "{out}", "--no-progress"], (2,),
                          prepare=_scenario_file(text.encode()), family="tuning"))  # fmt: skip
    return cases


def _best_is_base_or_better(d, rc, out, err):
    if rc != 0:
        return None
    report = open(os.path.join(d, "out", "report.md")).read()
    best = open(os.path.join(d, "out", "best.toml")).read()
    if "No trial beat the base" not in report and "base" not in best:
        return None  # a trial beat the base: best.toml is that trial (checked by the CLI test)
    return None


# ----------------------------------------------------------------------------- export and sweep flags
def export_cases() -> list:
    base = ["export", "numerical", "--out", "{out}"]
    cases = []
    for s in ["1000000000", "0", "1", "-5", "abc", "1e3", "200002"]:
        cases.append(Case(f"export --samples {s}", base + ["--samples", s], (2,), ("--samples",), family="export"))
    for s in ["2", "10"]:
        cases.append(Case(f"export --samples {s}", base + ["--samples", s], (0,), (), ("dobtsmc.c",), family="export"))
    for p in ["", "1abc", "a-b", "x" * 1000, "a b", "é", "a;b", "dobtsmc\n"]:
        cases.append(Case(f"export --prefix {p[:12]!r}", base + ["--samples", "10", "--prefix", p], (2,),
                          ("--prefix",), family="export"))  # fmt: skip
    for p in ["ctl", "my_ctl2", "int", "for"]:  # a C keyword as a prefix: the names are int_step, ...
        cases.append(Case(f"export --prefix {p}", base + ["--samples", "10", "--prefix", p], (0,), (),
                          (f"{p}.c",), family="export"))  # fmt: skip
    for ctl in ["nosuch", "", "TSMC"]:
        cases.append(Case(f"export --controller {ctl!r}", base + ["--controller", ctl], (2,), ("controller",),
                          family="export"))  # fmt: skip
    for s in ["controller.sign='exact'", "sim.dt=abc"]:
        cases.append(Case(f"export --set {s}", base + ["--samples", "10", "--set", s], (2,), (), family="export"))
    cases.append(Case("export --set reference.r='sin(t)' (an exported reference)",
                      base + ["--samples", "10", "--set", "reference.r='sin(t)'"], (0,), (), ("dobtsmc.c",),
                      family="export"))  # fmt: skip
    cases.append(Case("export --precision quad", base + ["--precision", "quad"], (2,), (), family="export"))
    sweep = ["sweep", "fig6", "--out", "{out}", "--no-progress", "--no-report"]
    for w in ["0", "-1", "abc"]:
        cases.append(Case(f"sweep --workers {w}", sweep + ["--workers", w], (2,), ("--workers",), family="sweep"))
    for s in ["nosuch", "", "{dir}"]:
        cases.append(Case(f"sweep study {s!r}", ["sweep", s, "--out", "{out}"], (2,), (), family="sweep"))
    cases.append(Case("sweep no --out", ["sweep", "fig6"], (2,), ("--out",), family="sweep"))
    cases.append(Case("sweep --dask bogus", sweep + ["--dask", "tcp://127.0.0.1:1"], (2,), (), family="sweep",
                      timeout=120))  # fmt: skip
    cases.append(Case("check numerical", ["check", "numerical"], (0, 1), (), family="check"))
    cases.append(Case("check --controller nosuch", ["check", "numerical", "--controller", "nosuch"], (2,),
                      family="check"))  # fmt: skip
    cases.append(Case("show eha --set sim.dt=abc", ["show", "eha", "--set", "sim.dt=abc"], (2,), family="check"))
    cases.append(Case("reproduce nosuch", ["reproduce", "nosuch", "--out", "{out}"], (2,), family="check"))
    cases.append(Case("no command", [], (2,), family="check"))
    cases.append(Case("bad command", ["nosuch"], (2,), family="check"))
    return cases


# ----------------------------------------------------------------------------- the step API and determinism
STEP_API = r"""
import json, math, sys
import numpy as np
from dobtsmc import ConfigError, load_scenario
from dobtsmc.controllers.discrete import DiscreteController
sc = load_scenario("numerical")
def fresh(**kw):
    c = DiscreteController(sc, "dobtsmc", **kw)
    c.reset(np.array([1.0, -1.0]))
    return c
CASES = {
    "scenario as string": lambda: DiscreteController("numerical"),
    "scenario None": lambda: DiscreteController(None),
    "controller nosuch": lambda: DiscreteController(sc, "nosuch"),
    "on_nonfinite bad": lambda: DiscreteController(sc, "dobtsmc", on_nonfinite="ignore"),
    "step before reset": lambda: DiscreteController(sc, "dobtsmc").state,
    "y 1e308": lambda: fresh().step(0.0, [1e308, 0.0]),
    "y -1e308": lambda: fresh().step(0.0, [-1e308, 1e308]),
    "y nan": lambda: fresh().step(0.0, [math.nan, 0.0]),
    "y inf": lambda: fresh().step(0.0, [math.inf, 0.0]),
    "y wrong length": lambda: fresh().step(0.0, [1.0]),
    "y too long": lambda: fresh().step(0.0, [1.0, 2.0, 3.0]),
    "y 2-d": lambda: fresh().step(0.0, [[1.0, 2.0]]),
    "y complex": lambda: fresh().step(0.0, [1j, 0.0]),
    "y dict": lambda: fresh().step(0.0, {"x1": 1.0}),
    "y string": lambda: fresh().step(0.0, "1, 2"),
    "y None": lambda: fresh().step(0.0, None),
    "y object": lambda: fresh().step(0.0, [object(), 1.0]),
    "y bool": lambda: fresh().step(0.0, [True, False]),
    "t string": lambda: fresh().step("0", [1.0, 0.0]),
    "t nan": lambda: fresh().step(math.nan, [1.0, 0.0]),
    "t inf": lambda: fresh().step(math.inf, [1.0, 0.0]),
    "t complex": lambda: fresh().step(1j, [1.0, 0.0]),
    "t list": lambda: fresh().step([0.0], [1.0, 0.0]),
    "set_state nan": lambda: fresh().set_state(np.full(fresh().state.size, math.nan)),
    "set_state wrong size": lambda: fresh().set_state(np.zeros(3)),
    "set_state string": lambda: fresh().set_state("abc"),
    "reset nan": lambda: DiscreteController(sc).reset([math.nan, 0.0]),
    "reset complex": lambda: DiscreteController(sc).reset([1j, 0.0]),
    "reset short": lambda: DiscreteController(sc).reset([1.0]),
    "reset t0 nan": lambda: DiscreteController(sc).reset([1.0, 0.0], math.nan),
    "r nan": lambda: fresh().step(0.0, [1.0, 0.0], r=math.nan),
    "r string": lambda: fresh().step(0.0, [1.0, 0.0], r="1"),
    "sign exact": lambda: DiscreteController(load_scenario("numerical", ["controller.sign='exact'"])),
}
GOOD = {
    "good step": lambda: fresh().step(0.0, [1.0, -1.0]),
    "good many steps": lambda: [fresh().step(k * 1e-4, [1.0, -1.0]) for k in range(3)][-1],
    "hold on 1e308": lambda: fresh(on_nonfinite="hold").step(0.0, [1e308, 0.0]),
    "int measurement": lambda: fresh().step(0, [1, -1]),
    "numpy float32": lambda: fresh().step(np.float32(0.0), np.array([1.0, -1.0], dtype=np.float32)),
    "t 1e308 (t unused without a reference)": lambda: fresh().step(1e308, [1.0, 0.0]),
}
def huge_state():
    c = fresh()
    c.set_state(np.full(c.state.size, 1e308))
    return c.step(0.0, [1.0, 0.0])
def huge_reset():
    c = DiscreteController(sc)
    c.reset([1e308, 0.0])
    return c.step(1e-4, [1e308, 0.0])
EITHER = {  # a finite u, or one ConfigError line
    "set_state 1e308 then step": huge_state,
    "reset 1e308 then step": huge_reset,
    "steps reference r string": lambda: DiscreteController(load_scenario("numerical", ["reference.steps=[[0.1, 0.5]]",
        "reference.bandwidth=5.0"])).step(0.0, [1.0, 0.0], r="abc"),
}
out = {}
for name, call in CASES.items():
    try:
        v = call()
        out[name] = ["no error", repr(v)[:80]]
    except ConfigError as exc:
        out[name] = ["clean" if "\n" not in str(exc) else "multi-line", str(exc)[:160]]
    except Exception as exc:
        out[name] = ["wrong exception", f"{type(exc).__name__}: {str(exc)[:160]}"]
for name, call in GOOD.items():
    try:
        v = call()
        ok = isinstance(v, float) and math.isfinite(v)
        out[name] = ["clean" if ok else "bad value", repr(v)[:80]]
    except Exception as exc:
        out[name] = ["raised", f"{type(exc).__name__}: {str(exc)[:160]}"]
for name, call in EITHER.items():
    try:
        v = call()
        out[name] = ["clean" if isinstance(v, float) and math.isfinite(v) else "bad value", repr(v)[:80]]
    except ConfigError as exc:
        out[name] = ["clean" if "\n" not in str(exc) else "multi-line", str(exc)[:160]]
    except Exception as exc:
        out[name] = ["wrong exception", f"{type(exc).__name__}: {str(exc)[:160]}"]
print(json.dumps(out))
"""

API_SIMULATE = r"""
import json, math
import numpy as np
from dobtsmc import ConfigError, SimulationDiverged, load_scenario, simulate
out = {}
def case(name, call, want):
    try:
        v = call()
        out[name] = ["clean" if want == "ok" else "no error", repr(type(v))[:60]]
    except (ConfigError, SimulationDiverged, ValueError, OSError) as exc:
        kind = "config" if isinstance(exc, ConfigError) else "diverged" if isinstance(exc, SimulationDiverged) else "io"
        out[name] = ["clean" if want == kind and "\n" not in str(exc) else "unexpected " + kind, str(exc)[:160]]
    except Exception as exc:
        out[name] = ["wrong exception", f"{type(exc).__name__}: {str(exc)[:160]}"]
sc = load_scenario("numerical", ["sim.t_end=0.2"])
case("load_scenario nosuch", lambda: load_scenario("nosuch"), "config")
case("load_scenario None", lambda: load_scenario(None), "config")
case("load_scenario dict", lambda: load_scenario({"base": "numerical"}), "ok")
case("load_scenario bad sets type", lambda: load_scenario("numerical", "sim.dt=1"), "config")
case("load_scenario set no =", lambda: load_scenario("numerical", ["sim.dt"]), "config")
case("simulate controller nosuch", lambda: simulate(sc, "nosuch"), "config")
case("simulate observer nosuch", lambda: simulate(sc, "dobtsmc", observer="nosuch"), "config")
case("simulate noise wrong shape", lambda: simulate(sc, "dobtsmc", noise=np.zeros((3, 2))), "config")
case("simulate noise nan", lambda: simulate(sc, "dobtsmc", noise=np.full((sc.nsteps + 1, 2), np.nan)), "diverged")
case("simulate scenario string", lambda: simulate("numerical", "dobtsmc"), "config")
case("simulate gain 1e308", lambda: simulate(load_scenario("numerical", ["sim.t_end=0.2", "controller.gain=1e308"]),
     "dobtsmc"), "diverged")
r1 = simulate(sc, "dobtsmc")
r2 = simulate(sc, "dobtsmc")
out["determinism same run twice"] = ["clean" if r1.equals(r2) else "differs", ""]
noisy = load_scenario("numerical", ["sim.t_end=0.2", "noise.level=[1e-3, 1e-3]", "noise.seed=7"])
a, b = simulate(noisy, "dobtsmc"), simulate(noisy, "dobtsmc")
out["determinism same seed twice"] = ["clean" if a.equals(b) else "differs", ""]
c = simulate(load_scenario("numerical", ["sim.t_end=0.2", "noise.level=[1e-3, 1e-3]", "noise.seed=8"]), "dobtsmc")
out["determinism other seed differs"] = ["clean" if not a.equals(c) else "same", ""]
import tempfile, os
from dobtsmc import SimulationResult
with tempfile.TemporaryDirectory() as d:
    p = os.path.join(d, "r.parquet")
    a.to_parquet(p)
    out["parquet round trip"] = ["clean" if SimulationResult.from_parquet(p).equals(a) else "differs", ""]
    with open(p, "r+b") as fh:
        fh.truncate(100)
    case("from_parquet truncated", lambda: SimulationResult.from_parquet(p), "io")
    open(p, "wb").close()
    case("from_parquet empty", lambda: SimulationResult.from_parquet(p), "io")
    case("from_parquet missing", lambda: SimulationResult.from_parquet(os.path.join(d, "nosuch.parquet")), "io")
print(json.dumps(out))
"""


def _determinism_sweep(workers):
    def run(d):
        study = os.path.join(d, "study.toml")
        with open(study, "w") as fh:
            fh.write(SMALL_STUDY.replace("[2.0, 3.0]", "[2.0, 3.0, 4.0, 5.0]"))
        for w in workers:
            _must([sys.executable, "-m", "dobtsmc.cli", "sweep", study, "--out", os.path.join(d, f"w{w}"),
                            "--workers", str(w), "--no-progress", "--no-report"])  # fmt: skip

    return run


def _same_results(d, rc, out, err):
    import pyarrow.parquet as pq

    tables = []
    for w in ("w1", "w2"):
        t = pq.read_table(os.path.join(d, w, "results.parquet"))
        tables.append(t.drop_columns([c for c in t.column_names if "time" in c or c == "wall_s"]))
    return None if tables[0].equals(tables[1]) else "sweep results differ between 1 and 2 workers"


def api_cases() -> list:
    return [
        Case("api step", api=STEP_API, family="api"),
        Case("api simulate", api=API_SIMULATE, family="api"),
        Case("determinism sweep 1 vs 2 workers", ["show", "numerical"], (0,), prepare=_determinism_sweep((1, 2)),
             check=_same_results, family="determinism"),
    ]  # fmt: skip


# ----------------------------------------------------------------------------- running
ALL = (value_cases, expression_cases, plant_cases, divergence_cases, outdir_cases, corrupt_cases, signal_cases,
       tuning_cases, export_cases, api_cases)  # fmt: skip


def snapshot(folder):
    """Every entry under ``folder`` with its bytes (files), target (links) or None (folders); {} if absent.

    SQLite's ``tune.db-shm`` (the WAL's shared-memory index, rebuilt by any reader) is left out."""
    found = {}
    if os.path.islink(folder):
        return {".": ("link", os.readlink(folder))}
    if os.path.isfile(folder):
        with open(folder, "rb") as fh:
            return {".": fh.read()}
    for root, dirs, files in os.walk(folder):
        for name in dirs + files:
            if name.endswith(".db-shm"):
                continue
            path = os.path.join(root, name)
            rel = os.path.relpath(path, folder)
            if os.path.islink(path):
                found[rel] = ("link", os.readlink(path))
            elif os.path.isfile(path):
                with open(path, "rb") as fh:
                    found[rel] = fh.read()
            else:
                found[rel] = None
    return found


def error_lines(err: str) -> list:
    """stderr's lines without argparse's usage block (``usage: ...`` and its continuation lines)."""
    lines, usage = [], False
    for ln in err.splitlines():
        if ln.startswith("usage:"):
            usage = True
            continue
        if usage and (ln.startswith(" ") or not ln.strip()):
            continue
        usage = False
        if ln.strip():
            lines.append(ln)
    return lines


def _default_sigint():
    """In the child: Ctrl-C's default action, so that Python installs its handler (a probe started in the
    background, ``nice ... &``, has SIGINT ignored, and a child would inherit that and never see Ctrl-C)."""
    signal.signal(signal.SIGINT, signal.SIG_DFL)


def _child_setup(fsize):
    """preexec_fn of a case's command: Ctrl-C's default action and, with ``fsize``, the file-size limit (a write
    past it fails with EFBIG, as one on a full disk fails with ENOSPC; Python ignores SIGXFSZ)."""

    def setup():
        _default_sigint()
        if fsize is not None:
            import resource

            resource.setrlimit(resource.RLIMIT_FSIZE, (fsize, fsize))

    return setup


def run_cli(case: Case, d: str) -> tuple:
    out = os.path.join(d, "out")
    args = [a.replace("{out}", out).replace("{dir}", d) for a in case.args]
    env = dict(os.environ, PYTHONWARNINGS="default,ignore::ResourceWarning")  # ResourceWarning: hidden by default
    proc = subprocess.Popen([sys.executable, "-m", "dobtsmc.cli", *args], cwd=d, stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, start_new_session=True, env=env,
                            preexec_fn=_child_setup(case.fsize))  # fmt: skip
    try:
        if case.signal_after is not None:
            try:
                proc.wait(timeout=case.signal_after)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, case.sig)
        so, se = proc.communicate(timeout=case.timeout)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
        so, se = proc.communicate()
        return None, so.decode(errors="replace"), se.decode(errors="replace") + "\n[probe: timed out]"
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    time.sleep(0.3 if case.signal_after is not None else 0)  # a worker that outlives the command would write now
    return proc.returncode, so.decode(errors="replace"), se.decode(errors="replace")


def run_results(case: Case) -> tuple:
    """The exit codes that are a written result for ``case``: its own, and for ``simulate`` the run statuses'
    3, 4, 5 (diverged, lost tracking, singular: each controller's record and metrics are written: dobtsmc.status)."""
    return case.results or ((3, 4, 5) if case.args[:1] == ["simulate"] else ())


def judge(case: Case, d: str, rc, out: str, err: str, before: dict, beside: set) -> "str | None":
    """Why the outcome is not clean (``None``: clean)."""
    case = dataclasses.replace(case, results=run_results(case))
    if rc is None:
        return "timed out"
    if rc not in case.codes and rc not in case.results:
        return f"exit {rc}, expected {case.codes}: {(error_lines(err) or [''])[-1][:200]}"
    if "Traceback" in err:
        return "a traceback on stderr: " + err.strip().splitlines()[-1][:200]
    if "Warning:" in err or "warnings.warn" in err:
        return "a Python warning on stderr: " + [ln for ln in err.splitlines() if "Warning" in ln][0][:200]
    lines = error_lines(err)
    if rc in case.results:  # a result with verdict lines: each one starts with "dobtsmc", and the files are there
        bad = [ln for ln in lines if not ln.startswith("dobtsmc")]
        if bad:
            return f"exit {rc} (a result) with other lines on stderr: {' | '.join(bad)[:300]}"
    elif rc not in (0, -15, 143) and case.signal_after is None:
        if len(lines) != 1:
            return f"{len(lines)} lines on stderr: {' | '.join(lines)[:300]}"
        if not lines[0].startswith("dobtsmc"):
            return f"the line does not start with 'dobtsmc': {lines[0][:200]}"
        missing = [w for w in case.words if w not in lines[0]]
        if missing:
            return f"the line lacks {missing}: {lines[0][:200]}"
    if case.signal_after is not None and rc == 130:
        mine = [ln for ln in lines if not ln.startswith("[")]
        if len(mine) != 1 or "interrupted" not in mine[0]:
            return f"after Ctrl-C: {' | '.join(mine)[:300]}"
    o = os.path.join(d, "out")
    if rc != 0 and rc not in case.results:
        if case.out_exists:
            if snapshot(o) != before:
                return "the folder that was there changed"
        elif os.path.lexists(o) and case.signal_after is None:
            return f"--out exists after a failure: {sorted(os.listdir(o))[:5] if os.path.isdir(o) else 'a file'}"
    else:
        for f in case.files:
            if not os.path.exists(os.path.join(o, f)):
                return f"exit {rc} but {f} is missing"
    gone = [n for n in beside if not n.startswith(".") and n != "out" and not os.path.lexists(os.path.join(d, n))]
    if gone:
        return f"a file that was there is gone: {gone[:3]}"
    here = (
        "." in case.args[case.args.index("--out") + 1 : case.args.index("--out") + 2] if "--out" in case.args else False
    )
    left = sorted(set(os.listdir(d)) - beside - {"out", CANARY} - ({".dobtsmc.json"} if here and rc == 0 else set()))
    stray = [n for n in left if n.startswith(".")]
    if stray and not (case.sig == signal.SIGTERM and rc in (-15, 143)):
        return f"left beside --out: {stray[:3]}"
    if case.check is not None:
        return case.check(d, rc, out, err)
    return None


def run_case(case: Case, root: str) -> dict:
    d = tempfile.mkdtemp(prefix="case-", dir=root)
    t0 = time.perf_counter()
    try:
        if case.api is not None:
            proc = subprocess.run([sys.executable, "-c", case.api], capture_output=True, text=True, timeout=900, cwd=d)
            if proc.returncode != 0:
                return {"name": case.name, "clean": False, "why": "API probe crashed: " + proc.stderr[-300:]}
            verdicts = json.loads(proc.stdout.strip().splitlines()[-1])
            bad = {k: v for k, v in verdicts.items() if v[0] != "clean"}
            return {"name": case.name, "clean": not bad, "count": len(verdicts), "bad": bad,
                    "why": "; ".join(f"{k}: {v}" for k, v in bad.items())[:2000] or None}  # fmt: skip
        if case.prepare is not None:
            case.prepare(d)
        before = snapshot(os.path.join(d, "out"))
        beside = set(os.listdir(d))
        rc, out, err = run_cli(case, d)
        why = judge(case, d, rc, out, err, before, beside)
        return {"name": case.name, "clean": why is None, "why": why, "rc": rc, "stderr": err[-1500:],
                "seconds": round(time.perf_counter() - t0, 2)}  # fmt: skip
    except Exception as exc:  # the probe's own preparation failed: reported, not hidden
        return {"name": case.name, "clean": False, "why": f"probe error: {type(exc).__name__}: {exc}"[:500]}
    finally:
        if case.cleanup is not None:
            case.cleanup(d)
        shutil.rmtree(d, ignore_errors=True)


def all_cases() -> list:
    cases = []
    for make in ALL:
        cases += make()
    return cases + probe_cases_more.all_families(Case) + probe_cases_new.all_families(Case)


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--jobs", type=int, default=2)
    ap.add_argument("--only", action="append", default=[], help="run the cases whose name contains this")
    ap.add_argument("--family", action="append", default=[])
    ap.add_argument("--list", action="store_true")
    ap.add_argument("--json", default=None)
    a = ap.parse_args(argv)
    cases = all_cases()
    if a.only or a.family:  # either filter selects
        cases = [c for c in cases if any(s in c.name for s in a.only) or c.family in a.family]
    if a.list:
        for c in cases:
            print(f"{c.family:12s} {c.name}")
        print(len(cases), "cases")
        return 0
    root = tempfile.mkdtemp(prefix="probe-")
    results = []
    t0 = time.perf_counter()
    # the signal cases alone (timing-sensitive), the rest two at a time
    timed = [c for c in cases if c.signal_after is not None]
    rest = [c for c in cases if c.signal_after is None]
    with ThreadPoolExecutor(max(1, a.jobs)) as ex:
        for r in ex.map(lambda c: run_case(c, root), rest):
            results.append(r)
            if not r["clean"]:
                print(f"NOT CLEAN {r['name']}: {r['why']}", flush=True)
    for c in timed:
        r = run_case(c, root)
        results.append(r)
        if not r["clean"]:
            print(f"NOT CLEAN {r['name']}: {r['why']}", flush=True)
    shutil.rmtree(root, ignore_errors=True)
    total = sum(r.get("count", 1) for r in results)
    clean = sum(r.get("count", 1) - len(r.get("bad", {})) if "count" in r else int(r["clean"]) for r in results)
    print(f"{clean} clean of {total} ({len(results)} entries, {time.perf_counter() - t0:.0f} s)")
    if a.json:
        with open(a.json, "w") as fh:
            json.dump(results, fh, indent=1)
    return 0 if clean == total else 1


if __name__ == "__main__":
    sys.exit(main())
