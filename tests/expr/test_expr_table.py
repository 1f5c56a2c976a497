"""One function table: every form of every function follows from its row (dobtsmc.expr.table).

* each row's numba form computes its Python form's bits; its derivative rule is SymPy's ``diff``
  (an independent derivation) at sample points;
* the interpreter's dispatch block is what the table generates, and a plant file's ``math`` calls
  are the table's;
* a function added to the table in one place (``erf``, here) works in ``disturbance.*``,
  ``reference.r`` (its derivative by its rule, checked against the closed form), the compiled run
  (interpreted and compiled text agree to the bit) and the C export (replayed bit for bit); one
  without a derivative rule is refused in ``reference.r`` with one line.
"""

import math
import os
import sys

import where  # tests/where.py: the tests folder and the repository

import numpy as np
import pytest
from numba import njit

from dobtsmc import load_scenario, simulate
from dobtsmc.controllers.kernel import package_source, replace_block
from dobtsmc.errors import ConfigError
from dobtsmc.expr import derivatives, parse, table, time_names, value_at, vm
from dobtsmc.expr.sympy_form import to_sympy
from dobtsmc.expr.table import Function, chain
from dobtsmc.expr.tree import call, mul, neg, num, power

sys.path.insert(0, os.path.join(where.TESTS, "export"))
from test_export import CC, build_and_replay  # noqa: E402


ARGS = {
    1: [(v,) for v in np.linspace(-0.95, 0.95, 41).tolist()],
    2: [(a, b) for a in (-1.5, 0.3, 2.0) for b in (-0.7, 0.4, 3.0)],
    3: [(a, lo, hi) for a in (-1.5, 0.3, 2.0, math.nan) for lo in (-0.7, 0.4) for hi in (0.2, 3.0, math.nan)],
}


@pytest.mark.parametrize("name", sorted(table.FUNCTIONS))
def test_each_rows_numba_form_is_its_python_form_bit_for_bit(name):
    fn = table.FUNCTIONS[name]
    k = fn.arity[0]
    space = {"math": math, "np": np}
    if fn.numba_import:
        exec(f"from {fn.numba_import} import {fn.numba}", space)  # the row's own import line (test code)
    params = ", ".join("abc"[:k])
    compiled = njit(eval(f"lambda {params}: {fn.numba}({params})", space))
    for args in ARGS[k]:
        got = compiled(*args)
        try:
            want = fn.py(*args)
        except ValueError:  # outside the domain (log(0), sqrt(-1)): Python raises, the compiled code NaN or inf
            assert not math.isfinite(got), (name, args)
            continue
        assert got == want or (math.isnan(want) and math.isnan(got)), (name, args)


@pytest.mark.parametrize("name", table.smooth())
def test_each_derivative_rule_is_sympys(name):
    import sympy

    fn = table.FUNCTIONS[name]
    inner = ["0.3*sin(t) + 0.2", "0.5*cos(t) + 1.5"][: fn.arity[0]]
    text = f"{name}({', '.join(inner)})"
    d1 = derivatives("reference.r", text, 1)[1]
    t = sympy.Symbol("t", real=True)
    exact = sympy.diff(to_sympy(parse("r", text, time_names()), {"t": t}), t)
    for tv in (0.1, 0.7, 2.3):
        want = float(exact.subs(t, tv).evalf(30))
        assert value_at(d1, tv) == pytest.approx(want, rel=1e-13, abs=1e-15), (text, d1)


def test_the_interpreters_dispatch_is_generated_from_the_table():
    src = package_source("expr/vm.py")
    assert replace_block(src, "functions", vm.dispatch_source()) == src


def test_a_plant_files_math_calls_are_the_tables():
    from dobtsmc.export.cgen import Translator  # noqa: F401  (imports the mapping it uses)

    names = set(table.by_math_name())
    assert {"sin", "exp", "log", "sqrt", "atan2", "fabs", "floor", "ceil", "log10", "expm1", "log1p", "hypot"} <= names


def _erf():
    two_over_sqrt_pi = 2.0 / math.sqrt(math.pi)
    return Function(
        "erf",
        (1, 1),
        math.erf,
        "math.erf",
        "erf{f}",
        "erf",
        chain(lambda u: mul(num(two_over_sqrt_pi), call("exp", neg(power(u, 2.0))))),
        "erf",
    )


