"""Probe case families for the commands and inputs added after probe_cases_more.py:
``dobtsmc design`` (bad scenarios, bad and hostile ``--set`` values, existing, read-only and full output
folders, Ctrl-C), physical plant files (malformed physics, hostile disturbance expressions, missing files),
the PID baseline and the input limits, ``reference.profile`` / ``reference.table``, and the exports'
reference input and tunable parameters (the C's ``P_set_params`` through a small harness; skipped without
a C compiler).  Imported by benchmarks/probe_failure_paths.py (its ``ALL``), which runs them:

    nice python benchmarks/probe_failure_paths.py --jobs 2 --family design --family physical --family pid \
        --family reference --family export-ref
"""

from __future__ import annotations

import json
import os
import shutil
import signal
import subprocess
import sys

from probe_cases_more import _files  # prepare(d): write name -> text or bytes into the case's folder

CANARY = "PROBE_CANARY"
QUIET = ["--no-plots", "--no-report", "--format", "none"]
SIM = ["simulate", "{dir}/sc.toml", "--out", "{out}", *QUIET, "--controller", "dobtsmc"]
# a cheap design: one bandwidth (6 candidates), no random plants, a short run of the numerical example
DESIGN_FAST = ["--set", "sim.t_end=0.5", "--set", "design.bandwidth=2", "--set", "design.robust_samples=0"]
DESIGN = ["design", "numerical", "--out", "{out}", "--quiet"]
DESIGN_RESULTS = (3, 4, 5)


def _fast_without(key: str) -> list:
    """DESIGN_FAST without its ``--set key=...``."""
    out = []
    for i in range(0, len(DESIGN_FAST), 2):
        if not DESIGN_FAST[i + 1].startswith(key + "="):
            out += DESIGN_FAST[i : i + 2]
    return out  # a design written whose verification found runs not ok (docs/design.md)


def _then(*preps):
    def prepare(d: str) -> None:
        for p in preps:
            p(d)

    return prepare


def _canary_absent(d, rc, out, err):
    return "an expression ran code (the canary file exists)" if os.path.exists(os.path.join(d, CANARY)) else None


# ----------------------------------------------------------------------------- read-only folders
def _immutable(path: str, on: bool) -> None:
    """Root writes into a folder whatever its mode: ``chattr +i`` makes it read-only for root too."""
    if os.geteuid() == 0:
        subprocess.run(["chattr", "+i" if on else "-i", path], check=on, capture_output=True)
    else:
        os.chmod(path, 0o500 if on else 0o700)


def _read_only(name: str, user_file: bool = True):
    def prepare(d: str) -> None:
        path = os.path.join(d, name)
        os.makedirs(path, exist_ok=True)
        if user_file:
            with open(os.path.join(path, "mine.txt"), "w") as fh:
                fh.write("a user's file\n")
        _immutable(path, True)

    return prepare


def _writable_again(name: str):
    def cleanup(d: str) -> None:
        path = os.path.join(d, name)
        if os.path.isdir(path):
            _immutable(path, False)

    return cleanup


def _read_only_possible() -> bool:
    return os.geteuid() != 0 or shutil.which("chattr") is not None


# ----------------------------------------------------------------------------- design
def _previous_design(d):
    proc = subprocess.run([sys.executable, "-m", "dobtsmc.cli", *DESIGN[:2], "--out", os.path.join(d, "out"),
                           "--quiet", *DESIGN_FAST], capture_output=True, text=True)  # fmt: skip
    if proc.returncode != 0:
        raise RuntimeError(f"preparation design exited {proc.returncode}: {proc.stderr[-800:]}")


def _user_folder(d):
    os.makedirs(os.path.join(d, "out"))
    with open(os.path.join(d, "out", "thesis.txt"), "w") as fh:
        fh.write("years of work\n")


def _design_written(d, rc, out, err):
    """A design that exits 0 (or with a verification verdict) wrote design.toml that loads as a scenario."""
    if rc not in (0, *DESIGN_RESULTS):
        return None
    path = os.path.join(d, "out", "design.toml")
    if not os.path.isfile(path):
        return f"exit {rc} but design.toml is missing"
    proc = subprocess.run([sys.executable, "-m", "dobtsmc.cli", "show", path], capture_output=True, text=True)
    if proc.returncode != 0:
        return f"design.toml does not load: {proc.stderr.strip()[-200:]}"
    return None


PHYS_OK = """STATES = {"pos": "m", "vel": "m/s"}
INPUT = {"F": "N"}
DISTURBANCES = {"load": "N"}


def dynamics(x, u, w, t, m=1.0, k=2.0):
    p, v = x
    (load,) = w
    return [v, (-k * p + u + load) / m]


def output(x, t):
    return x[0]
"""
PHYS_TOML = """[plant]
model = "physical"
file = "phys.py"
x0 = [0.5, 0.0]

[disturbance]
load = "0.1*sin(t)"

[sim]
t_end = 0.5
dt = 1e-3
"""
USER_TOML = '[plant]\nmodel = "user"\nfile = "plant.py"\nn = 2\nx0 = [1.0, -1.0]\n\n[sim]\nt_end = 0.5\n'


