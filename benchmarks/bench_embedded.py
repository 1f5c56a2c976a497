#!/usr/bin/env python3
"""The exported controller on ARM: Cortex-M4F size and stack, and an ARM Linux replay under QEMU.

Per precision (double, single):
  - ``arm-none-eabi-gcc -std=c99 -mcpu=cortex-m4 -mthumb -mfpu=fpv4-sp-d16 -mfloat-abi=hard
    -Os -c -fstack-usage -fcallgraph-info=su`` on P.c (single also with
    ``-Wdouble-promotion -Werror``): text/data/bss of P.o (``arm-none-eabi-size``), P_step's
    frame, and the worst-case stack from P_step down its call graph (own frames from the
    .su/.ci files; calls into libm/libgcc, e.g. the soft-double ``__aeabi_*`` routines the
    M4F needs for double, are listed: their frames are not in the .su files);
  - the linked footprint: a minimal main calling P_init/P_step, linked with newlib-nano
    (``--specs=nano.specs --specs=nosys.specs -Wl,--gc-sections -lm``), minus the same main
    without the controller: the bytes the controller adds with its library routines;
  - ``arm-linux-gnueabihf-gcc -std=c99 -O2 -static`` of P.c with the replay harness
    (benchmarks/export_harness.c), run under ``qemu-arm``: the largest ``|u - u_golden|``
    against the golden vectors; and P.c + P_test.c (the export's own test) run the same
    way, its last line printed.

Tools: ``apt-get install -y gcc-arm-none-eabi gcc-arm-linux-gnueabihf qemu-user``.  A
missing tool is reported and its part skipped (exit 0).  Not a CI test.

    python benchmarks/bench_embedded.py [--dir D] [--dir-single D] [--prefix P] [--json]
"""

from __future__ import annotations

import argparse
import json
import os
import re
import shutil
import subprocess
import sys
import tempfile

HERE = os.path.dirname(os.path.abspath(__file__))
sys.path.insert(0, HERE)
import export_common as ec  # noqa: E402

M4 = ["-std=c99", "-mcpu=cortex-m4", "-mthumb", "-mfpu=fpv4-sp-d16", "-mfloat-abi=hard", "-Os"]
TOOLS = {"m4": ["arm-none-eabi-gcc", "arm-none-eabi-size"], "qemu": ["arm-linux-gnueabihf-gcc", "qemu-arm"]}
MAIN = """#include "{P}.h"
volatile {P}_real_t y_in[{P}_NY];
volatile {P}_real_t u_out;
int main(void) {{
    {P}_real_t y[{P}_NY];
    int j;
#ifdef WITH_LAW
    {P}_state_t s;
    for (j = 0; j < {P}_NY; ++j) y[j] = y_in[j];
    {P}_init(&s, y);
    for (;;) {{ for (j = 0; j < {P}_NY; ++j) y[j] = y_in[j]; u_out = {P}_step(&s, y); }}
#else
    for (;;) {{ for (j = 0; j < {P}_NY; ++j) y[j] = y_in[j]; u_out = y[0]; }}
#endif
}}
"""


def run(cmd: list, cwd: str | None = None, timeout: float = 600.0) -> subprocess.CompletedProcess:
    return subprocess.run(cmd, capture_output=True, text=True, cwd=cwd, timeout=timeout)


def size(tool: str, path: str) -> dict:
    out = run([tool, path])
    if out.returncode != 0:
        raise RuntimeError(out.stderr)
    text, data, bss = (int(v) for v in out.stdout.splitlines()[1].split()[:3])
    return {"text": text, "data": data, "bss": bss}


def _fname(name: str) -> str:
    """One name for a function in both files: .ci says "FILE:f.constprop.0" for a static clone, .su "f.constprop"."""
    return re.sub(r"\.\d+$", "", name.rsplit(":", 1)[-1])


def parse_callgraph(ci: str, su: str) -> tuple[dict, dict]:
    """(frames {function: bytes}, edges {function: set of callees}) from the .su and .ci files."""
    frames, edges = {}, {}
    with open(su) as fh:
        for line in fh:
            loc, nbytes, _ = line.rstrip("\n").split("\t")
            frames[_fname(loc)] = int(nbytes)
    with open(ci) as fh:  # static functions (and their .constprop clones) are named "FILE:function" here
        for m in re.finditer(r'edge: \{ sourcename: "([^"]+)" targetname: "([^"]+)"', fh.read()):
            src, dst = (_fname(name) for name in m.groups())
            edges.setdefault(src, set()).add(dst)
    return frames, edges


