"""The public API: every name of ``dobtsmc.__all__`` imports, says what it is, and docs/api.md lists
exactly those names; the package top stays lazy (no numpy until a name is used); the doc's example runs."""

import inspect
import os
import re
import subprocess
import sys

import dobtsmc

ROOT = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))
API = os.path.join(ROOT, "docs", "api.md")


def _doc():
    with open(API, encoding="utf-8") as fh:
        return fh.read()


def test_every_public_name_imports_and_has_a_docstring():
    assert len(dobtsmc.__all__) == len(set(dobtsmc.__all__))
    for name in dobtsmc.__all__:
        obj = getattr(dobtsmc, name)
        if name == "__version__":
            assert re.fullmatch(r"\d+\.\d+\.\d+\S*", obj), obj
            continue
        assert inspect.isclass(obj) or inspect.isfunction(obj), name
        assert obj.__name__ == name and (inspect.getdoc(obj) or "").strip(), name
        assert obj.__doc__ is not None and obj.__doc__ != type(obj).__doc__, name  # its own, not inherited


def test_the_api_doc_lists_exactly_the_public_names():
    text = _doc()
    table = text[text.index("<!-- api: begin -->") : text.index("<!-- api: end -->")]
    listed = re.findall(r"^\| `([^`]+)` \|", table, re.M)
    assert sorted(listed) == sorted(dobtsmc.__all__)
    assert len(listed) == len(set(listed))


def test_the_package_top_and_the_cli_load_no_numpy():
    code = (
        "import sys, dobtsmc, dobtsmc.cli\n"
        "dobtsmc.ConfigError, dobtsmc.__version__\n"
        "heavy = [m for m in sys.modules if m.split('.')[0] in ('numpy', 'numba', 'scipy', 'pyarrow')]\n"
        "print(heavy)\n"
    )
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert proc.stdout.strip() == "[]", proc.stdout
    assert "check_design" in dir(dobtsmc)


def test_the_api_doc_example_runs(tmp_path):
    (block,) = re.findall(r"```python\n(.*?)```", _doc(), re.S)
    env = dict(os.environ, PYTHONPATH=os.pathsep.join(sys.path))
    proc = subprocess.run([sys.executable, "-c", block], capture_output=True, text=True, cwd=tmp_path, env=env)
    assert proc.returncode == 0, proc.stderr[-2000:]
    lines = proc.stdout.splitlines()
    assert lines[0].startswith("|x1| at t = 1 s:") and lines[1] == "design check: pass"
    assert lines[2] == "u(0) = -1.718282"  # the DiscreteController docstring's example: the two docs agree
    assert "dobtsmc.c" in lines[3] and (tmp_path / "ctl" / "dobtsmc.c").is_file()