def design_cases(Case) -> list:
    fam = "design"
    cases = []
    for name, scen, words in [
        ("nosuch", "nosuch", ("nosuch",)),
        ("empty name", "", ()),
        ("a folder", "{dir}", ()),
        ("missing file", "{dir}/gone.toml", ("gone.toml",)),
        ("/dev/null", "/dev/null", ()),
    ]:
        cases.append(Case(f"design scenario {name}", ["design", scen, "--out", "{out}", "--quiet", *DESIGN_FAST],
                          (2,), words, family=fam))  # fmt: skip
    for name, files, words in [
        ("broken TOML", {"sc.toml": "[plant\n"}, ("sc.toml",)),
        ("not utf-8", {"sc.toml": b'base = "numerical"\n# r\xe9glage\n'}, ()),
        ("plant file missing", {"sc.toml": USER_TOML}, ("plant.file",)),
        ("plant file a folder", {"sc.toml": USER_TOML.replace("plant.py", "sub"), "sub/x": ""}, ("plant.file",)),
        ("physical file missing", {"sc.toml": PHYS_TOML}, ("plant.file",)),
        ("unknown key", {"sc.toml": 'base = "numerical"\n[design]\nnosuch = 1\n'}, ("design.nosuch",)),
        ("design not a table", {"sc.toml": 'base = "numerical"\ndesign = 3\n'}, ("design",)),
    ]:
        cases.append(Case(f"design file {name}", ["design", "{dir}/sc.toml", "--out", "{out}", "--quiet"], (2,),
                          words, prepare=_files(files), family=fam))  # fmt: skip
    bad_sets = {
        "design.bandwidth": ["-1", "nan", "inf", "'fast'", "[1.0]", "true", "1e400"],
        "design.settle_time": ["-1", "nan", "'x'", "inf"],
        "design.robust_samples": ["-1", "1.5", "1001", "'many'", "1e9", "true", "nan"],
        "design.robust_seed": ["-1", "'x'", "1.5"],
    }
    for key, values in bad_sets.items():
        for val in values:
            sets = _fast_without(key)
            cases.append(Case(f"design --set {key}={val}", [*DESIGN, *sets, "--set", f"{key}={val}"], (2,), (key,),
                              family=fam))  # fmt: skip
    hostile = [
        ("both wishes", ["design.settle_time=1.0"], ("design.settle_time",)),
        ("nosuch key", ["design.nosuch=1"], ("design.nosuch",)),
        ("bandwidth an attack", [f"design.bandwidth=\"__import__('os').system('touch {CANARY}')\""],
         ("design.bandwidth",)),
        ("disturbance attack", [f"disturbance.d1=\"__import__('os').system('touch {CANARY}')\""], ("d1",)),
        ("disturbance attribute", ["disturbance.d2=\"t.__class__\""], ("d2",)),
        ("5000-char value", ["design.bandwidth='" + "9" * 5000 + "'"], ("design.bandwidth",)),
        ("sim.dt=abc", ["sim.dt=abc"], ("sim.dt",)),
        ("controller.gain=nan", ["controller.gain=nan"], ("controller.gain",)),
        ("malformed set", ["design.bandwidth"], ()),
        ("plant.u_limit=[1, -1]", ["plant.u_limit=[1.0, -1.0]"], ("plant.u_limit",)),
    ]  # fmt: skip
    for name, sets, words in hostile:
        args = [*DESIGN, *DESIGN_FAST] + [a for s in sets for a in ("--set", s)]
        cases.append(Case(f"design hostile {name}", args, (2,), words, family=fam, check=_canary_absent))
    # values that are valid but extreme: a result (written, loadable) or one refusal line, never a traceback
    for name, sets in [
        ("bandwidth 1e-300", ["design.bandwidth=1e-300"]),
        ("bandwidth 1e12 (above the sampling)", ["design.bandwidth=1e12"]),
        ("settle_time 1e-9", ["design.bandwidth=0", "design.settle_time=1e-9"]),
    ]:
        args = [*DESIGN, *DESIGN_FAST] + [a for s in sets for a in ("--set", s)]
        cases.append(Case(f"design extreme {name}", args, (0, 2), (), family=fam, results=DESIGN_RESULTS,
                          check=_design_written, timeout=300))  # fmt: skip
    cases.append(Case("design good (fast)", [*DESIGN, *DESIGN_FAST], (0,), (), ("design.toml", "design.md"),
                      family=fam, results=DESIGN_RESULTS, check=_design_written, timeout=300))  # fmt: skip
    cases.append(Case("design a physical plant (fast)", ["design", "{dir}/sc.toml", "--out", "{out}", "--quiet",
                                                         *DESIGN_FAST], (0,), (), ("design.toml", "design.md"),
                      prepare=_files(_phys()), family=fam, results=DESIGN_RESULTS, check=_design_written,
                      timeout=300))  # fmt: skip
    # output folders: nothing already there is lost
    cases.append(Case("design no --out", ["design", "numerical", *DESIGN_FAST], (2,), ("--out",), family=fam))
    cases.append(Case("design --out a user folder", [*DESIGN, *DESIGN_FAST], (2,), ("out",), prepare=_user_folder,
                      out_exists=True, family=fam))  # fmt: skip
    cases.append(Case("design --out a previous design", [*DESIGN, *DESIGN_FAST], (2,), ("out",),
                      prepare=_previous_design, out_exists=True, family=fam))  # fmt: skip
    cases.append(Case("design --out a file", [*DESIGN, *DESIGN_FAST], (2,), ("out",),
                      prepare=_files({"out": "a file\n"}), out_exists=True, family=fam))  # fmt: skip
    cases.append(Case("design --out over a simulate result", [*DESIGN, *DESIGN_FAST], (2,), ("out",),
                      prepare=_previous_simulate, out_exists=True, family=fam))  # fmt: skip
    cases.append(Case("design --out empty folder", [*DESIGN, *DESIGN_FAST], (0,), (), ("design.toml",),
                      prepare=lambda d: os.makedirs(os.path.join(d, "out")), results=DESIGN_RESULTS,
                      family=fam, timeout=300))  # fmt: skip
    cases.append(Case("design --out under a file", ["design", "numerical", "--out", "{dir}/afile/x", *DESIGN_FAST],
                      (2,), ("afile",), prepare=_files({"afile": "x"}), family=fam))  # fmt: skip
    cases.append(Case("design --out /", ["design", "numerical", "--out", "/", *DESIGN_FAST], (2,), (), family=fam))
    if _read_only_possible():
        cases.append(Case("design read-only parent", ["design", "numerical", "--out", "{dir}/ro/out", "--quiet",
                                                     *DESIGN_FAST], (2,), ("ro",), prepare=_read_only("ro"),
                          cleanup=_writable_again("ro"), family=fam))  # fmt: skip
        cases.append(Case("design read-only empty --out", ["design", "numerical", "--out", "{dir}/ro", "--quiet",
                                                          *DESIGN_FAST], (2,), ("ro",),
                          prepare=_read_only("ro", user_file=False), cleanup=_writable_again("ro"),
                          family=fam))  # fmt: skip
    for limit in (0, 1000, 2200, 200_000):  # design.toml is about 1.9 kB, design.md 2.5 kB
        cases.append(Case(f"design disk full at {limit} B", [*DESIGN, *DESIGN_FAST], (0, 2), ("--out",),
                          fsize=limit, results=DESIGN_RESULTS, family=fam, timeout=300))  # fmt: skip
    for after in (0.3, 0.8, 1.2, 1.4, 1.5, 1.6, 1.7, 1.8, 2.0, 2.6, 3.5):  # a warm fast design: 1.5-5 s
        cases.append(Case(f"design ctrl-c at {after}s", [*DESIGN, *DESIGN_FAST], (130, 0), (), (),
                          signal_after=after, family=fam, check=_interrupt_clean))  # fmt: skip
    for after in (1.0, 2.2):
        cases.append(Case(f"design sigterm at {after}s", [*DESIGN, *DESIGN_FAST], (-15, 143, 130, 0), (), (),
                          signal_after=after, sig=signal.SIGTERM, family=fam, check=_interrupt_clean))  # fmt: skip
    return cases


