#!/usr/bin/env python3
"""Build and run the hand-written C reference closed loop (stdlib only).

Compiles ``closed_loop.c`` with ``gcc -std=c99 -O2 -march=native ... -lm`` into
``benchmarks/c_ref/build/`` (gitignored), runs both controllers and prints
``{"tsmc": {...}, "dobtsmc": {...}}`` on stdout.  Physics sanity checks go to
stderr.

Other benchmarks can do::

    from benchmarks.c_ref.build_and_run import run_c_reference
    ref = run_c_reference(repeats=7)   # None if gcc is missing / build fails

Usage::

    python benchmarks/c_ref/build_and_run.py [--repeats N] [--build-dir DIR]
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent
SOURCE = HERE / "closed_loop.c"
DEFAULT_BUILD_DIR = HERE / "build"
CONTROLLERS = ("tsmc", "dobtsmc")
CFLAGS = ["-std=c99", "-O2", "-march=native"]


def _err(msg: str) -> None:
    print(f"[c_ref] {msg}", file=sys.stderr)


def build(build_dir: Path | str | None = None, cc: str = "gcc") -> Path | None:
    """Compile closed_loop.c; return the executable path or None on failure."""
    gcc = shutil.which(cc)
    if gcc is None:
        _err(f"{cc} not found on PATH; C reference skipped")
        return None
    build_dir = Path(build_dir) if build_dir is not None else DEFAULT_BUILD_DIR
    build_dir.mkdir(parents=True, exist_ok=True)
    exe = build_dir / "closed_loop"
    cmd = [gcc, *CFLAGS, "-o", str(exe), str(SOURCE), "-lm"]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if proc.returncode != 0:
        _err("compilation failed: " + " ".join(cmd) + "\n" + proc.stderr)
        return None
    return exe


def compiler_info(cc: str = "gcc") -> str | None:
    gcc = shutil.which(cc)
    if gcc is None:
        return None
    out = subprocess.run([gcc, "--version"], capture_output=True, text=True).stdout
    return out.splitlines()[0] if out else None


def run_controller(exe: Path, controller: str, repeats: int = 7) -> dict:
    proc = subprocess.run([str(exe), controller, str(int(repeats))], capture_output=True, text=True, check=True)
    return json.loads(proc.stdout.strip().splitlines()[-1])


def sanity_checks(results: dict) -> bool:
    """Print physics checks to stderr; return True if all pass."""
    ok_all = True

    def report(name: str, ok: bool, detail: str) -> None:
        nonlocal ok_all
        ok_all &= ok
        _err(f"{'PASS' if ok else 'FAIL'} {name}: {detail}")

    dob = results.get("dobtsmc")
    if dob is not None:
        x1 = dob["final"][0]
        d = dob["diag"]
        e = d["z2_final"] - d["d1_final"]
        report("dobtsmc |x1(20)| < 1e-7", abs(x1) < 1e-7, f"|x1| = {abs(x1):.3e}")
        report("dobtsmc |z2 - d1|(20) < 1e-5", abs(e) < 1e-5, f"|z2 - d1| = {abs(e):.3e}")
        _err(f"     dobtsmc max |z2 - d1| over t >= 15 s = {d['max_abs_z2_minus_d1_after_15s']:.3e}")
    ts = results.get("tsmc")
    if ts is not None:
        d = ts["diag"]
        x1 = ts["final"][0]
        ok = d["rms_x1_after_5s"] > 0.05 and abs(x1) > 1e-3
        report(
            "tsmc x1 does not converge after d1 switches on (t >= 5 s)",
            ok,
            f"x1(20) = {x1:.4g}, max|x1| = {d['max_abs_x1_after_5s']:.4g}, "
            f"rms x1 = {d['rms_x1_after_5s']:.4g} over t >= 5 s",
        )
    return ok_all


def run_c_reference(repeats: int = 7, build_dir: Path | str | None = None, check: bool = True) -> dict | None:
    """Build and run both controllers; returns {"tsmc": {...}, "dobtsmc": {...}}.

    Each entry is the JSON line emitted by the C program (ns_per_step is the
    median over ``repeats`` full simulations).  Returns None (with a message
    on stderr) if gcc is missing or the build/run fails.
    """
    exe = build(build_dir)
    if exe is None:
        return None
    results: dict = {}
    try:
        for ctrl in CONTROLLERS:
            results[ctrl] = run_controller(exe, ctrl, repeats)
    except (subprocess.CalledProcessError, json.JSONDecodeError, OSError) as exc:
        _err(f"running C reference failed: {exc}")
        return None
    if check:
        sanity_checks(results)
    return results


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--build-dir", default=None)
    args = ap.parse_args(argv)
    res = run_c_reference(args.repeats, args.build_dir)
    if res is None:
        return 1
    info = compiler_info()
    if info:
        _err(f"compiler: {info}; flags: {' '.join(CFLAGS)} -lm")
    for ctrl in CONTROLLERS:
        _err(f"{ctrl:8s} median {res[ctrl]['ns_per_step']:.1f} ns/step over {len(res[ctrl]['runs_ns_per_step'])} runs")
    print(json.dumps(res))
    return 0


if __name__ == "__main__":
    sys.exit(main())