def worst_stack(fn: str, frames: dict, edges: dict, seen: tuple = ()) -> tuple[int, set]:
    """Largest sum of own frames along a call path from ``fn``; the callees with no frame data."""
    if fn in seen:
        raise ValueError(f"recursion through {fn}: no static stack bound")
    if fn not in frames:
        return 0, {fn}
    best, ext = 0, set()
    for callee in sorted(edges.get(fn, ())):
        s, e = worst_stack(callee, frames, edges, seen + (fn,))
        best, ext = max(best, s), ext | e
    return frames[fn] + best, ext


def cortex_m4(e: ec.Export, work: str) -> dict:
    d = os.path.join(work, f"m4-{e.precision}")
    os.makedirs(d)
    warn = ["-Wall", "-Wextra"] + (["-Wdouble-promotion", "-Werror"] if e.precision == "single" else [])
    obj = os.path.join(d, f"{e.prefix}.o")
    cc = run(
        [
            "arm-none-eabi-gcc",
            *M4,
            *warn,
            "-c",
            "-fstack-usage",
            "-fcallgraph-info=su",
            "-I",
            e.dir,
            "-o",
            obj,
            e.source,
        ]
    )
    res = {"cflags": " ".join(M4 + warn), "compiles": cc.returncode == 0, "warnings": cc.stderr.strip()}
    if cc.returncode != 0:
        return res
    frames, edges = parse_callgraph(obj[:-2] + ".ci", obj[:-2] + ".su")
    step = f"{e.prefix}_step"
    worst, ext = worst_stack(step, frames, edges)
    res.update(
        {
            "object": size("arm-none-eabi-size", obj),
            "step_frame": frames.get(step),
            "init_frame": frames.get(f"{e.prefix}_init"),
            "worst_stack_own_frames": worst,
            "external_calls": sorted(ext),
        }
    )
    res["linked_delta"] = linked_delta(e, d)
    return res


def linked_delta(e: ec.Export, d: str) -> dict | str:
    main = os.path.join(d, "main.c")
    with open(main, "w") as fh:
        fh.write(MAIN.format(P=e.prefix))
    sizes = {}
    for tag, extra in (("with", ["-DWITH_LAW", e.source]), ("without", [])):
        elf = os.path.join(d, f"main-{tag}.elf")
        out = run(
            [
                "arm-none-eabi-gcc",
                *M4,
                "-ffunction-sections",
                "-fdata-sections",
                "--specs=nano.specs",
                "--specs=nosys.specs",
                "-Wl,--gc-sections",
                "-I",
                e.dir,
                "-o",
                elf,
                main,
                *extra,
                "-lm",
            ]
        )
        if out.returncode != 0:
            return f"link failed: {out.stderr.strip()[-400:]}"
        sizes[tag] = size("arm-none-eabi-size", elf)
    return {k: sizes["with"][k] - sizes["without"][k] for k in ("text", "data", "bss")} | {
        "image_text": sizes["with"]["text"]
    }