def _previous_simulate(d):
    proc = subprocess.run(
        [
            sys.executable,
            "-m",
            "dobtsmc.cli",
            "simulate",
            "numerical",
            "--out",
            os.path.join(d, "out"),
            *QUIET,
            "--set",
            "sim.t_end=0.5",
        ],
        capture_output=True,
        text=True,
    )
    if proc.returncode != 0:
        raise RuntimeError(f"preparation simulate exited {proc.returncode}: {proc.stderr[-800:]}")


def _interrupt_clean(d, rc, out, err):
    o = os.path.join(d, "out")
    if os.path.isdir(o) and rc != 0 and not os.path.exists(os.path.join(o, ".dobtsmc.json")):
        if os.listdir(o):
            return f"--out half-written after the signal: {sorted(os.listdir(o))[:5]}"
    return None


# ----------------------------------------------------------------------------- physical plants
def _phys(dyn_body=None, head=None, extra="", toml_extra="", toml=None):
    """A physical plant file: PHYS_OK with its dynamics' body, its head (STATES/INPUT/DISTURBANCES) replaced."""
    text = PHYS_OK
    if head is not None:
        text = head + text[text.index("\n\n\ndef dynamics") :]
    if dyn_body is not None:
        start = text.index("    p, v = x")
        end = text.index("\n\n\ndef output")
        text = text[:start] + dyn_body + text[end:]
    text = text.replace("    p, v = x\n", "    pos, vel = x\n    p, v = pos, vel\n")
    return {"phys.py": text + extra, "sc.toml": (toml if toml is not None else PHYS_TOML) + toml_extra}


HUGE_SUM = " + ".join(f"{k}.0 * p" for k in range(20000))
_STATES_HEAD = 'STATES = {{"{}": "m", "vel": "m/s"}}\nINPUT = {{"F": "N"}}\nDISTURBANCES = {{"load": "N"}}'
PHYSICAL = {  # name -> (files, exit codes, words)
    "good": (_phys(), (0,), ()),
    "syntax error": (_phys("    p, v = x\n    return [v, (u +]\n"), (2,), ("phys.py",)),
    "unknown symbol": (_phys("    p, v = x\n    return [v, (u - q * p)]\n"), (2,), ("phys.py",)),
    "calls __import__ in dynamics": (
        _phys("    p, v = x\n    __import__('os')\n    return [v, u + p.__class__.__name__]\n"),
        (2,),
        ("phys.py",),
    ),
    "attribute access in dynamics": (_phys("    p, v = x\n    return [v, u + p.real]\n"), (0, 2), ()),
    "state's attribute call": (_phys("    p, v = x\n    return [v, u + p.conjugate()]\n"), (0, 2), ()),
    "returns a string": (_phys("    p, v = x\n    return [v, 'u']\n"), (2,), ()),
    "returns wrong length": (_phys("    p, v = x\n    return [v]\n"), (2,), ()),
    "returns None": (_phys("    p, v = x\n"), (2,), ()),
    "returns nan": (_phys("    p, v = x\n    return [v, u + float('nan')]\n"), (2,), ()),
    "raises": (_phys("    p, v = x\n    raise ValueError('mine')\n"), (2,), ("phys.py",)),
    "if on a state": (
        _phys("    p, v = x\n    if p > 0:\n        return [v, u - p]\n    return [v, u]\n"),
        (2,),
        ("phys.py",),
    ),
    "not affine in u": (_phys("    p, v = x\n    return [v, u * u - p]\n"), (2,), ()),
    "not affine in w": (_phys("    p, v = x\n    (load,) = w\n    return [v, u - p + load * load]\n"), (2,), ()),
    "input never reaches y": (_phys("    p, v = x\n    return [v, -p]\n"), (2,), ()),
    "relative degree 1": (_phys("    p, v = x\n    return [v + u, -p]\n"), (2,), ()),
    "singular input map at x0": (_phys("    p, v = x\n    return [v, v * u - p]\n"), (2,), ()),
    "singular input map everywhere (0*u)": (_phys("    p, v = x\n    return [v, 0 * u - p]\n"), (2,), ()),
    "huge sum": (_phys(f"    p, v = x\n    return [v, u + {HUGE_SUM}]\n"), (0, 2), ()),
    "deep nesting": (_phys("    p, v = x\n    return [v, u + " + "(" * 150 + "p" + ")" * 150 + "]\n"), (0, 2), ()),
    "huge power": (_phys("    p, v = x\n    return [v, u + p ** 100000]\n"), (0, 2)),
    "exp of exp": (
        _phys("    p, v = x\n    import math\n    return [v, u + " + "math.exp(" * 30 + "p" + ")" * 30 + "]\n"),
        (0, 2, 3),
    ),
    **{  # a state named like t, u, a chain state, the input, a disturbance or a parameter: refused naming it
        f"state named {what}": (_phys(head=_STATES_HEAD.format(name)), (2,), (name,))
        for what, name in [
            ("t", "t"),
            ("u", "u"),
            ("x1", "x1"),
            ("like the input", "F"),
            ("like a disturbance", "load"),
            ("like a parameter", "m"),
        ]
    },
    "state name not an identifier": (
        _phys(head='STATES = {"p os": "m", "vel": "m/s"}\nINPUT = {"F": "N"}\nDISTURBANCES = {"load": "N"}'),
        (0, 2),
        (),
    ),
    "STATES a list": (
        _phys(head='STATES = ["p", "v"]\nINPUT = {"F": "N"}\nDISTURBANCES = {"load": "N"}'),
        (2,),
        ("STATES",),
    ),
    "no STATES": (_phys(head='INPUT = {"F": "N"}\nDISTURBANCES = {"load": "N"}'), (2,), ("STATES",)),
    "two inputs": (
        _phys(head='STATES = {"pos": "m", "vel": "m/s"}\nINPUT = {"F": "N", "G": "N"}\nDISTURBANCES = {"load": "N"}'),
        (2,),
        ("INPUT",),
    ),
    "no dynamics": (
        {
            "phys.py": 'STATES = {"pos": "m", "vel": "m/s"}\nINPUT = {"F": "N"}\nDISTURBANCES = {"load": "N"}\n',
            "sc.toml": PHYS_TOML,
        },
        (2,),
        ("dynamics",),
    ),
    "empty file": ({"phys.py": "", "sc.toml": PHYS_TOML}, (2,), ()),
    "not utf-8": (
        {"phys.py": b"# r\xe9glage\n" + _phys()["phys.py"].encode(), "sc.toml": PHYS_TOML},
        (0, 2),
        (),
    ),  # compile() of the bytes takes a Latin-1 comment that `python phys.py` refuses
    "module raises": ({"phys.py": "raise RuntimeError('at import')\n", "sc.toml": PHYS_TOML}, (2,), ("phys.py",)),
    "module exits": ({"phys.py": "raise SystemExit(0)\n", "sc.toml": PHYS_TOML}, (2,), ("phys.py",)),
    "module interrupts": ({"phys.py": "raise KeyboardInterrupt\n", "sc.toml": PHYS_TOML}, (2, 130), ()),
    "x0 of 3": (_phys(toml=PHYS_TOML.replace("[0.5, 0.0]", "[0.5, 0.0, 1.0]")), (2,), ("plant.x0",)),
    "x0 unknown name": (_phys(toml=PHYS_TOML.replace("[0.5, 0.0]", "{ pos = 0.5, q = 0.0 }")), (2,), ("q",)),
    "plant.n given": (_phys(toml=PHYS_TOML.replace("[plant]\n", "[plant]\nn = 2\n")), (2,), ("plant.n",)),
    "disturbance of an unknown input": (
        _phys(toml=PHYS_TOML.replace("[disturbance]\n", '[disturbance]\nzz = "1"\n')),
        (2,),
        ("disturbance.zz",),
    ),
    "disturbance names an unknown symbol": (
        _phys(toml=PHYS_TOML.replace('load = "0.1*sin(t)"', 'load = "0.1*sin(q)"')),
        (2,),
        ("q",),
    ),
    "disturbance names a state and a parameter": (
        _phys(toml=PHYS_TOML.replace('load = "0.1*sin(t)"', 'load = "0.1*pos*k"')),
        (0,),
        (),
    ),
    "disturbance __import__": (
        _phys(toml=PHYS_TOML.replace('load = "0.1*sin(t)"', f"load = \"__import__('os').system('touch {CANARY}')\"")),
        (2,),
        ("load",),
    ),
    "disturbance attribute": (
        _phys(toml=PHYS_TOML.replace('load = "0.1*sin(t)"', 'load = "pos.__class__"')),
        (2,),
        ("load",),
    ),
    "disturbance huge": (
        _phys(toml=PHYS_TOML.replace('load = "0.1*sin(t)"', 'load = "' + "+".join(["pos"] * 20000) + '"')),
        (0, 2),
        (),
    ),
    "file missing": ({"sc.toml": PHYS_TOML}, (2,), ("plant.file",)),
    "file a folder": ({"sc.toml": PHYS_TOML.replace("phys.py", "sub"), "sub/x.py": PHYS_OK}, (2,), ("plant.file",)),
    "file /dev/zero": ({"sc.toml": PHYS_TOML.replace("phys.py", "/dev/zero")}, (2,), ("plant.file",)),
    "file the toml itself": ({"sc.toml": PHYS_TOML.replace("phys.py", "sc.toml")}, (2,), ()),
    "file not a string": ({"sc.toml": PHYS_TOML.replace('"phys.py"', "3")}, (2,), ("plant.file",)),
    "file empty string": ({"sc.toml": PHYS_TOML.replace('"phys.py"', '""')}, (2,), ("plant.file",)),
}


