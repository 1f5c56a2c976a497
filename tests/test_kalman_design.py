"""The Kalman design of observers/kalman.py against independent computations.

- the gains and the Riccati solution against python-control's ``dlqe`` (its own DARE
  path: ``control.dlqe(A, G, C, QN, RN)`` returns the predictor gain ``L`` with
  ``x_e[n+1] = A x_e[n] + B u[n] + L (y[n] - C x_e[n])`` and the prediction covariance ``P``);
- Van Loan's sampled process noise against a direct quadrature of its defining integral;
- the stationary covariance against the filter run on its own linear model, driven by
  its modelled process and measurement noise (sample covariance within 20 %);
- observability: position only, with both the mismatched and the matched disturbance as
  states, cannot tell x2 from d1 (x1' = x2 + d1, eq. 1; a shift of x2 against d1 is
  absorbed by d2, a ramp of d1 by ramps of x2 and d2): refused, naming them.
"""

import numpy as np
import pytest

from dobtsmc.errors import ConfigError
from dobtsmc.observers import kalman

# the numerical example (eq. 38) linearised at x = 0: f = -2 x1 - x2 + exp(x1), df/dx = (-1, -1), g = 1
A_ROW, B, TS = [-1.0, -1.0], 1.0, 0.01


def test_gains_match_python_control_dlqe():
    control = pytest.importorskip("control")
    kd = kalman.design(2, A_ROW, B, TS, measured=[0], noise_variance=[5e-3], process_noise={1: 10.0})
    G = np.eye(kd.Ad.shape[0])
    L, P, _ = control.dlqe(kd.Ad, G, kd.C, kd.Qd, kd.R)
    np.testing.assert_allclose(kd.P, P, rtol=1e-7, atol=1e-14)
    np.testing.assert_allclose(kd.L, L, rtol=1e-7, atol=1e-14)
    assert np.all(np.abs(np.linalg.eigvals(kd.Ad - kd.L @ kd.C)) < 1.0)  # a stable estimator


def test_van_loan_matches_quadrature():
    from scipy.linalg import expm

    A, Bm, G, _ = kalman.chain_model(3, [0.5, -2.0, -1.0], 2.0, [0, 2])
    Qc = np.diag([3.0, 7.0])
    Ad, Bd, Qd = kalman.sample(A, Bm, G, Qc, 0.05)
    s = np.linspace(0.0, 0.05, 2001)
    vals = np.array([expm(A * si) @ G @ Qc @ G.T @ expm(A.T * si) for si in s])
    np.testing.assert_allclose(Qd, np.trapezoid(vals, s, axis=0), rtol=1e-5, atol=1e-12)
    np.testing.assert_allclose(Ad, expm(A * 0.05), rtol=1e-12)
    bint = np.array([expm(A * si) @ Bm for si in s])
    np.testing.assert_allclose(Bd, np.trapezoid(bint, s, axis=0), rtol=1e-5, atol=1e-12)


def test_stationary_covariance_matches_a_run_on_the_linear_model():
    kd = kalman.design(2, A_ROW, B, TS, measured=[0, 1], noise_variance=[1e-3, 4e-3], process_noise={0: 1.0, 1: 5.0})
    rng = np.random.default_rng(7)
    size, steps = kd.Ad.shape[0], 60_000
    chol_q = np.linalg.cholesky(kd.Qd + 1e-18 * np.eye(size))
    x, xhat = np.zeros(size), np.zeros(size)  # xhat: the prediction x_k|k-1
    errs = np.empty((steps, size))
    for k in range(steps):
        y = kd.C @ x + rng.normal(0.0, np.sqrt(np.diag(kd.R)))
        errs[k] = x - xhat
        xhat = kd.Ad @ xhat + kd.L @ (y - kd.C @ xhat)  # u = 0: Bd u drops out of the error
        x = kd.Ad @ x + chol_q @ rng.standard_normal(size)
    sample = np.cov(errs[5_000:].T)
    np.testing.assert_allclose(np.diag(sample), np.diag(kd.P), rtol=0.2)


def test_position_only_with_both_disturbances_is_refused_naming_the_states():
    with pytest.raises(
        ConfigError, match=r"sensors.measured = \['x1'\]: leaves x2, d1, d1_rate, d2, d2_rate unobservable"
    ):
        kalman.design(2, A_ROW, B, TS, measured=[0], noise_variance=[5e-3], process_noise={0: 1.0, 1: 1.0})


def test_full_state_with_both_disturbances_is_observable():
    kd = kalman.design(2, A_ROW, B, TS, measured=[0, 1], noise_variance=[5e-3, 5e-3], process_noise={0: 1.0, 1: 1.0})
    assert kd.names == ("x1", "x2", "d1", "d1_rate", "d2", "d2_rate")
    A, _, _, names = kalman.chain_model(2, A_ROW, B, [0, 1])
    assert kalman.unobservable(A, kd.C, names) == []


@pytest.mark.parametrize(
    ("kw", "key"),
    [
        ({"process_noise": {1: -1.0}}, "observer.kalman.q_d2"),
        ({"noise_variance": [0.0]}, "noise.level"),
    ],
)
def test_bad_noise_is_one_line_naming_the_key(kw, key):
    args = {"measured": [0], "noise_variance": [5e-3], "process_noise": {1: 1.0}} | kw
    with pytest.raises(ConfigError) as e:
        kalman.design(2, A_ROW, B, TS, **args)
    assert str(e.value).startswith(key) and "\n" not in str(e.value)


def test_third_order_units_spanning_decades_name_exactly_the_lost_states():
    # x1' = x2 + d1, x2' = x3, x3' = -1e6 x2 - 300 x3 + 1e4 u + d3 (EHA-like scales), x1 and x3
    # measured: x2 + c, d1 - c, d3 + 1e6 c leaves both measurements unchanged for all time (by
    # hand: x1' = x2 + d1 is unchanged, x2' = x3 too, x3' gets -1e6 c + 1e6 c); the rates are seen.
    A, _, _, names = kalman.chain_model(3, [0.0, -1e6, -300.0], 1e4, [0, 2])
    C = np.zeros((2, A.shape[0]))
    C[0, 0] = C[1, 2] = 1.0
    assert kalman.unobservable(A, C, names) == ["x2", "d1", "d3"]
    A, _, _, names = kalman.chain_model(3, [0.0, -1e6, -300.0], 1e4, [2])  # matched only: observable
    C1 = np.zeros((1, A.shape[0]))
    C1[0, 0] = 1.0  # position only
    assert kalman.unobservable(A, C1, names) == []
