"""Shared by bench_export.py and bench_embedded.py: get an export folder and run the C harness.

An export comes from, in this order: a folder given on the command line (``--dir``,
``--dir-single``), ``dobtsmc.export.export_controller`` on the numerical example when it
exists, or the hand-written stand-in of tests/standin_export.py (same interface, a
trivial law; its numbers say what the FMU/harness costs, not what the DOBTSMC law costs).
"""

from __future__ import annotations

import importlib
import os
import subprocess
import sys
import tempfile
from dataclasses import dataclass
from typing import Callable

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
HARNESS = os.path.join(HERE, "export_harness.c")
sys.path.insert(0, os.path.join(ROOT, "tests"))


@dataclass
class Export:
    dir: str
    prefix: str
    precision: str  # "double" or "single" (from sizeof(P_real_t))
    names: list  # measured signal names, from the vectors' header
    ts: float  # P_TS
    law: str  # what the C code is: "dobtsmc (numerical)", "stand-in" or "given folder"
    scenario: str = "numerical"
    sets: tuple = ()

    @property
    def vectors(self) -> str:
        return os.path.join(self.dir, f"{self.prefix}_vectors.csv")

    @property
    def source(self) -> str:
        return os.path.join(self.dir, f"{self.prefix}.c")


def add_export_arguments(ap) -> None:
    """The options both export benchmarks take: which export folders, or what to export."""
    ap.add_argument("--dir", help="export folder (double)")
    ap.add_argument("--dir-single", help="export folder (single)")
    ap.add_argument("--prefix", default="dobtsmc")
    ap.add_argument("--t-end", type=float, default=None, help="scenario length for export_controller")
    ap.add_argument("--scenario", default="numerical", help="scenario exported when no --dir is given")
    ap.add_argument("--set", action="append", default=[], help="scenario override (e.g. controller.sign=remark3)")


def export_controller() -> Callable | None:
    """``dobtsmc.export.export_controller`` if the exporter is there, else None."""
    try:
        return getattr(importlib.import_module("dobtsmc.export"), "export_controller", None)
    except ImportError:
        return None


def _describe(d: str, prefix: str, law: str) -> Export:
    from dobtsmc.export.fmu import _probe

    vec = os.path.join(d, f"{prefix}_vectors.csv")
    if not os.path.isfile(vec):
        raise FileNotFoundError(f"{vec}: an export folder holds P.h, P.c and P_vectors.csv")
    with open(vec) as fh:
        names = fh.readline().strip().split(",")[1:-1]
    with tempfile.TemporaryDirectory() as work:
        ny, ts, size = _probe("gcc", d, prefix, work)
    if ny != len(names):
        raise ValueError(f"{vec}: {len(names)} y columns but {prefix}_NY = {ny}")
    return Export(d, prefix, "double" if size >= 8 else "single", names, ts, law)


def prepare(
    work: str, prefix: str, given: dict, t_end: float | None = None, scenario: str = "numerical", sets: tuple = ()
) -> dict:
    """``{precision: Export}`` for double and single; ``given`` maps precision to a folder or None.

    Without a folder, ``export_controller`` exports DOBTSMC of ``scenario`` with ``sets``
    (e.g. ``("eha", ("controller.sign=remark3",))``; an ``exact`` sign cannot be exported).
    """
    exp = export_controller()
    out = {}
    for precision in ("double", "single"):
        if given.get(precision):
            e = _describe(given[precision], prefix, "given folder")
            if e.precision != precision:
                raise ValueError(f"{given[precision]}: {prefix}_real_t is {e.precision}, not {precision}")
        elif exp is not None:
            from dobtsmc import load_scenario

            d = os.path.join(work, f"export-{precision}")
            sc = load_scenario(scenario, list(sets) + ([f"sim.t_end={t_end}"] if t_end else []))
            exp(sc, "dobtsmc", d, prefix=prefix, precision=precision, fmu=False)
            e = _describe(d, prefix, f"dobtsmc ({scenario}{'; ' + ', '.join(sets) if sets else ''})")
            e.scenario, e.sets = scenario, tuple(sets)
        else:
            import standin_export

            d = standin_export.write_standin(os.path.join(work, f"standin-{precision}"), prefix, precision)
            e = _describe(d, prefix, "stand-in")
        out[precision] = e
    return out


def build_harness(cc: str, e: Export, exe: str, flags: list) -> str:
    cmd = [
        cc,
        "-std=c99",
        *flags,
        f"-DPFX={e.prefix}",
        f'-DPFX_HEADER="{e.prefix}.h"',
        "-I",
        e.dir,
        "-o",
        exe,
        HARNESS,
        e.source,
        "-lm",
    ]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} failed:\n{proc.stderr}")
    return exe


def run_harness(cmd: list, timeout: float = 600.0) -> dict:
    """Run the harness (``cmd`` ends with VECTORS [REPEATS]); its ``key value`` lines as a dict."""
    proc = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout)
    if proc.returncode != 0:
        raise RuntimeError(f"{' '.join(cmd)} exited {proc.returncode}:\n{proc.stderr}")
    return {k: float(v) for k, v in (line.split() for line in proc.stdout.splitlines() if line.strip())}