def physical_cases(Case) -> list:
    cases = []
    for name, spec in PHYSICAL.items():
        files, codes = spec[0], spec[1]
        words = spec[2] if len(spec) > 2 else ()
        out = ("metrics.json",) if 0 in codes else ()
        cases.append(Case(f"physical {name}", [*SIM, "--set", "sim.t_end=0.2"], codes, words, out,
                          prepare=_files(files), family="physical", check=_canary_absent, timeout=300))  # fmt: skip
        if name in ("syntax error", "singular input map at x0", "state named t", "file missing", "file a folder",
                    "disturbance __import__", "unknown symbol"):  # fmt: skip
            cases.append(Case(f"physical {name} via show", ["show", "{dir}/sc.toml"], codes, words,
                              prepare=_files(files), family="physical", check=_canary_absent))  # fmt: skip
            cases.append(Case(f"physical {name} via design", ["design", "{dir}/sc.toml", "--out", "{out}", "--quiet"],
                              codes, words, prepare=_files(files), family="physical",
                              check=_canary_absent))  # fmt: skip
    return cases


# ----------------------------------------------------------------------------- PID and input limits
PID_BAD = {
    "controller.kp": ["-1", "nan", "inf", "'fast'", "[1.0]", "true", "''"],
    "controller.ki": ["-1", "nan", "'x'"],
    "controller.kd": ["-1", "inf", "{a = 1}"],
    "controller.pid_filter": ["0", "-1", "nan", "'x'"],
    "controller.pid_crossover": ["-1", "nan", "inf", "'x'"],
    "controller.pid_margin": ["0", "-10", "90", "180", "nan", "'x'"],
    "controller.feedforward": ["'yes'", "1", "[]"],
    "controller.pid.kp": ["-1", "'x'"],
    "controller.pid_gains": ["[1.0, 2.0, 3.0, 4.0]"],
    "plant.u_limit": [
        "[1.0, -1.0]",
        "[0.0, 0.0]",
        "[nan, 1.0]",
        "[-inf, 1.0]",
        "[1.0, 2.0, 3.0]",
        "[1.0]",
        "[]",
        "-1",
        "'x'",
        "['a', 'b']",
    ],
    "plant.u_rate_limit": ["-1", "-1e-300", "nan", "inf", "'x'", "[1.0]", "true"],
}
PID_GOOD = [
    ["controller.kp=1.0", "controller.ki=0.0", "controller.kd=0.0"],
    ["controller.kp=0.0", "controller.ki=0.0", "controller.kd=0.0"],
    ["controller.pid_crossover=1e12"],
    ["controller.pid_crossover=1e-9"],
    ["controller.pid_margin=89.9"],
    ["controller.pid_filter=1e9"],
    ["controller.feedforward=true"],
    ["plant.u_limit=[-1.0, 2.0]"],
    ["plant.u_limit=[-1e-12, 1e-12]"],
    ["plant.u_limit=[1.0, 2.0]"],
    ["plant.u_rate_limit=1e-9"],
    ["plant.u_rate_limit=1e300"],
    ["controller.kp=1e300"],
]


def _pid(sets, codes, words=(), controller="pid"):
    args = ["simulate", "numerical", "--out", "{out}", *QUIET, "--controller", controller, "--set", "sim.t_end=0.3"]
    for s in sets:
        args += ["--set", s]
    return args, codes, words