def qemu_replay(e: ec.Export, work: str) -> dict:
    d = os.path.join(work, f"qemu-{e.precision}")
    os.makedirs(d)
    exe = ec.build_harness("arm-linux-gnueabihf-gcc", e, os.path.join(d, "replay"), ["-O2", "-static"])
    r = ec.run_harness(["qemu-arm", exe, e.vectors, "0"])
    res = {
        "cflags": "-std=c99 -O2 -static",
        "samples": int(r["samples"]),
        "max_abs_diff": r["max_abs_diff"],
        "max_rel_diff": r["max_abs_diff"] / r["max_abs_u"] if r["max_abs_u"] else None,
    }
    test_c = os.path.join(e.dir, f"{e.prefix}_test.c")
    if os.path.isfile(test_c):
        ptest = os.path.join(d, "p_test")
        b = run(
            ["arm-linux-gnueabihf-gcc", "-std=c99", "-O2", "-static", "-I", e.dir, "-o", ptest, e.source, test_c, "-lm"]
        )
        if b.returncode != 0:
            res["p_test"] = f"build failed: {b.stderr.strip()[-400:]}"
        else:
            t = run(["qemu-arm", ptest, f"{e.prefix}_vectors.csv"], cwd=e.dir)
            lines = (t.stdout.strip() or t.stderr.strip() or "(no output)").splitlines()
            try:  # the export's P_test prints {samples, max_abs_diff, max_abs_u, twin_mismatch}
                j = json.loads(lines[-1])
                res["p_test"] = (
                    f"exit {t.returncode}: {j['samples']} samples, max |du| {j['max_abs_diff']:.3g}, "
                    f"twin mismatch {j['twin_mismatch']}"
                )
            except (ValueError, KeyError):
                res["p_test"] = f"exit {t.returncode}: {lines[-1]}"
    return res


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ec.add_export_arguments(ap)
    ap.add_argument("--json", action="store_true")
    a = ap.parse_args()
    missing = {part: [t for t in tools if shutil.which(t) is None] for part, tools in TOOLS.items()}
    out = {"missing_tools": [t for ts in missing.values() for t in ts], "m4": {}, "qemu": {}}
    with tempfile.TemporaryDirectory(prefix="bench-embedded-") as work:
        ex = ec.prepare(work, a.prefix, {"double": a.dir, "single": a.dir_single}, a.t_end, a.scenario, tuple(a.set))
        out["law"] = ex["double"].law
        for p, e in ex.items():
            if not missing["m4"]:
                out["m4"][p] = cortex_m4(e, work)
            if not missing["qemu"]:
                out["qemu"][p] = qemu_replay(e, work)
    print(json.dumps(out, indent=2) if a.json else table(out))
    failed = [p for p, r in out["m4"].items() if not r["compiles"]]
    return 1 if failed else 0


def _cell(v: object) -> str:
    return "-" if v is None else str(v)


def table(out: dict) -> str:
    lines = [f"law: {out['law']}"]
    if out["missing_tools"]:
        lines.append(
            f"missing: {', '.join(out['missing_tools'])} (apt-get install -y gcc-arm-none-eabi "
            "gcc-arm-linux-gnueabihf qemu-user); those parts skipped"
        )
    rows = []
    m4, q = out["m4"], out["qemu"]
    if m4:
        g = lambda p, *ks: _dig(m4.get(p), ks)  # noqa: E731
        rows += [
            (
                "Cortex-M4F -Os compiles (single: -Wdouble-promotion -Werror)",
                g("double", "compiles"),
                g("single", "compiles"),
            ),
            ("P.o text / data / bss (B)", _tdb(g("double", "object")), _tdb(g("single", "object"))),
            ("P_step frame (B)", g("double", "step_frame"), g("single", "step_frame")),
            (
                "worst-case stack from P_step, own frames (B)",
                g("double", "worst_stack_own_frames"),
                g("single", "worst_stack_own_frames"),
            ),
            ("  + calls outside P.c", _list(g("double", "external_calls")), _list(g("single", "external_calls"))),
            (
                "linked: bytes added, text / data / bss",
                _tdb(g("double", "linked_delta")),
                _tdb(g("single", "linked_delta")),
            ),
        ]
    if q:
        h = lambda p, *ks: _dig(q.get(p), ks)  # noqa: E731
        rows += [
            ("qemu-arm replay: samples", h("double", "samples"), h("single", "samples")),
            ("qemu-arm replay: max |u - u_golden|", _g(h("double", "max_abs_diff")), _g(h("single", "max_abs_diff"))),
            ("qemu-arm replay: max rel (to max |u|)", _g(h("double", "max_rel_diff")), _g(h("single", "max_rel_diff"))),
            ("qemu-arm P_test.c", h("double", "p_test"), h("single", "p_test")),
        ]
    w = max([len(r[0]) for r in rows] + [10])
    lines.append(f"{'':{w}}  {'double':>28}  {'single':>28}")
    lines += [f"{r[0]:{w}}  {_cell(r[1]):>28}  {_cell(r[2]):>28}" for r in rows]
    for p, r in m4.items():
        if r.get("warnings"):
            lines.append(f"[{p}] compiler said:\n{r['warnings']}")
    return "\n".join(lines)


def _dig(d: object, keys: tuple) -> object:
    for k in keys:
        if not isinstance(d, dict):
            return None
        d = d.get(k)
    return d


def _tdb(d: object) -> str | None:
    return None if not isinstance(d, dict) else f"{d['text']} / {d['data']} / {d['bss']}"


def _list(v: list | None) -> str | None:
    return None if v is None else (", ".join(v) if v else "none")


def _g(v: float | None) -> str | None:
    return None if v is None else f"{v:.3g}"


if __name__ == "__main__":
    sys.exit(main())
