"""The records do not depend on which kernels the CPU selects.

One short DOBTSMC run of every built-in scenario and of two sensor sets (tests/cpu_probe.py), each in
a subprocess, under settings that make this machine compute as another CPU would:

- ``OPENBLAS_CORETYPE`` = Haswell, SkylakeX, Prescott: OpenBLAS's kernels for those CPUs (FMA or not,
  other blockings and orders of a sum);
- ``NPY_DISABLE_CPU_FEATURES``: numpy's own SIMD loops (AVX2, AVX-512) off, as on an older CPU;
- ``NUMBA_CPU_NAME=generic``: numba compiles for a generic x86-64 (no AVX, no FMA), slow: each
  engine compiles again, so one case runs there (eha-position: plant, estimator, noise);
- ``GLIBC_TUNABLES`` without AVX2 and FMA: glibc's other libm variants (``exp``, ``sin``, ``pow`` of a
  CPU without FMA).  The design (Kalman gain, prefilter) uses no libm and is the same; the loop
  itself calls libm, and its records differ there (docs/engine.md, "Reproducibility").

Each record's hash must be the host's.  A witness computation that does depend on the setting (a
BLAS dot product, numpy's tanh, libm's exp) shows that the setting took effect.
"""

import where  # tests/where.py: the tests folder and the repository
import json
import os
import platform
import subprocess
import sys

import pytest

HERE = where.TESTS
PROBE = os.path.join(HERE, "cpu_probe.py")
KNOBS = ("OPENBLAS_CORETYPE", "NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES", "NPY_DISABLE_CPU_FEATURES", "GLIBC_TUNABLES")

pytestmark = pytest.mark.skipif(platform.machine() != "x86_64", reason="the CPU settings are x86-64's")


def _flags() -> set:
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as fh:
            line = next(ln for ln in fh if ln.startswith("flags"))
    except (OSError, StopIteration):
        return set()
    return set(line.split(":", 1)[1].split())


def _numpy_simd_off() -> str:
    """Every SIMD feature numpy dispatches to on this CPU (beyond its baseline), for NPY_DISABLE_CPU_FEATURES."""
    try:
        from numpy._core import _multiarray_umath as mu
    except ImportError:  # numpy < 2
        from numpy.core import _multiarray_umath as mu

    return " ".join(f for f in mu.__cpu_dispatch__ if mu.__cpu_features__.get(f))


def _probe(mode: str, *cases: str, **env) -> dict:
    full = {k: v for k, v in os.environ.items() if k not in KNOBS}
    full.update(env)
    import dobtsmc

    src = os.path.dirname(os.path.dirname(os.path.abspath(dobtsmc.__file__)))  # the package this test imports
    full["PYTHONPATH"] = os.pathsep.join(p for p in (src, full.get("PYTHONPATH", "")) if p)
    out = subprocess.run(
        [sys.executable, PROBE, mode, *cases], capture_output=True, text=True, env=full, timeout=1800, check=False
    )
    assert out.returncode == 0, out.stderr[-3000:]
    return json.loads(out.stdout.strip().splitlines()[-1])


def _coretypes() -> list:
    flags = _flags()
    kinds = ["Prescott"]  # SSE3: every x86-64 CPU runs it
    if {"avx2", "fma"} <= flags:
        kinds.append("Haswell")
    if {"avx512f", "avx512bw", "avx512vl", "avx512dq"} <= flags:
        kinds.append("SkylakeX")
    return kinds


def test_records_do_not_depend_on_the_blas_or_numpys_simd_kernels():
    host = _probe("records")
    runs = {f"OPENBLAS_CORETYPE={k}": _probe("records", OPENBLAS_CORETYPE=k) for k in _coretypes()}
    off = _numpy_simd_off()
    if off:
        runs["numpy SIMD off"] = _probe("records", NPY_DISABLE_CPU_FEATURES=off)
    for name, got in runs.items():
        assert got["records"] == host["records"], name
    # the settings took effect: Prescott's dot product (no FMA, another order) and numpy's tanh without SIMD
    assert runs["OPENBLAS_CORETYPE=Prescott"]["witness"]["blas"] != host["witness"]["blas"]
    if off and {"avx2", "fma"} <= _flags():
        assert runs["numpy SIMD off"]["witness"]["numpy_simd"] != host["witness"]["numpy_simd"]


def test_design_does_not_depend_on_numbas_target_or_libm():
    host = _probe("designs")
    generic = _probe("designs", NUMBA_CPU_NAME="generic")
    assert generic["designs"] == host["designs"]
    if {"avx2", "fma"} <= _flags():
        no_fma = _probe("designs", GLIBC_TUNABLES="glibc.cpu.hwcaps=-AVX2,-FMA")
        assert no_fma["designs"] == host["designs"]
        assert no_fma["witness"]["libm"] != host["witness"]["libm"]  # glibc chose its libm without FMA


# numba's generic target compiles every engine and kernel again (about a minute of CPU for the first case on
# a loaded machine): the case that exercises most of the loop, eha-position (a physical plant, the Kalman
# estimator in the kernel, Remark 3's sign, noise)
GENERIC_CASES = ("eha-position",)


@pytest.mark.slow
def test_records_do_not_depend_on_numbas_target_cpu():
    host = _probe("records", *GENERIC_CASES)["records"]
    assert sorted(host) == sorted(GENERIC_CASES)
    assert _probe("records", *GENERIC_CASES, NUMBA_CPU_NAME="generic")["records"] == host
