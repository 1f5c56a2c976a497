"""The plant module generated from a derived chain form: numba and C (through export/cgen.py) alike.

References: the hand-written EHA of plants/eha.py (its rhs, map and limits), numba's own integer power,
and gcc's strict compile of cgen's translation, bit for bit against numba on random states.
"""

import ast
import ctypes
import os
import shutil
import subprocess
import sys

import numpy as np
import pytest
import sympy
from physical_common import EHA, MAGLEV, eha_states, load_module

from dobtsmc.plants import eha
from dobtsmc.plants.physical.emit import Printer


def test_eha_emitted_rhs_map_and_limits_agree_with_eha_py(compiled):
    _, _, mod = compiled["eha"]
    rng = np.random.default_rng(7)
    a, b, da, db = np.zeros(4), np.zeros(4), np.zeros(3), np.zeros(3)
    states = eha_states(rng, 300)
    states[:40, 0] = 0.15 * rng.choice([-1.0, 1.0], 40)  # on an end stop, pushed either way
    for xp in states:
        p = eha.perturbed("random", rng=rng)
        u, t = rng.uniform(-10, 10), rng.uniform(0, 30)
        w_e = rng.uniform(-2e3, 2e3, 3)
        w_p = np.array([eha.friction(xp[1], p), w_e[0], p[eha.I_CLI] * (xp[2] - xp[3]), w_e[1], w_e[2]])
        mod.rhs(t, xp, u, p, w_p, a)
        eha.rhs(t, xp, u, p, w_e, b)
        scale = np.array([1.0, (abs(xp[2] * p[1]) + abs(xp[3] * p[2]) + 3e3) / p[0], 1.0, 1.0])
        scale[2:] = p[eha.I_BETA] * (abs(p[6] * p[7] * u) + p[1] * abs(xp[1]) + 1e-8) / (p[3] - p[2] * 0.15)
        assert np.all(np.abs(a - b) <= 1e-13 * scale + 1e-12 * np.abs(b)), (xp, a, b)
        assert (a[1] == 0.0) == (b[1] == 0.0)  # the end stop's gate: the same decision
        dxp = rng.standard_normal(4) * [0.1, 1.0, 1e6, 1e6]
        mod.canonical_dot(xp, dxp, p, da)
        eha.canonical_dot(xp, dxp, p, db)
        np.testing.assert_allclose(da, db, rtol=1e-13, atol=1e-13 * np.max(np.abs(db)))
    for _ in range(200):  # limits: clamping is exact
        xp = rng.uniform(-1, 1, 4) * [0.3, 2.0, 3e7, 3e7]
        ya, yb = xp.copy(), xp.copy()
        mod.project(ya, eha.NOMINAL)
        eha.project(yb, eha.NOMINAL)
        assert np.array_equal(ya, yb)


# ------------------------------------------------------------------ integer powers: numba's order


def test_integer_powers_are_numbas_products(tmp_path):
    x = sympy.Symbol("x", real=True)
    pr = Printer({x: "x"})
    ns = [-5, -3, -2, -1, 1, 2, 3, 4, 5, 6, 7, 8, 11]
    assert pr.doprint(x**3) == "(x * (x * x))" and pr.doprint(x**-2) == "(1.0 / (x * x))"
    assert pr.doprint(sympy.sqrt(x)) == "math.sqrt(x)" and "pow" not in pr.doprint(x**4)
    src = "import math\nfrom numba import njit\n\n"
    for n in ns:
        tag = f"m{-n}" if n < 0 else str(n)
        src += f"@njit\ndef ours_{tag}(x):\n    return {pr.doprint(x**n)}\n\n@njit\ndef numba_{tag}(x):\n    return x ** {n}\n\n"
    mod = load_module(src, str(tmp_path), "powers")
    v = np.random.default_rng(8).uniform(-3, 3, 3000) * 10.0 ** np.random.default_rng(9).uniform(-5, 5, 3000)
    for n in ns:
        tag = f"m{-n}" if n < 0 else str(n)
        a = np.array([getattr(mod, f"ours_{tag}")(q) for q in v])
        b = np.array([getattr(mod, f"numba_{tag}")(q) for q in v])
        assert np.array_equal(a.view(np.uint64), b.view(np.uint64)), n


def test_a_huge_integer_power_is_math_pow_not_a_hundred_thousand_products():
    # x**100000 as numba's products is a text of 100000 multiplications whose numba typing did not end (the
    # failure-path probe's physical plant "huge power" timed out at 300 s); beyond PRODUCT_POWER_MAX: math.pow
    from dobtsmc.plants.physical.emit import PRODUCT_POWER_MAX

    x = sympy.Symbol("x", real=True)
    pr = Printer({x: "x"})
    for e in (x**100000, x**-100000, x ** sympy.Rational(200001, 2), x ** (PRODUCT_POWER_MAX + 1)):
        text = pr.doprint(e)
        assert text.startswith("math.pow(x, ") and len(text) < 80, text[:200]
    assert "pow" not in pr.doprint(x**PRODUCT_POWER_MAX)  # up to it: the products, bit for bit numba's


