"""Integer powers are products in numba, in C and in Python alike (dobtsmc.expr.power).

First the rule is measured on numba itself (what ``x ** n`` compiles to, on 20 000 arguments): an
integer exponent is binary exponentiation, ``** 2.0``, ``** -1.0`` and ``** 0.5`` are LLVM's rewrites,
any other power is glibc's ``pow``, which differs from the product in a quarter of the arguments of
``x ** 3`` (so the check can fail).  Then a user plant with such powers in ``f`` exports C that replays
the simulator to the bit (``max_abs_diff`` 0; with ``pow(x, 3)`` in C it was 6.7e-16).
"""

import math
import os
import sys

import where  # tests/where.py: the tests folder and the repository

import numpy as np
import pytest
from numba import njit

from dobtsmc import load_scenario
from dobtsmc.expr.power import MAX_INT_POWER, ipow, plant_form

sys.path.insert(0, os.path.join(where.TESTS, "export"))
from test_export import CC, build_and_replay  # noqa: E402


X = np.concatenate([np.random.default_rng(0).uniform(-3.0, 3.0, 19_000), 1.0 + np.linspace(-1e-4, 1e-4, 1000)])


def _same(a, b):
    return np.all((a == b) | (np.isnan(a) & np.isnan(b)))


def _sqrt_form(x):
    return math.inf if x == -math.inf else (abs(math.sqrt(x)) if x >= 0 else math.nan)


def _pow(x, y):
    try:
        return math.pow(x, y)
    except ValueError:  # a negative number to a fractional power
        return math.nan
    except OverflowError:
        odd = float(y).is_integer() and int(y) % 2 == 1
        return -math.inf if x < 0 and odd else math.inf


@pytest.mark.parametrize(
    "exponent", ["3", "-3", "7", "2", "65536", "70000", "-70000", "2.0", "-1.0", "0.5", "3.0", "-2.0", "1.5"]
)
def test_what_numba_computes_for_a_constant_exponent(exponent):
    f = njit(eval(f"lambda x: x ** {exponent}"))
    value = eval(exponent)
    form = plant_form(value, isinstance(value, int))
    got = np.array([f(x) for x in X if x != 0.0])
    xs = [x for x in X if x != 0.0]
    with np.errstate(all="ignore"):
        if form[0] == "ipow" and abs(form[1]) <= MAX_INT_POWER:
            want = np.array([_ipow_inf(x, form[1]) for x in xs])
        elif form[0] == "sqrt":
            want = np.array([_sqrt_form(x) for x in xs])
        else:
            want = np.array([_pow(x, float(value)) for x in xs])
    assert _same(got, want), exponent


def _ipow_inf(x, n):
    try:
        return ipow(x, n)
    except OverflowError:
        return math.copysign(math.inf, x) if n % 2 else math.inf


def test_the_product_is_not_glibcs_pow():
    """The reason for the rule: x**3 as a product and as pow() differ in about a quarter of x."""
    differ = np.mean([ipow(x, 3) != math.pow(x, 3.0) for x in X])
    assert 0.1 < differ < 0.5


def test_math_pow_follows_the_same_rule():
    f3, f2, f5 = njit(lambda x: math.pow(x, 3)), njit(lambda x: math.pow(x, 2.0)), njit(lambda x: math.pow(x, 0.5))
    assert _same(np.array([f3(x) for x in X]), np.array([ipow(x, 3) for x in X]))
    assert _same(np.array([f2(x) for x in X]), X * X)
    assert _same(np.array([f5(x) for x in X]), np.array([_sqrt_form(x) for x in X]))


POWERS_PLANT = '''"""A canonical plant with every kind of power numba treats its own way."""
import math


def f(x, t, a=2.0):
    y = -a * x[0] - x[1] + 0.2 * x[0] ** 3 - 0.05 * (1.0 + x[1] * x[1]) ** -2
    y += 1e-3 * (1.0 + 1e-6 * x[0]) ** 70000 + 0.1 * (1.0 + x[1] ** 2) ** 0.5
    y += 0.01 * abs(x[0]) ** 1.5 - 0.01 * x[1] ** 2.0 + 0.01 * math.pow(x[0], 3) + 0.01 * (2.0 + x[0]) ** -1.0
    for k in range(1, 3):
        y += 0.001 * x[1] ** k
    return y + 0.001 * math.pow(1.0 + x[1] * x[1], 0.5) + 0.001 * (1.5 + x[0] * x[0]) ** 3.0


def g(x, t):
    return 1.0 + 0.1 * x[0] ** 2
'''


@pytest.mark.skipif(CC is None, reason="no C compiler")
@pytest.mark.parametrize("controller", ["tsmc", "dobtsmc"])
def test_a_user_plant_with_powers_replays_its_c_bit_for_bit(tmp_path, controller):
    from dobtsmc.export import export_controller

    (tmp_path / "powers.py").write_text(POWERS_PLANT)
    sc = load_scenario(
        {"plant": {"model": "user", "file": str(tmp_path / "powers.py"), "n": 2, "x0": [1.0, -1.0]}},
        ["sim.t_end=1"],
    )
    export_controller(sc, controller, str(tmp_path / "c"), prefix="pw")
    c_text = (tmp_path / "c" / "pw.c").read_text()
    assert "pw_k_ipow" in c_text and "pw_k_sqrtpow" in c_text and "pow(" in c_text  # all three forms in use
    vec, u_c, summary, _ = build_and_replay(str(tmp_path / "c"), prefix="pw")
    assert summary["max_abs_diff"] == 0.0 and summary["samples"] == vec.shape[0]
    assert np.array_equal(u_c, vec[:, -1])
