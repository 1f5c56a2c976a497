"""The step prefilter against its transfer function w^N / (s + w)^N.

The unit-step response of N poles at -w is r(t) = 1 - exp(-w t) sum_{k<N} (w t)^k / k!
(the Erlang distribution's CDF), its derivative the impulse response
w^N t^(N-1) exp(-w t) / (N-1)!; the sampled filter must give both at every sample (exact
ZOH: to rounding), and its DC gain must be 1.
"""

import math

import numpy as np
import pytest

from dobtsmc.controllers import prefilter
from dobtsmc.errors import ConfigError


@pytest.mark.parametrize("n", [2, 3, 4])
def test_sampled_step_response_matches_the_transfer_function(n):
    w, Ts, N = 8.0, 1e-3, n + 1
    Ad, Bd = prefilter.design(n, w, Ts)
    z = np.zeros(N)
    for k in range(1, 2001):
        z = Ad @ z + Bd * 1.0
        t = k * Ts
        r = 1.0 - math.exp(-w * t) * sum((w * t) ** j / math.factorial(j) for j in range(N))
        h = w**N * t ** (N - 1) * math.exp(-w * t) / math.factorial(N - 1)
        assert z[0] == pytest.approx(r, abs=1e-12)
        assert z[1] == pytest.approx(h, abs=1e-10 * w)
    # DC gain 1: the steady state of z = Ad z + Bd is (1, 0, ..., 0)
    steady = np.linalg.solve(np.eye(N) - Ad, Bd)
    np.testing.assert_allclose(steady, np.eye(N)[0], atol=1e-9)


def test_poles_are_all_at_minus_w():
    A, _ = prefilter.continuous(3, 5.0)
    np.testing.assert_allclose(np.linalg.eigvals(A), -5.0, atol=1e-2)  # a 4-fold pole: eigvals are ill-conditioned


def test_command_at_holds_the_last_step():
    steps = prefilter.check_steps([[0.0, 0.0], [1.0, 0.05], [3, -0.05]])
    assert [prefilter.command_at(steps, t) for t in (0.5, 1.0, 2.9, 3.0, 10)] == [0.0, 0.05, 0.05, -0.05, -0.05]


@pytest.mark.parametrize(
    ("steps", "why"),
    [
        ([[1.0, 0.1], [0.5, 0.2]], "strictly increasing"),
        ([[0, 1], [0, 2]], "strictly increasing"),
        ([], "non-empty"),
        ([[0, "a"]], "finite"),
        ([[-1, 0]], ">= 0"),
        ([[0, float("nan")]], "finite"),
    ],
)
def test_bad_steps_are_one_line(steps, why):
    with pytest.raises(ConfigError, match=why):
        prefilter.check_steps(steps)


@pytest.mark.parametrize("w", [0, -1.0, 40000.0, float("nan"), True])
def test_bandwidth_must_be_positive_and_below_nyquist(w):
    with pytest.raises(ConfigError, match=r"reference\.bandwidth = .*Nyquist"):
        prefilter.check_bandwidth(w, 1e-4)
    assert prefilter.check_bandwidth(30.0, 1e-4) == 30.0