# ------------------------------------------------------------------ C through cgen: compiles strictly, same bits

ARRAYS = {"xp", "dxp", "p", "pn", "w", "xc", "out"}


def _translate(src):
    from dobtsmc.export.cgen import Function, Translator

    tree = ast.parse(src)
    consts = {}
    for node in tree.body:
        if isinstance(node, ast.Assign) and isinstance(node.targets[0], ast.Name):
            v = ast.literal_eval(node.value)
            consts[node.targets[0].id] = (
                repr(v) if isinstance(v, float) else str(v),
                "real" if isinstance(v, float) else "int",
            )
    tr, fns, parts = Translator("gen"), [], []
    for node in tree.body:
        if isinstance(node, ast.FunctionDef):
            written = {
                s.value.id for s in ast.walk(node) if isinstance(s, ast.Subscript) and isinstance(s.ctx, ast.Store)
            }
            forced = {a.arg: ("arr" if a.arg in written else "carr") for a in node.args.args if a.arg in ARRAYS}
            fn = Function(file="gen.py", node=node, cname=f"gen_{node.name}", consts=dict(consts), forced=forced)
            parts.append(tr.function(fn))
            fns.append(fn)
    ctype = {"real": "double", "int": "int", "arr": "double *", "carr": "const double *"}
    wrappers = []
    for fn in fns:
        args = ", ".join(f"{ctype[k]} {a}" for a, k in fn.params)
        ret = "double" if fn.returns else "void"
        call = f"gen_{fn.node.name}({', '.join(a for a, _ in fn.params)})"
        wrappers.append(
            f"{ret} ext_{fn.node.name}({args});\n{ret} ext_{fn.node.name}({args}) {{ {'return ' if fn.returns else ''}{call}; }}\n"
        )
    return "#include <math.h>\n\n" + "\n".join(parts) + "\n" + "\n".join(wrappers), fns


def _c_library(src, folder):
    c, fns = _translate(src)
    path = os.path.join(folder, "gen.c")
    with open(path, "w") as fh:
        fh.write(c)
    lib = os.path.join(folder, "gen.so")
    cmd = [
        "gcc",
        "-std=c99",
        "-Wall",
        "-Wextra",
        "-Werror",
        "-pedantic",
        "-O2",
        "-fPIC",
        "-shared",
        "-o",
        lib,
        path,
        "-lm",
    ]
    subprocess.run(cmd, check=True, capture_output=True, text=True)
    so = ctypes.CDLL(lib)
    types = {"real": ctypes.c_double, "int": ctypes.c_int, "arr": ctypes.c_void_p, "carr": ctypes.c_void_p}
    for fn in fns:
        f = getattr(so, f"ext_{fn.node.name}")
        f.argtypes = [types[k] for _, k in fn.params]
        f.restype = ctypes.c_double if fn.returns else None
    return so, {fn.node.name: fn for fn in fns}


@pytest.mark.skipif(shutil.which("gcc") is None, reason="needs gcc")
@pytest.mark.parametrize("name", ["dc", "maglev", "eha", "forms"])
def test_generated_c_compiles_strictly_and_gives_numbas_bits(compiled, tmp_path, name):
    chain, src, mod = compiled[name]
    if name == "forms":  # every form the printer writes is in there
        assert all(s in src for s in ("abs(", "(1.0 if ", "math.atan(", "math.tanh(", "math.sqrt(", "math.expm1("))
        assert all(s in src for s in ("math.log1p(", "math.exp(", "(1.0 / ")) and "**" not in src
    so, fns = _c_library(src, str(tmp_path))
    rng = np.random.default_rng(10)
    n, r, m, npar = len(chain.x), chain.r, len(chain.w), len(chain.p)
    sizes = {
        "out": {
            "rhs": n,
            "canonical": r,
            "canonical_dot": r,
            "canonical_jacobian": r * n,
            "channels": r * m,
            "channels_nom": r * m,
        }
    }
    lo = {"dc": [-1, -50, -5], "maglev": [0.003, -1, 0.1], "eha": [-0.16, -0.5, 1e5, 1e5], "forms": [-1, -1, -1]}[name]
    hi = {"dc": [1, 50, 5], "maglev": [0.03, 1, 2.0], "eha": [0.16, 0.5, 1.4e7, 1.4e7], "forms": [1, 1, 1]}[name]
    for _ in range(200):
        xp = rng.uniform(lo, hi)
        zc = np.zeros(r)
        mod.canonical(xp, chain.nominal, zc)
        vals = {"t": rng.uniform(0, 10), "u": rng.uniform(-5, 5), "xp": xp, "dxp": rng.standard_normal(n) * np.abs(xp),
                "p": chain.nominal * rng.uniform(0.9, 1.1, npar), "pn": chain.nominal, "w": rng.standard_normal(m), "xc": zc}  # fmt: skip
        for fname, fn in fns.items():
            py_args, c_args, outs = [], [], []
            for a, kind in fn.params:
                if a == "out":
                    v = np.zeros(sizes["out"][fname])
                    outs = [v, np.zeros_like(v)]
                    py_args.append(outs[0])
                    c_args.append(outs[1].ctypes.data)
                elif a == "xp" and fname == "project":
                    v = xp * rng.uniform(0.5, 3.0, n)
                    outs = [v.copy(), v.copy()]
                    py_args.append(outs[0])
                    c_args.append(outs[1].ctypes.data)
                else:
                    v = vals[a]
                    py_args.append(v)
                    c_args.append(
                        np.ascontiguousarray(v, dtype=np.float64).ctypes.data if kind in ("arr", "carr") else v
                    )
            got_py = getattr(mod, fname)(*py_args)
            got_c = getattr(so, f"ext_{fname}")(*c_args)
            if fn.returns:
                assert np.float64(got_py).view(np.uint64) == np.float64(got_c).view(np.uint64), fname
            else:
                assert np.array_equal(outs[0].view(np.uint64), outs[1].view(np.uint64)), fname