def test_a_function_added_in_one_place_works_everywhere(monkeypatch, tmp_path):
    monkeypatch.setitem(table.FUNCTIONS, "erf", _erf())
    # disturbance.*: the interpreter (a machine generated for this table) and the compiled text agree
    sets = ['disturbance.d1="0.3*erf(2*(t - 0.5)) + 0.1*erf(x1)"', "disturbance.d1_on=0", "sim.t_end=1"]
    sc = load_scenario("numerical", sets)
    runs = {}
    for mode in ("interpreted", "compiled"):
        monkeypatch.setenv("DOBTSMC_EXPRESSIONS", mode)
        runs[mode] = simulate(sc, "dobtsmc")
    monkeypatch.delenv("DOBTSMC_EXPRESSIONS")
    res = runs["compiled"]
    assert np.array_equal(runs["interpreted"].data, res.data)
    want = [0.3 * math.erf(2 * (t - 0.5)) + 0.1 * math.erf(x1) for t, x1 in zip(res.t, res["x1"])]
    assert np.allclose(res["d1"], want, rtol=0, atol=1e-14)
    # reference.r: differentiated by the row's rule (r' = 0.5 * 2/sqrt(pi) exp(-(t-1)^2), a closed form)
    texts = derivatives("reference.r", "0.5*erf(t - 1)", 2)
    for tv in (0.0, 0.8, 1.9):
        assert value_at(texts[1], tv) == pytest.approx(0.5 * 2 / math.sqrt(math.pi) * math.exp(-((tv - 1) ** 2)))
    # the compiled run with that reference, and its C export replayed bit for bit
    sc = load_scenario("numerical", ['reference.r="0.5*erf(t - 1)"', "sim.t_end=1"])
    assert np.all(np.isfinite(simulate(sc, "dobtsmc").data))
    if CC is not None:
        from dobtsmc.export import export_controller

        export_controller(sc, "dobtsmc", str(tmp_path / "c"), prefix="erfref")
        assert "erf(" in (tmp_path / "c" / "erfref.c").read_text()
        _, _, summary, _ = build_and_replay(str(tmp_path / "c"), prefix="erfref")
        assert summary["max_abs_diff"] == 0.0


def test_a_function_without_a_derivative_is_refused_in_a_reference_with_one_line(monkeypatch):
    monkeypatch.setitem(table.FUNCTIONS, "magnitude", Function("magnitude", (1, 1), abs, "abs", "fabs{f}", "Abs"))
    assert load_scenario("numerical", ['disturbance.d1="magnitude(t)"']).expressions["d1"] == "magnitude(t)"
    for text in ("magnitude(t - 1)", "min(t/0.005, 1)"):
        with pytest.raises(ConfigError) as err:
            load_scenario("numerical", [f'reference.r="{text}"'])
        msg = str(err.value)
        assert msg.startswith("reference.r = ") and "has no derivative everywhere" in msg and "\n" not in msg
        assert "reference.steps" in msg and "magnitude" not in msg.split("allowed here:")[1]


def test_a_sympy_formula_becomes_an_expression_of_the_language():
    """The way a chain form derived with SymPy gets every form of the language: its tree, with the
    names of the caller's name space; the values agree with SymPy's own evaluation."""
    import sympy

    from dobtsmc.expr import text
    from dobtsmc.expr.names import canonical_names
    from dobtsmc.expr.sympy_form import from_sympy

    names = canonical_names(2, ("J", "b"), with_input=True)
    x1, x2, J, b, u = sympy.symbols("x1 x2 J b u", real=True)
    formula = (0.05 * x2 - b * x1) / J + sympy.sqrt(x1**2 + 1) - sympy.sin(x1) ** 3 + sympy.Rational(3, 7) * u
    formula += sympy.pi * sympy.exp(-x2) + sympy.Abs(x1) + sympy.atan2(x2, 2)
    tree = from_sympy(formula, names)
    at = {x1: 0.3, x2: -1.2, J: 2e-4, b: 1e-4, u: 0.7}
    got = value_at(text(tree), 0.0, names=names, xc=[0.3, -1.2], p=[2e-4, 1e-4], u=0.7)
    assert got == pytest.approx(float(formula.subs(at).evalf(30)), rel=1e-14)
    with pytest.raises(ValueError, match="'q' is not one of"):
        from_sympy(sympy.Symbol("q") + 1, names)
