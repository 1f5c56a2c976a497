"""An expression reference and its derivatives in C (dobtsmc.expr.c) compute the step API's bits.

The reference values are the step API's own interpreter (``expr.value_at``, Python floats and
the same glibc calls), plus closed forms that do not come from the package at all
(``0.5 sin t`` has ``r' = 0.5 cos t``, ``r'' = -0.5 sin t``).  The C function is compiled with the
export's strict flags and run over 2001 times; each value is compared to the last bit.  The
numbers are read through ``volatile``: without it GCC computes constant calls with its own
arithmetic, and the bits part (checked here too, so the reason for the ``volatile`` stays
measured).  An integer power is numba's product in C as in Python (``expr.power``).
"""

import math
import shutil
import subprocess

import numpy as np
import pytest

from dobtsmc import load_scenario
from dobtsmc.errors import ConfigError
from dobtsmc.expr import derivatives, value_at
from dobtsmc.expr.c import reference_function, translate_texts

import test_expr_diff  # noqa: E402 (a sibling: this folder is on sys.path)


CC = shutil.which("gcc")
STRICT = ["-std=c99", "-O2", "-Wall", "-Wextra", "-Werror", "-pedantic"]
SMOOTH = [*test_expr_diff.SMOOTH, "-(+t) + e**2 + sin(1.0)"]  # the derivative tests' expressions, and one more
TIMES = np.linspace(0.0, 9.5, 2001)

_MAIN = r"""
#include <stdio.h>
int main(void) {
    P_real_t t, w[NR];
    int j;
    while (scanf("%lf", &t) == 1) {
        P_reference(t, w);
        for (j = 0; j < NR; ++j) printf("%a ", (double)w[j]);
        printf("\n");
    }
    return 0;
}
"""


def run_c(texts, tmp_path, volatile=True):
    """``texts`` at every time of :data:`TIMES`, computed by the generated C (one row per time)."""
    fn = reference_function(texts, "P_reference", "P")
    if not volatile:
        fn = fn.replace("static const volatile", "static const")
    src = f"#include <math.h>\ntypedef double P_real_t;\n#define P_W_REF 0\n#define NR {len(texts)}\n{fn}{_MAIN}"
    (tmp_path / "ref.c").write_text(src)
    exe = str(tmp_path / "ref")
    subprocess.run([CC, *STRICT, "-o", exe, str(tmp_path / "ref.c"), "-lm"], check=True, capture_output=True)
    out = subprocess.run([exe], input="\n".join(repr(float(t)) for t in TIMES), capture_output=True, text=True)
    return [[float.fromhex(v) for v in line.split()] for line in out.stdout.splitlines()]


@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("text", SMOOTH)
def test_c_reference_is_the_step_apis_reference_bit_for_bit(text, tmp_path):
    texts = derivatives("reference.r", text, 3)
    rows = run_c(texts, tmp_path)
    assert len(rows) == TIMES.size
    bad = [(t, k) for t, row in zip(TIMES.tolist(), rows) for k in range(4) if row[k] != value_at(texts[k], t)]
    assert bad == [], (text, len(bad), bad[:3])


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_c_reference_has_the_closed_form_derivatives(tmp_path):
    rows = run_c(derivatives("reference.r", "0.5*sin(t)", 2), tmp_path)
    for t, (r, r1, r2) in zip(TIMES.tolist(), rows):
        assert (r, r1, r2) == (0.5 * math.sin(t), 0.5 * math.cos(t), 0.5 * -math.sin(t))


@pytest.mark.skipif(CC is None, reason="no C compiler")
def test_without_volatile_the_compiler_folds_and_the_bits_part(tmp_path):
    """The reason for the volatile table: GCC computes a call of known arguments with its own correctly
    rounded arithmetic, glibc's is not always correctly rounded (3.39**2.5 and sin(2.569) are an ulp off
    the correctly rounded value: found against mpmath at 200 bits), so such a reference parts from the
    step API."""
    texts = ["t + 3.39**2.5", "sin(2.569)*t"]
    rows = run_c(texts, tmp_path, volatile=False)
    for k in range(2):
        assert all(row[k] != value_at(texts[k], t) for t, row in zip(TIMES[1:5].tolist(), rows[1:5])), texts[k]
    rows = run_c(texts, tmp_path)
    assert all(row[k] == value_at(texts[k], t) for t, row in zip(TIMES.tolist(), rows) for k in range(2))


NOT_SMOOTH = ["abs(t - 3)", "sign(t - 3) + floor(t) - ceil(t/2)", "min(t, 3, t*t/4) - max(1, t % 2.5)", "(-t) % 1.5"]


@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("text", NOT_SMOOTH + ["t**3 - (1 + t)**-2 + (1 + t)**7 + t**70000 + t**2.0", "(t - 4)**0.5"])
def test_every_function_and_operator_in_c_is_the_python_value_bit_for_bit(text, tmp_path):
    """What a reference cannot use (no derivative) still has a C form from the table: min/max/% with
    Python's rules, integer powers as numba's products (72 % of t**3 are not glibc's pow)."""
    rows = run_c([text], tmp_path)
    bad = [t for t, row in zip(TIMES.tolist(), rows) if not _same(row[0], value_at(text, t))]
    assert bad == [], (text, len(bad), bad[:3])


def _same(a, b):
    return a == b or (b is None and math.isnan(a)) or (math.isnan(a) and b is not None and math.isnan(b))


@pytest.mark.parametrize(
    "text,what",
    [
        ("x1 + t", "name 'x1' is not allowed"),
        ("q", "name 'q' is not allowed"),
        ("sin(t, 2)", "calls sin() with 2 arguments"),
        ("[t]", "'List'"),
        ("t if t else 1", "'IfExp'"),
        ("'t'", "constant 't'"),
        ("1/", "not a valid expression"),
        ("1" + "0" * 400 + "*t", "too large"),
    ],
)
def test_what_cannot_be_translated_is_one_line_naming_the_key(text, what):
    with pytest.raises(ConfigError) as err:
        translate_texts([text], "c")
    assert err.value.key == "reference.r" and what in str(err.value) and "\n" not in str(err.value)


def test_numbers_are_a_table_and_single_precision_uses_float_functions():
    exprs, numbers, helpers = translate_texts(["0.5*sin(pi*t) + 2**t + t**3"], "P_refc", single=True)
    assert exprs == ["(((P_refc[0] * sinf((P_refc[1] * t))) + powf(P_refc[2], t)) + P_refc_ipow(t, 3))"]
    assert numbers == [0.5, math.pi, 2.0] and "static float P_refc_ipow(const float a, const int n)" in helpers
    src = reference_function(["0.5*sin(t)"], "P_reference", "P", real="float")
    assert "static const volatile P_real_t P_refc[1] = {0.5f};" in src


def test_a_comment_close_in_the_text_cannot_end_the_c_comment():
    from dobtsmc.expr.c import _comment

    assert "*/" not in _comment("a*/b")  # ('*/' is no valid expression text; defused all the same)
    assert _comment("t" * 400).endswith("...") and len(_comment("t" * 400)) == 160


def test_every_scenario_reference_translates():
    """What the scenario loader accepts (expr.derivatives) is always in the translatable subset."""
    for name in ("numerical-tracking", "eha-tracking"):
        sc = load_scenario(name)
        exprs, _, _ = translate_texts(sc.reference, "c")
        assert len(exprs) == sc.plant.n + 1


def test_the_module_example_runs():
    import doctest

    from dobtsmc.expr import c

    res = doctest.testmod(c)
    assert res.attempted > 0 and res.failed == 0