def pid_cases(Case) -> list:
    cases = []
    for key, values in PID_BAD.items():
        for val in values:
            codes = (2,)
            if key == "controller.pid_gains":
                codes = (2,)
            args, codes, words = _pid([f"{key}={val}"], codes, (key,) if key != "controller.pid.kp" else ("kp",))
            cases.append(Case(f"pid {key}={val}", args, codes, words, family="pid"))
    for sets in PID_GOOD:
        args, codes, words = _pid(sets, (0, 3, 4))
        cases.append(Case(f"pid good {' '.join(sets)}", args, codes, words, ("metrics.json",), family="pid",
                          results=(3, 4)))  # fmt: skip
    for ctl, s in [
        ("pid", "controller.kp=1e300"),
        ("dobtsmc", "controller.gain=1e308"),
        ("pid", "plant.x0=[1e300, 0.0]"),
    ]:
        args = ["simulate", "numerical", "--out", "{out}", "--controller", ctl, "--set", "sim.t_end=0.3", "--set", s]
        cases.append(Case(f"diverged with plots and report: {ctl} {s}", args, (3,), (), ("metrics.json", "report.html"),
                          results=(3,), family="pid", timeout=300))  # fmt: skip
    for ctl in ("dobtsmc", "tsmc", "esosmc"):
        for s in ["plant.u_limit=[1.0, -1.0]", "plant.u_rate_limit=-1"]:
            args, codes, words = _pid([s], (2,), (s.split("=")[0],), controller=ctl)
            cases.append(Case(f"limits {ctl} {s}", args, codes, words, family="pid"))
    for cmd in (["check", "numerical", "--controller", "pid"], ["show", "numerical"]):
        for s in ["controller.kp=-1", "plant.u_limit=[1.0, -1.0]", "plant.u_rate_limit=-1"]:
            cases.append(Case(f"pid via {cmd[0]} {s}", [*cmd, "--set", s], (2,), (s.split("=")[0],), family="pid"))
    cases.append(Case("pid check good", ["check", "numerical", "--controller", "pid", "--set", "sim.t_end=0.3"],
                      (0, 1), (), family="pid"))  # fmt: skip
    for s in ["controller.kp=-1", "plant.u_limit=[1.0, -1.0]", "plant.u_rate_limit=-1", "controller.pid_margin=90"]:
        cases.append(Case(f"pid export {s}", ["export", "numerical", "--controller", "pid", "--out", "{out}",
                                              "--samples", "10", "--set", s], (2,), (s.split("=")[0],),
                          family="pid"))  # fmt: skip
    cases.append(Case("pid export good", ["export", "numerical", "--controller", "pid", "--out", "{out}", "--samples",
                                          "10"], (0,), (), ("dobtsmc.c",), family="pid"))  # fmt: skip
    return cases


# ----------------------------------------------------------------------------- reference.profile / reference.table
TRACK = ["simulate", "numerical", "--out", "{out}", *QUIET, "--controller", "dobtsmc", "--set", "sim.t_end=0.5"]
PROFILES = {
    "[]": (2,),
    "[[0.0, 1.0]]": (2,),
    "[[0.3, 0.0], [0.1, 1.0]]": (2,),
    "[[0.1, 0.0], [0.1, 1.0]]": (0, 2),
    "[[0.0, nan], [0.2, 1.0]]": (2,),
    "[[0.0, 0.0], [inf, 1.0]]": (2,),
    "[[0.0, 0.0], [nan, 1.0]]": (2,),
    "[[0.0, 'a'], [0.2, 1.0]]": (2,),
    "[[0.0, 0.0, 1.0], [0.2, 1.0, 2.0]]": (2,),
    "[0.0, 1.0]": (2,),
    "'ramp'": (2,),
    "[[-1.0, 0.0], [0.2, 1.0]]": (0, 2),
    "[[0.0, 0.0], [0.2, 1e300]]": (0, 2, 3, 4),
    "[[0.0, 0.0], [1e-300, 1.0]]": (0, 2, 3, 4),
}


def _profile_sets(v):
    return [f"reference.profile={v}", "reference.bandwidth=20.0"]


TABLES = {  # name -> (csv bytes or None (missing), exit codes)
    "good": (b"t,r\n0,0\n0.25,0.5\n0.5,1\n", (0, 3, 4)),
    "good with derivatives": (b"t,r,r_d1,r_d2\n0,0,0,0\n0.25,0,0,0\n0.5,0,0,0\n", (0,)),
    "missing file": (None, (2,)),
    "empty": (b"", (2,)),
    "header only": (b"t,r\n", (2,)),
    "two rows": (b"t,r\n0,0\n0.5,1\n", (2,)),
    "unsorted times": (b"t,r\n0,0\n0.4,1\n0.2,1\n0.5,1\n", (2,)),
    "repeated time": (b"t,r\n0,0\n0.2,1\n0.2,1\n0.5,1\n", (2,)),
    "nan": (b"t,r\n0,0\n0.25,nan\n0.5,1\n", (2,)),
    "inf time": (b"t,r\n0,0\n0.25,1\ninf,1\n", (2,)),
    "text cell": (b"t,r\n0,0\n0.25,abc\n0.5,1\n", (2,)),
    "short row": (b"t,r\n0,0\n0.25\n0.5,1\n", (2,)),
    "no r column": (b"t,y\n0,0\n0.25,1\n0.5,1\n", (2,)),
    "no t column": (b"time,r\n0,0\n0.25,1\n0.5,1\n", (2,)),
    "duplicate column": (b"t,r,r\n0,0,0\n0.25,1,1\n0.5,1,1\n", (2,)),
    "unknown column": (b"t,r,zz\n0,0,0\n0.25,1,1\n0.5,1,1\n", (0, 2)),
    "r_d9 beyond the order": (b"t,r,r_d9\n0,0,0\n0.25,1,1\n0.5,1,1\n", (0, 2)),
    "too short for the run": (b"t,r\n0,0\n0.1,1\n0.2,1\n", (2,)),
    "starts after 0": (b"t,r\n0.1,0\n0.2,1\n0.5,1\n", (2,)),
    "binary": (bytes(range(256)) * 8, (2,)),
    "not utf-8": (b"t,r\n0,0\n# r\xe9glage\n0.25,1\n0.5,1\n", (2,)),
    "semicolons": (b"t;r\n0;0\n0.25;1\n0.5;1\n", (2,)),
    "huge number": (b"t,r\n0,0\n0.25,1e400\n0.5,1\n", (2,)),
}


