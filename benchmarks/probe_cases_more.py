"""Probe case families for the commands and inputs added after the first probe: ``list``, ``--unset``,
scenario bases from files (chains, cycles, missing files), and faults of the machine: a folder that cannot
be written, a disk that fills up in the middle of writing (a file-size limit: the write fails with EFBIG
as it would with ENOSPC). Imported by benchmarks/probe_failure_paths.py (its ``ALL``), which runs them.
"""

from __future__ import annotations

import os
import stat

SHORT_SET = ["--set", "sim.t_end=0.5"]
SIM = ["simulate", "{dir}/sc.toml", "--out", "{out}", "--no-plots", "--no-report", "--format", "none"]


def _files(files: dict):
    """prepare(d): write ``files`` (name -> text or bytes) into the case's folder."""

    def prepare(d: str) -> None:
        for name, text in files.items():
            path = os.path.join(d, name)
            os.makedirs(os.path.dirname(path), exist_ok=True)
            with open(path, "wb") as fh:
                fh.write(text if isinstance(text, bytes) else text.encode())

    return prepare


def list_cases(Case) -> list:
    return [
        Case("list (every built-in)", ["list"], (0,), ("numerical", "eha"), family="list"),
        Case("list with an argument", ["list", "numerical"], (2,), (), family="list"),
        Case("list --out", ["list", "--out", "{out}"], (2,), (), family="list"),
    ]


UNSET = {  # --unset KEY -> allowed exit codes, words of the refusal
    "controller.gain": ((2,), ("controller.gain", "required")),  # a required key has no value to fall back to
    "controller.dobtsmc.gain": ((0,), ()),  # back to the generic controller.gain
    "noise.seed": ((0, 2), ("noise.seed",)),
    "sim.t_end": ((2,), ("sim.t_end",)),
    "nosuch.key": ((2,), ("nosuch.key",)),
    "controller.gian": ((2,), ("controller.gian",)),
    "plant.model": ((0, 2), ()),
    "": ((2,), ("--unset",)),
    "plant": ((2,), ("plant",)),
    "controller.": ((2,), ()),
    "x" * 5000: ((2,), ()),
}


def unset_cases(Case) -> list:
    cases = []
    for key, (codes, words) in UNSET.items():
        args = ["simulate", "numerical", "--out", "{out}", "--no-plots", "--no-report", "--format", "none"]
        args += ["--controller", "dobtsmc", *SHORT_SET, "--unset", key]
        cases.append(Case(f"unset {key[:30]!r}", args, codes, words, ("metrics.json",) if 0 in codes else (),
                          family="unset"))  # fmt: skip
    # --set after --unset of the same key: the order given
    args = ["simulate", "numerical", "--out", "{out}", "--no-plots", "--no-report", "--format", "none", "--unset",
            "controller.dobtsmc.gain", "--set", "controller.dobtsmc.gain=4.0", *SHORT_SET]  # fmt: skip
    cases.append(Case("unset then set", args, (0,), (), ("metrics.json",), family="unset"))
    cases.append(Case("show --unset", ["show", "numerical", "--unset", "controller.dobtsmc.gain"], (0,),
                      family="unset"))  # fmt: skip
    return cases


BASES = {  # files of the case's folder (sc.toml is run) -> exit codes, words
    "chain of two": ({"sc.toml": 'base = "a.toml"\n[sim]\nt_end = 0.5\n', "a.toml": 'base = "numerical"\n'}, (0,), ()),
    "chain into a subfolder": (
        {
            "sc.toml": 'base = "sub/a.toml"\n[sim]\nt_end = 0.5\n',
            "sub/a.toml": 'base = "../b.toml"\n',
            "b.toml": 'base = "numerical"\n',
        },
        (0,),
        (),
    ),  # fmt: skip
    "cycle of two": ({"sc.toml": 'base = "a.toml"\n', "a.toml": 'base = "sc.toml"\n'}, (2,), ("cycle",)),
    "cycle of three": (
        {"sc.toml": 'base = "a.toml"\n', "a.toml": 'base = "b.toml"\n', "b.toml": 'base = "a.toml"\n'},
        (2,),
        ("cycle",),
    ),  # fmt: skip
    "missing base file": ({"sc.toml": 'base = "gone.toml"\n'}, (2,), ("gone.toml",)),
    "base is a folder": ({"sc.toml": 'base = "sub"\n', "sub/x.toml": ""}, (2,), ("sub",)),
    "base not a string": ({"sc.toml": "base = 3\n"}, (2,), ("base",)),
    "base list": ({"sc.toml": 'base = ["numerical", "eha"]\n'}, (2,), ("base",)),
    "base broken TOML": ({"sc.toml": 'base = "a.toml"\n', "a.toml": "[sim\n"}, (2,), ("a.toml",)),
    "base with a bad value": (
        {"sc.toml": 'base = "a.toml"\n', "a.toml": 'base = "numerical"\n[sim]\ndt = -1\n'},
        (2,),
        ("sim.dt",),
    ),  # fmt: skip
    "base of another plant (eha over numerical keys)": ({"sc.toml": 'base = "eha"\n[plant]\nn = 3\n'}, (0, 2), ()),
    "base absolute path": ({"sc.toml": 'base = "/nonexistent/x.toml"\n'}, (2,), ("x.toml",)),
}


def base_cases(Case) -> list:
    cases = []
    for name, (files, codes, words) in BASES.items():
        out = ("metrics.json",) if 0 in codes else ()
        sets = [] if "sim.t_end" in files["sc.toml"] else SHORT_SET
        cases.append(Case(f"base {name}", [*SIM, *sets], codes, words, out, prepare=_files(files), family="bases"))
        cases.append(Case(f"base {name} via show", ["show", "{dir}/sc.toml"], codes, words, (),
                          prepare=_files(files), family="bases"))  # fmt: skip
    return cases


def _read_only(name: str):
    """prepare(d): a folder ``name`` (with a user's file) that cannot be written."""

    def prepare(d: str) -> None:
        path = os.path.join(d, name)
        os.makedirs(path, exist_ok=True)
        with open(os.path.join(path, "mine.txt"), "w") as fh:
            fh.write("a user's file\n")
        os.chmod(path, stat.S_IRUSR | stat.S_IXUSR)

    return prepare


def fault_cases(Case) -> list:
    sim = ["simulate", "numerical", "--controller", "dobtsmc", *SHORT_SET, "--no-report"]
    cases = []
    if os.geteuid() != 0:  # root writes into a read-only folder anyway
        cases.append(Case("fault read-only parent", [*sim, "--out", "{dir}/ro/out"], (2,), ("ro",),
                          prepare=_read_only("ro"), family="faults"))  # fmt: skip
        cases.append(Case("fault read-only --out (existing, overwrite)", [*sim, "--out", "{dir}/ro", "--overwrite"],
                          (2,), ("ro",), prepare=_read_only("ro"), family="faults"))  # fmt: skip
    for limit in (0, 4096, 200_000):  # bytes a process may write in a file: the disk is full at that size
        for cmd in (sim, ["export", "numerical", "--controller", "dobtsmc", "--samples", "200"],
                    ["sweep", "fig6", "--workers", "1", "--no-progress"]):  # fmt: skip
            cases.append(Case(f"fault disk full at {limit} B: {cmd[0]}", [*cmd, "--out", "{out}"], (0, 2),
                              ("--out",), fsize=limit, family="faults"))  # fmt: skip
    return cases


def all_families(Case) -> list:
    return [*list_cases(Case), *unset_cases(Case), *base_cases(Case), *fault_cases(Case)]
