"""The step API checks what it is given (issue: everyday use), and runs the kernel the simulator runs."""

import math

import numpy as np
import pytest

from dobtsmc import ConfigError, load_scenario
from dobtsmc.controllers.discrete import DiscreteController


@pytest.fixture(scope="module")
def scenario():
    return load_scenario("numerical")


def test_wrong_length_measurements_are_refused(scenario):
    ctl = DiscreteController(scenario, "dobtsmc")
    with pytest.raises(ValueError, match="2 signals"):
        ctl.reset([0.5])
    with pytest.raises(ValueError, match="2 signals"):
        ctl.reset([0.5, 0.1, 0.2])
    ctl.reset([1.0, -1.0])
    with pytest.raises(ValueError, match="2 signals"):
        ctl.step(0.0, [0.5])


def test_nan_measurement_raises_or_holds(scenario):
    ctl = DiscreteController(scenario, "dobtsmc")
    ctl.reset([1.0, -1.0])
    u0 = ctl.step(0.0, [1.0, -1.0])
    with pytest.raises(ValueError, match="non-finite"):
        ctl.step(1e-4, [math.nan, -1.0])
    with pytest.raises(ValueError, match="finite"):
        ctl.reset([math.inf, 0.0])
    hold = DiscreteController(scenario, "dobtsmc", on_nonfinite="hold")
    hold.reset([1.0, -1.0])
    assert hold.step(0.0, [1.0, -1.0]) == u0
    before = hold.state
    assert hold.step(1e-4, [math.nan, -1.0]) == u0  # the last good u, the state untouched
    assert np.array_equal(hold.state, before)
    with pytest.raises(ConfigError, match="on_nonfinite"):
        DiscreteController(scenario, "dobtsmc", on_nonfinite="zero")


def test_state_round_trip(scenario):
    a = DiscreteController(scenario, "dobtsmc")
    a.reset([1.0, -1.0])
    for k in range(50):
        a.step(k * 1e-4, [1.0 - 1e-4 * k, -1.0])
    b = DiscreteController(scenario, "dobtsmc")
    b.set_state(a.state)
    ys = [0.99, -0.98]
    assert a.step(50e-4, ys) == b.step(50e-4, ys)
    with pytest.raises(ValueError, match="state of shape"):
        b.set_state(np.zeros(3))