def _table_case(Case, name, content, codes, cmd="simulate", extra_sets=()):
    files = {"sc.toml": 'base = "numerical"\n[reference]\ntable = "traj.csv"\n[sim]\nt_end = 0.5\n'}
    if content is not None:
        files["traj.csv"] = content
    if cmd == "simulate":
        args = ["simulate", "{dir}/sc.toml", "--out", "{out}", *QUIET, "--controller", "dobtsmc"]
    elif cmd == "export":
        args = ["export", "{dir}/sc.toml", "--out", "{out}", "--samples", "10", "--set", "reference.source='input'"]
    else:
        args = [cmd, "{dir}/sc.toml"]
    for s in extra_sets:
        args += ["--set", s]
    words = ("reference.table",) if codes == (2,) else ()
    out = ("metrics.json",) if 0 in codes and cmd == "simulate" else ()
    return Case(f"reference table {name} via {cmd}", args, codes, words, out, prepare=_files(files),
                family="reference", results=tuple(c for c in codes if c in (3, 4)))  # fmt: skip


def reference_cases(Case) -> list:
    cases = []
    for v, codes in PROFILES.items():
        args = TRACK + [a for s in _profile_sets(v) for a in ("--set", s)]
        cases.append(Case(f"reference profile {v[:40]}", args, codes, ("reference.profile",) if codes == (2,) else (),
                          ("metrics.json",) if 0 in codes else (), family="reference",
                          results=tuple(c for c in codes if c in (3, 4))))  # fmt: skip
    cases.append(Case("reference profile and r", TRACK + ["--set", "reference.profile=[[0.0, 0.0], [0.2, 1.0]]",
                                                          "--set", "reference.r='sin(t)'"], (2,), ("reference",),
                      family="reference"))  # fmt: skip
    cases.append(Case("reference profile no bandwidth", TRACK + ["--set", "reference.profile=[[0.0, 0.0], [0.2, 1.0]]"],
                      (0, 2), (), family="reference"))  # fmt: skip
    for name, (content, codes) in TABLES.items():
        cases.append(_table_case(Case, name, content, codes))
        if name in ("missing file", "unsorted times", "nan", "empty", "good"):
            cases.append(_table_case(Case, name, content, (0,) if name == "good" else (2,), cmd="show"))
            cases.append(_table_case(Case, name, content, (0,) if name == "good" else (2,), cmd="export"))
    files = {"sc.toml": 'base = "numerical"\n[reference]\ntable = "sub"\n[sim]\nt_end = 0.5\n', "sub/x": ""}
    cases.append(Case("reference table a folder", ["simulate", "{dir}/sc.toml", "--out", "{out}", *QUIET], (2,),
                      ("reference.table",), prepare=_files(files), family="reference"))  # fmt: skip
    for v in ["3", "''", "[]", "'/dev/zero'", "'/dev/null'"]:
        cases.append(Case(f"reference table={v}", TRACK + ["--set", f"reference.table={v}"], (2,),
                          ("reference.table",), family="reference", timeout=120))  # fmt: skip
    files = {"sc.toml": 'base = "numerical"\n[reference]\ntable = "traj.csv"\nr = "sin(t)"\n[sim]\nt_end = 0.5\n',
             "traj.csv": TABLES["good"][0]}  # fmt: skip
    cases.append(Case("reference table and r", ["simulate", "{dir}/sc.toml", "--out", "{out}", *QUIET], (2,),
                      ("reference",), prepare=_files(files), family="reference"))  # fmt: skip
    return cases


# ----------------------------------------------------------------------------- exports: reference input, parameters
EXPORT = ["export", "numerical-tracking", "--out", "{out}", "--samples", "10"]
HARNESS = r"""
#include <math.h>
#include <stdio.h>
#include <string.h>
#include "dobtsmc.h"
static int bad = 0;
#define CHECK(name, expr) do { if (!(expr)) { printf("FAIL %s\n", name); bad = 1; } } while (0)
static void try_set(const char *name, dobtsmc_params_t q, int want) {
    dobtsmc_state_t s, before;
    dobtsmc_real_t y0[dobtsmc_NY] = {1.0, -1.0};
    dobtsmc_real_t ref[dobtsmc_NREF] = {0.0, 0.5, 0.0};
    int code;
    dobtsmc_init(&s, y0, ref);
    (void)dobtsmc_step(&s, y0, ref);
    memcpy(&before, &s, sizeof s);
    code = dobtsmc_set_params(&s, &q);
    if (code != want) { printf("FAIL %s: set_params %d, want %d\n", name, code, want); bad = 1; }
    if (want != 0 && memcmp(&before, &s, sizeof s) != 0) { printf("FAIL %s: state changed\n", name); bad = 1; }
    if (want != 0 && strlen(dobtsmc_params_error(code)) == 0) { printf("FAIL %s: no message\n", name); bad = 1; }
    {
        dobtsmc_state_t t;
        memset(&t, 0, sizeof t);
        code = dobtsmc_init_params(&t, y0, ref, &q);
        if (code != want) { printf("FAIL %s: init_params %d, want %d\n", name, code, want); bad = 1; }
    }
    if (want == 0) {
        dobtsmc_real_t u = dobtsmc_step(&s, y0, ref);
        CHECK(name, isfinite(u));
    }
}
int main(void) {
    dobtsmc_params_t q;
#define CASE(name, field_stmt, want) q = dobtsmc_DEFAULT_PARAMS; field_stmt; try_set(name, q, want)
    CASE("default", (void)0, 0);
    CASE("gain -1", q.gain = -1.0, dobtsmc_BAD_GAIN);
    CASE("gain 0", q.gain = 0.0, dobtsmc_BAD_GAIN);
    CASE("gain nan", q.gain = NAN, dobtsmc_BAD_GAIN);
    CASE("gain inf", q.gain = INFINITY, dobtsmc_BAD_GAIN);
    CASE("gain 4.5", q.gain = 4.5, 0);
    CASE("T 0", q.T = 0.0, dobtsmc_BAD_T);
    CASE("T nan", q.T = NAN, dobtsmc_BAD_T);
    CASE("c negative", q.c[0] = -1.0, dobtsmc_BAD_C);
    CASE("c nan", q.c[1] = NAN, dobtsmc_BAD_C);
    CASE("c zero", q.c[0] = 0.0, dobtsmc_BAD_C);
    CASE("alpha 1", q.alpha[1] = 1.0, dobtsmc_BAD_ALPHA);
    CASE("alpha 0", q.alpha[0] = 0.0, dobtsmc_BAD_ALPHA);
    CASE("alpha nan", q.alpha[0] = NAN, dobtsmc_BAD_ALPHA);
    CASE("dob_L -1", q.dob_L = -1.0, dobtsmc_BAD_DOB_L);
    CASE("dob_L nan", q.dob_L = NAN, dobtsmc_BAD_DOB_L);
    CASE("dob_L inf", q.dob_L = INFINITY, dobtsmc_BAD_DOB_L);
    CASE("gain and T bad (the first named)", (q.gain = -1.0, q.T = -1.0), dobtsmc_BAD_T);
    {
        dobtsmc_state_t s;
        dobtsmc_real_t y0[dobtsmc_NY] = {1.0, -1.0};
        dobtsmc_real_t ref[dobtsmc_NREF] = {NAN, 0.0, 0.0};
        dobtsmc_init(&s, y0, ref);
        (void)dobtsmc_step(&s, y0, ref);
    }
    printf(bad ? "BAD\n" : "OK\n");
    return bad;
}
"""