def test_the_generated_module_does_not_depend_on_the_hash_seed(tmp_path):
    code = (
        "import sys\nfrom dobtsmc.plants.physical import derive, emit_module, choose_branch\n"
        f"c = derive({MAGLEV!r}); sys.stdout.write(emit_module(c, choose_branch(c, [0.01, 0, 0.7], c.nominal)))\n"
        f"sys.stdout.write(emit_module(derive({EHA!r})))\n"
    )
    texts = []
    for seed in ("1", "2"):
        env = {**os.environ, "PYTHONHASHSEED": seed, "DOBTSMC_CACHE_DIR": str(tmp_path / f"cache{seed}")}
        texts.append(
            subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True).stdout
        )
    assert texts[0] == texts[1] and "def f_nom(" in texts[0]


def test_eha_run_with_end_stops_reproduces_eha_py(compiled):
    """30 s open loop (RK4, 1 ms, the paper's state-dependent deltas), pushed onto both end stops for about a third
    of the run: the generated rhs and project give plants/eha.py's trajectory to round-off."""
    from numba import njit

    _, _, mod = compiled["eha"]
    prhs, pproj, erhs, eproj, friction = mod.rhs, mod.project, eha.rhs, eha.project, eha.friction

    @njit
    def deriv(which, t, x, u, p, out):
        d = np.array([-1000.0 * (0.2 + 0.5 * x[0] + x[1] + np.sin(t)), -1000.0 * (0.1 + 3.0 * x[1] + np.sin(t)),
                      500.0 * (0.2 + x[1] + 2.0 * np.sin(t))])  # fmt: skip
        if which == 0:
            erhs(t, x, u, p, d, out)
        else:
            w = np.array([friction(x[1], p), d[0], p[8] * (x[2] - x[3]), d[1], d[2]])
            prhs(t, x, u, p, w, out)

    @njit
    def run(which, n, h, p):
        x = np.array([0.0, 0.0, 3e6, 3e6 * p[1] / p[2]])
        traj = np.zeros((n, 4))
        k1, k2, k3, k4 = np.zeros(4), np.zeros(4), np.zeros(4), np.zeros(4)
        for k in range(n):
            t = k * h
            u = 8.0 * np.sin(0.5 * t) + 0.3 * np.sin(11.0 * t)
            deriv(which, t, x, u, p, k1)
            deriv(which, t + h / 2, x + h / 2 * k1, u, p, k2)
            deriv(which, t + h / 2, x + h / 2 * k2, u, p, k3)
            deriv(which, t + h, x + h * k3, u, p, k4)
            x = x + h / 6 * (k1 + 2 * k2 + 2 * k3 + k4)
            if which == 0:
                eproj(x, p)
            else:
                pproj(x, p)
            traj[k] = x
        return traj

    p = eha.perturbed("listed")
    a, b = run(0, 30000, 1e-3, p), run(1, 30000, 1e-3, p)
    assert np.sum(np.abs(a[:, 0]) >= eha.STROKE) > 5000  # seconds on the stops: the limits are exercised
    assert np.max(np.abs(a[:, 0] - b[:, 0])) <= 1e-12
    assert np.max(np.abs(a[:, 2:] - b[:, 2:])) <= 1e-9 * eha.P_MAX
