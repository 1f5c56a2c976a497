"""The C translator's subset, checked in CI without a C compiler.

Every kernel source the export translates (the kernel, the observers, the plants' nominal models) must stay
in the restricted subset for every structure: translated here for both built-in plants, each feedback and
precision.  ``//`` and ``%`` are refused (C truncates toward zero, Python floors: -7 // 2 is -4 in Python and
-3 in C); ``min``/``max`` keep Python's order and are refused where C would evaluate a call twice.
"""

import pytest

from dobtsmc import load_scenario
from dobtsmc.errors import ConfigError
from dobtsmc.export.cexport import translate


@pytest.mark.parametrize("precision", ["double", "single"])
@pytest.mark.parametrize("sets", [[], ["controller.feedback=output"], ["controller.sign=observer"]])
@pytest.mark.parametrize("name", ["numerical", "eha"])
def test_the_kernel_sources_are_in_the_subset(name, sets, precision):
    sc = load_scenario(name, sets + ["controller.esosmc.feedback=state"])
    for controller in ("tsmc", "esosmc", "dobtsmc"):
        h, c = translate(sc, controller, precision=precision)
        assert "_step(" in c and "_init(" in c


def _user_plant(tmp_path, f_body: str):
    (tmp_path / "p.py").write_text(f"import math\n\n\ndef f(x, t):\n{f_body}\n\n\ndef g(x, t):\n    return 1.0\n")
    (tmp_path / "p.toml").write_text(
        '[plant]\nmodel = "user"\nfile = "p.py"\nn = 2\nx0 = [1.0, -1.0]\n[sim]\nt_end = 0.01\n'
    )
    return load_scenario(str(tmp_path / "p.toml"))


@pytest.mark.parametrize(
    "body, what",
    [
        ("    k = 7\n    return x[0] * (k // 2)", "'//'"),
        ("    k = -7\n    return x[0] * (k % 2)", "'%'"),
        ("    return x[0] % 2.0", "'%'"),
        ("    k = 7\n    k //= 2\n    return x[0] * k", "FloorDiv="),
    ],
)
def test_floor_division_and_modulo_are_refused(tmp_path, body, what):
    with pytest.raises(ConfigError, match=r"p\.py:\d+") as err:
        translate(_user_plant(tmp_path, body), "dobtsmc")
    assert what in str(err.value)


def test_min_and_max_follow_python(tmp_path):
    _, c = translate(_user_plant(tmp_path, "    return min(x[0], x[1]) + max(x[0], 0.5)"), "dobtsmc")
    # min(a, b) is a unless b < a (so min(nan, 1) is nan, min(1, nan) is 1, as in Python)
    assert "((x[1]) < (x[0]) ? (x[1]) : (x[0]))" in c and "((0.5) > (x[0]) ? (0.5) : (x[0]))" in c


def test_min_of_a_translated_call_is_refused(tmp_path):
    body = "    return min(h(x), 1.0)\n\n\ndef h(x):\n    return x[0]"
    with pytest.raises(ConfigError, match="assign the call to a local first"):
        translate(_user_plant(tmp_path, body), "dobtsmc")


def test_fold_reference_drops_the_zero_reference_exactly():
    """Regulation (no reference): the reads of w[W_REF + k] are 0.0 and `a - 0.0`, `a + 0.0` are `a`; writes stay."""
    import ast

    from dobtsmc.export.cgen import fold_reference

    src = """
def f(w, x):
    a = x[0] - w[W_REF]
    b = -w[W_F] - a + w[W_REF + N_X]
    c = x[1] * w[W_REF + 1]
    w[W_REF + 2] = a
    return a + b + c
"""
    want = """
def f(w, x):
    a = x[0]
    b = -w[W_F] - a
    c = x[1] * 0.0
    w[W_REF + 2] = a
    return a + b + c
"""
    node = ast.parse(src).body[0]
    assert ast.unparse(fold_reference(node)) == ast.unparse(ast.parse(want).body[0])
    assert ast.unparse(node) == ast.unparse(ast.parse(src).body[0])  # the source is not touched
    import math

    for x in (-0.0, 0.0, 1.5, -2.25, math.inf, -math.inf, 5e-324):  # `a - 0.0` is `a` bit for bit
        assert math.copysign(1.0, x - 0.0) == math.copysign(1.0, x) and (x - 0.0) == x