def _harness(d, rc, out, err):
    """The C export's P_set_params / P_init_params against bad values: the code, the state kept, a message."""
    if rc != 0:
        return None
    o = os.path.join(d, "out")
    with open(os.path.join(o, "harness.c"), "w") as fh:
        fh.write(HARNESS)
    cc = shutil.which("gcc") or shutil.which("cc")
    build = subprocess.run([cc, "-std=c99", "-O1", "-Wall", "-o", os.path.join(o, "harness"), os.path.join(o, "harness.c"),
                            os.path.join(o, "dobtsmc.c"), "-lm"], capture_output=True, text=True)  # fmt: skip
    if build.returncode != 0:
        return "harness does not build: " + build.stderr.strip()[-300:]
    run = subprocess.run([os.path.join(o, "harness")], capture_output=True, text=True, timeout=60)
    if run.returncode != 0:
        return "harness: " + " | ".join(run.stdout.strip().splitlines())[:400]
    return None


def _fmu_interface(d, rc, out, err):
    """The FMU's modelDescription.xml: inputs r, r_d1, r_d2 and a tunable parameter per design constant."""
    if rc != 0:
        return None
    import xml.etree.ElementTree as ET
    import zipfile

    with zipfile.ZipFile(os.path.join(d, "out", "dobtsmc.fmu")) as z:
        md = ET.fromstring(z.read("modelDescription.xml"))
    vars_ = {v.get("name"): v for v in md.iter("ScalarVariable")}
    missing = [n for n in ("r", "r_d1", "r_d2") if vars_.get(n) is None or vars_[n].get("causality") != "input"]
    tun = [n for n, v in vars_.items() if v.get("causality") == "parameter" and v.get("variability") == "tunable"]
    if missing:
        return f"FMU inputs missing: {missing}"
    if "controller.gain" not in tun:
        return f"controller.gain not a tunable parameter: {tun[:8]}"
    return None


FMU_PARAMS = r"""
import ctypes, json, os, sys, zipfile
import xml.etree.ElementTree as ET
fmu, where = sys.argv[1], sys.argv[2]
with zipfile.ZipFile(fmu) as z:
    z.extractall(where)
md = ET.parse(os.path.join(where, "modelDescription.xml")).getroot()
vr = {v.get("name"): int(v.get("valueReference")) for v in md.iter("ScalarVariable")}
ident = md.find("CoSimulation").get("modelIdentifier")
lib = ctypes.CDLL(os.path.join(where, "binaries", "linux64", ident + ".so"))
LOG = ctypes.CFUNCTYPE(None, ctypes.c_void_p, ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p)
ALLOC = ctypes.CFUNCTYPE(ctypes.c_void_p, ctypes.c_size_t, ctypes.c_size_t)
FREE = ctypes.CFUNCTYPE(None, ctypes.c_void_p)
libc = ctypes.CDLL(None)
libc.calloc.restype = ctypes.c_void_p
libc.calloc.argtypes = [ctypes.c_size_t, ctypes.c_size_t]
libc.free.argtypes = [ctypes.c_void_p]
logged = []
class Callbacks(ctypes.Structure):
    _fields_ = [("logger", LOG), ("allocateMemory", ALLOC), ("freeMemory", FREE), ("stepFinished", ctypes.c_void_p),
                ("componentEnvironment", ctypes.c_void_p)]
cb = Callbacks(LOG(lambda env, name, status, cat, msg: logged.append(msg.decode(errors="replace"))),
               ALLOC(lambda n, size: libc.calloc(n, size)), FREE(lambda p: libc.free(p)), None, None)
lib.fmi2Instantiate.restype = ctypes.c_void_p
lib.fmi2Instantiate.argtypes = [ctypes.c_char_p, ctypes.c_int, ctypes.c_char_p, ctypes.c_char_p,
                                ctypes.POINTER(Callbacks), ctypes.c_int, ctypes.c_int]
c = lib.fmi2Instantiate(b"probe", 1, md.get("guid").encode(), b"file:///", ctypes.byref(cb), 0, 1)
out = {}
def setr(names, values):
    n = len(names)
    return lib.fmi2SetReal(ctypes.c_void_p(c), (ctypes.c_uint * n)(*[vr[k] for k in names]), ctypes.c_size_t(n),
                           (ctypes.c_double * n)(*values))
def getr(name):
    v = (ctypes.c_double * 1)()
    lib.fmi2GetReal(ctypes.c_void_p(c), (ctypes.c_uint * 1)(vr[name]), ctypes.c_size_t(1), v)
    return v[0]
lib.fmi2SetupExperiment.argtypes = [ctypes.c_void_p, ctypes.c_int, ctypes.c_double, ctypes.c_double, ctypes.c_int,
                                    ctypes.c_double]
lib.fmi2DoStep.argtypes = [ctypes.c_void_p, ctypes.c_double, ctypes.c_double, ctypes.c_int]
ts = float(next(v.find("Real").get("start") for v in md.iter("ScalarVariable") if v.get("name") == "Ts"))
gain0 = getr("controller.gain")
ok = lambda name, cond, *why: out.__setitem__(name, ["clean" if cond else "bad", *map(str, why)])
ok("setup", lib.fmi2SetupExperiment(c, 0, 0.0, 0.0, 0, 0.0) == 0)
ok("enter init", lib.fmi2EnterInitializationMode(ctypes.c_void_p(c)) == 0)
setr(["x1", "x2", "r", "r_d1", "r_d2"], [1.0, -1.0, 0.0, 0.5, 0.0])
setr(["controller.gain"], [-1.0])
st = lib.fmi2ExitInitializationMode(ctypes.c_void_p(c))
ok("init with gain -1 refused at exit", st == 3, st, logged[-1:] )
setr(["controller.gain"], [gain0])
st = lib.fmi2ExitInitializationMode(ctypes.c_void_p(c))
ok("init again with the gain back", st == 0, st, logged[-1:])
for name, vals in [("gain nan", {"controller.gain": float("nan")}), ("gain -1", {"controller.gain": -1.0}),
                   ("gain inf", {"controller.gain": float("inf")}), ("c[0] -1", {"controller.c[0]": -1.0}),
                   ("T 0", {"controller.T": 0.0}), ("alpha[1] 1", {"controller.alpha[1]": 1.0}),
                   ("gain 4.5 with T -1 (together)", {"controller.gain": 4.5, "controller.T": -1.0})]:
    if any(k not in vr for k in vals):
        ok(name, False, "no such parameter", [k for k in vals if k not in vr])
        continue
    st = setr(list(vals), list(vals.values()))
    ok(f"step-time {name} refused, gain kept", st == 3 and getr("controller.gain") == gain0, st,
       getr("controller.gain"), logged[-1:])
st = lib.fmi2DoStep(c, 0.0, ts, 1)
ok("a step after the refusals", st == 0 and abs(getr("u")) < 1e300, st, getr("u"))
st = setr(["controller.gain"], [4.5])
ok("gain 4.5 accepted", st == 0 and getr("controller.gain") == 4.5, st, getr("controller.gain"))
st = lib.fmi2SetReal(ctypes.c_void_p(c), (ctypes.c_uint * 1)(10 ** 6), ctypes.c_size_t(1), (ctypes.c_double * 1)(1.0))
ok("an unknown value reference refused", st == 3, st)
lib.fmi2Terminate(ctypes.c_void_p(c))
lib.fmi2FreeInstance.restype = None
lib.fmi2FreeInstance(ctypes.c_void_p(c))
print(json.dumps(out))
"""


