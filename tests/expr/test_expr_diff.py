"""Symbolic derivatives of a reference expression against finite differences.

The texts are evaluated by ``expr.value_at`` (the checked, t-only interpreter; nothing is
evaluated as code).  A central difference of step h has error O(h^2): the symbolic k-th
derivative must agree with the central difference of the (k-1)-th to about 1e-6 at
h = 1e-4 (relative to the scale of the values), and the disagreement must shrink about
100x when h shrinks 10x (the order check: a wrong derivative would not shrink).
"""

import math

import pytest

from dobtsmc.errors import ConfigError
from dobtsmc.expr import compile_expression, derivatives, value_at

SMOOTH = [
    "0.5*sin(t)",
    "0.02*sin(2*pi*0.5*t) + 0.01*cos(t)**2",
    "exp(-t/3)*(1 - t)",
    "t**3/6 - 2*t",
    "log(2 + t) + sqrt(1 + t**2)",
    "tanh(t - 1) + atan(t) + atan2(1 + t, 2)",
    "sinh(t/4) / cosh(t/5) + tan(t/10)",
    "(1 + t)**(0.5 + t/10)",
    "asin(0.1*t) + acos(0.05*t)",
    "3",
]


def _fd_error(texts, k, t, h):
    lo, hi = value_at(texts[k - 1], t - h), value_at(texts[k - 1], t + h)
    return abs((hi - lo) / (2 * h) - value_at(texts[k], t))


@pytest.mark.parametrize("text", SMOOTH)
def test_derivatives_agree_with_finite_differences_at_second_order(text):
    texts = derivatives("reference.r", text, 3)
    assert len(texts) == 4
    for t in (0.3, 1.7, 4.1):
        for k in (1, 2, 3):
            scale = max(1.0, abs(value_at(texts[k], t)))
            e1, e2 = _fd_error(texts, k, t, 1e-3), _fd_error(texts, k, t, 1e-4)
            assert e2 <= 1e-6 * scale, (text, k, t, texts[k], e2)
            assert e2 <= max(0.03 * e1, 1e-9 * scale), (text, k, t, e1, e2)  # O(h^2): 100x per decade


def test_derivatives_compile_through_the_checked_compiler():
    for text in derivatives("reference.r", "0.5*sin(t) + exp(-t)", 4):
        assert "math." in compile_expression("reference.r", text, 2) or text in ("0.0",)


def test_known_closed_forms():
    texts = derivatives("reference.r", "0.5*sin(t)", 2)
    for t in (0.0, 1.0, 2.5):
        assert value_at(texts[1], t) == pytest.approx(0.5 * math.cos(t), abs=1e-15)
        assert value_at(texts[2], t) == pytest.approx(-0.5 * math.sin(t), abs=1e-15)
    assert derivatives("reference.r", "2.5", 2)[1:] == ["0.0", "0.0"]


@pytest.mark.parametrize("text", ["abs(t)", "sign(t - 1)", "min(t, 1)", "max(t, 1)", "floor(t)", "ceil(t)", "t % 2"])
def test_non_differentiable_is_one_line_pointing_to_steps(text):
    with pytest.raises(ConfigError) as e:
        derivatives("reference.r", text, 2)
    msg = str(e.value)
    assert msg.startswith("reference.r = ") and "reference.steps" in msg and "\n" not in msg


@pytest.mark.parametrize("text", ["x1 + t", "__import__('os')", "t +", "t.real"])
def test_other_text_is_refused_naming_the_key(text):
    with pytest.raises(ConfigError, match=r"^reference\.r = "):
        derivatives("reference.r", text, 2)
