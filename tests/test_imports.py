"""The house: every module imports on its own, no two modules import each other, no module imports
another's private names, and no function is longer than the guide's 60 lines.

Each module is imported first in a fresh interpreter state (every ``dobtsmc`` module
dropped from ``sys.modules`` before it), so an import order that a cycle would break is
tried for every module; the static graph (benchmarks/code_shape.py) must have no cycle.
"""

import importlib.util
import os
import subprocess
import sys

HERE = os.path.dirname(os.path.abspath(__file__))
ROOT = os.path.dirname(HERE)
SRC = os.path.join(ROOT, "src")

# Cycles through imports inside functions that are tolerated for now: none (the report, tune and
# codegen -> scenario cycles are gone).  Any cycle fails.
KNOWN_LAZY_CYCLES = []


def _shape():
    spec = importlib.util.spec_from_file_location("code_shape", os.path.join(ROOT, "benchmarks", "code_shape.py"))
    mod = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(mod)
    return mod


def _graphs():
    shape = _shape()
    mods = shape.modules(SRC)
    top, lazy = {}, {}
    for m, p in mods.items():
        top[m], lazy[m] = shape.imports(m, p, mods)
    return shape, mods, top, lazy


def test_no_module_level_import_cycle():
    shape, _, top, _ = _graphs()
    assert shape.cycles(top) == []


def test_no_new_cycle_through_lazy_imports():
    shape, _, top, lazy = _graphs()
    found = shape.cycles({m: top[m] | lazy[m] for m in top})
    assert [c for c in found if c not in KNOWN_LAZY_CYCLES] == []


def test_the_cycle_check_finds_a_cycle():
    shape = _shape()
    assert shape.cycles({"a": {"b"}, "b": {"c"}, "c": {"a"}, "d": {"a"}}) == [["a", "b", "c"]]
    assert shape.cycles({"a": {"b"}, "b": set()}) == []


def test_every_module_imports_first_on_its_own():
    _, mods, _, _ = _graphs()
    names = sorted(mods)
    code = (
        "import importlib, sys, traceback\n"
        "bad = []\n"
        "for name in sys.argv[1:]:\n"
        "    for m in [m for m in sys.modules if m == 'dobtsmc' or m.startswith('dobtsmc.')]:\n"
        "        del sys.modules[m]\n"
        "    try:\n"
        "        importlib.import_module(name)\n"
        "    except Exception as exc:\n"
        "        bad.append(f'{name}: {type(exc).__name__}: {exc}')\n"
        "print('\\n'.join(bad))\n"
        "sys.exit(1 if bad else 0)\n"
    )
    env = dict(os.environ, PYTHONPATH=SRC + os.pathsep + os.environ.get("PYTHONPATH", ""))
    proc = subprocess.run([sys.executable, "-c", code, *names], capture_output=True, text=True, env=env, timeout=600)
    assert proc.returncode == 0, proc.stdout + proc.stderr


def _private_imports(src: str) -> list:
    """``(module, name)`` for every ``from <dobtsmc module> import _name`` in the package source.

    Modules whose own name starts with ``_`` (``_io``, ``_math``) are the package's shared
    helpers: their names are public to the package.
    """
    import ast

    found = []
    for root, _, files in os.walk(os.path.join(src, "dobtsmc")):
        for f in files:
            if not f.endswith(".py"):
                continue
            path = os.path.join(root, f)
            with open(path, encoding="utf-8") as fh:
                tree = ast.parse(fh.read())
            for node in ast.walk(tree):
                dobtsmc = isinstance(node, ast.ImportFrom) and (
                    node.level > 0 or (node.module or "").startswith("dobtsmc")
                )
                if dobtsmc:
                    found += [
                        (os.path.relpath(path, src), a.name)
                        for a in node.names
                        if a.name.startswith("_") and not a.name.startswith("__")
                    ]
    return found


def test_no_module_imports_another_modules_private_names():
    assert _private_imports(SRC) == []


def test_the_private_name_check_finds_one(tmp_path):
    pkg = tmp_path / "dobtsmc"
    pkg.mkdir()
    (pkg / "a.py").write_text("from .b import _hidden\n")
    assert _private_imports(str(tmp_path)) == [(os.path.join("dobtsmc", "a.py"), "_hidden")]


MAX_FUNCTION_LINES = 60  # the developers' guide: "functions to about 60 lines" (docstring included)


def test_no_function_in_the_package_is_longer_than_60_lines():
    shape, mods, _, _ = _graphs()
    long = [(n, f"{m}:{name}") for m, p in mods.items() for n, name in shape.functions(p) if n > MAX_FUNCTION_LINES]
    assert long == [], f"functions over {MAX_FUNCTION_LINES} lines: {sorted(long, reverse=True)}"