def _fmu_params(d, rc, out, err):
    """The FMU's tunable parameters through FMI 2.0 itself (ctypes, no FMPy): a refused value returns fmi2Error,
    names the rule in the log and leaves every parameter as it was."""
    why = _fmu_interface(d, rc, out, err)
    if why or rc != 0:
        return why
    proc = subprocess.run([sys.executable, "-c", FMU_PARAMS, os.path.join(d, "out", "dobtsmc.fmu"),
                           os.path.join(d, "fmu")], capture_output=True, text=True, timeout=120)  # fmt: skip
    if proc.returncode != 0:
        return "FMU probe crashed: " + proc.stderr.strip()[-400:]
    verdicts = json.loads(proc.stdout.strip().splitlines()[-1])
    bad = {k: v for k, v in verdicts.items() if v[0] != "clean"}
    return "; ".join(f"{k}: {v}" for k, v in bad.items())[:800] or None


def export_ref_cases(Case) -> list:
    fam = "export-ref"
    cases = []
    for v in ["'inputs'", "1", "''", "true", "['input']", "'INPUT'", "'" + "i" * 3000 + "'"]:
        cases.append(Case(f"export reference.source={v[:20]}", [*EXPORT, "--set", f"reference.source={v}"], (2,),
                          ("reference.source",), family=fam))  # fmt: skip
    for sets, codes, words in [
        (
            [
                "reference.source='input'",
                "reference.steps=[[0.1, 0.5]]",
                "reference.bandwidth=5.0",
                "--unset",
                "reference.r",
            ],
            (0, 2),
            (),
        ),
        (["reference.source='input'", "--unset", "reference.r"], (2,), ("reference",)),
        (["reference.source='input'", "controller.gain=-1"], (2,), ("controller.gain",)),
        (["reference.source='input'", "controller.gain=nan"], (2,), ("controller.gain",)),
        (["reference.source='input'", "controller.c=[-1.0, 1.0]"], (2,), ("controller.c",)),
        (["reference.source='input'", "controller.alpha=[1.0, 1.0]"], (2,), ("controller.alpha",)),
        (["reference.source='input'", "observer.dob.L=0"], (2,), ("observer.dob.L",)),
        (["reference.source='input'", "controller.T=inf"], (2,), ("controller.T",)),
        (["reference.source='input'", "reference.r='__import__(\"os\")'"], (2,), ("reference.r",)),
        (["reference.source='input'", "controller.sign='exact'"], (2,), ("sign",)),
    ]:
        args = list(EXPORT)
        it = iter(sets)
        for s in it:
            args += ["--unset", next(it)] if s == "--unset" else ["--set", s]
        cases.append(Case(f"export ref {' '.join(sets)[:70]}", args, codes, words, family=fam,
                          check=_canary_absent))  # fmt: skip
    for ctl in ("pid", "tsmc", "esosmc"):
        cases.append(Case(f"export ref {ctl} source=input", ["export", "numerical-tracking", "--controller", ctl,
                                                             "--out", "{out}", "--samples", "10", "--set",
                                                             "reference.source='input'"], (0,), (), ("dobtsmc.c",),
                          family=fam))  # fmt: skip
    for name in ("--precision quad", "--precision ''", "--controller ''", "--controller DOBTSMC", "--prefix 9x",
                 "--samples 0"):  # fmt: skip
        flag, val = name.split(" ", 1)
        val = "" if val == "''" else val
        cases.append(Case(f"export target {name}", [*EXPORT, flag, val], (2,), (flag,), family=fam))
    if shutil.which("gcc") or shutil.which("cc"):
        cases.append(Case("export ref C harness: P_set_params bad values", [*EXPORT, "--set",
                                                                           "reference.source='input'"], (0,), (),
                          ("dobtsmc.c", "dobtsmc.h"), family=fam, check=_harness, timeout=300))  # fmt: skip
        cases.append(Case("export ref FMU interface and parameters", [*EXPORT, "--fmu", "--set",
                                                                      "reference.source='input'"], (0,), (),
                          ("dobtsmc.fmu",), family=fam, check=_fmu_params, timeout=300))  # fmt: skip
        cases.append(Case("export ref FMU --set gain=-1", [*EXPORT, "--fmu", "--set", "reference.source='input'",
                                                           "--set", "controller.gain=-1"], (2,), ("controller.gain",),
                          family=fam))  # fmt: skip
        cases.append(Case("export FMU disk full at 4096 B", [*EXPORT, "--fmu", "--set", "reference.source='input'"],
                          (0, 2), ("--out",), fsize=4096, family=fam, timeout=300))  # fmt: skip
    return cases


def all_families(Case) -> list:
    return [*design_cases(Case), *physical_cases(Case), *pid_cases(Case), *reference_cases(Case),
            *export_ref_cases(Case)]  # fmt: skip


if __name__ == "__main__":
    print(json.dumps(sorted({c for c in ("design", "physical", "pid", "reference", "export-ref")})))
