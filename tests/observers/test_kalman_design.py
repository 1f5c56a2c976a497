"""The Kalman design of observers/kalman.py against independent computations.

- the whole design (``Ad``, ``Bd``, ``Qd``, ``P``, the gain ``M``) of the built-in sensor sets and
  two given ones against the same design in 50 digits (mpmath, tests/data/kalman_reference.json,
  written by benchmarks/kalman_reference.py), and against scipy's ``solve_discrete_are`` and
  python-control's ``dlqe`` (``control.dlqe(A, G, C, QN, RN)`` returns the predictor gain ``L``
  with ``x_e[n+1] = A x_e[n] + B u[n] + L (y[n] - C x_e[n])`` and the prediction covariance ``P``);
  errors are measured entrywise in the noise's own scale (``|dP_ij| / sqrt(P_ii P_jj)``,
  ``|dM_ij| sqrt(S_jj) / sqrt(P_ii)``), which no diagonal scaling of the states changes;
- Van Loan's sampled process noise against a direct quadrature of its defining integral;
- the stationary covariance against the filter run on its own linear model, driven by
  its modelled process and measurement noise (sample covariance within 20 %);
- observability: position only, with both the mismatched and the matched disturbance as
  states, cannot tell x2 from d1 (x1' = x2 + d1, eq. 1; a shift of x2 against d1 is
  absorbed by d2, a ramp of d1 by ramps of x2 and d2): refused, naming them.
"""

import where  # tests/where.py: the tests folder and the repository
import json
import os

import numpy as np
import pytest

from dobtsmc.errors import ConfigError
from dobtsmc.observers import kalman

REFERENCE = os.path.join(where.TESTS, "data", "kalman_reference.json")
with open(REFERENCE, encoding="utf-8") as _fh:
    CASES = json.load(_fh)

# the numerical example (eq. 38) linearised at x = 0: f = -2 x1 - x2 + exp(x1), df/dx = (-1, -1), g = 1
A_ROW, B, TS = [-1.0, -1.0], 1.0, 0.01


def _design(inputs: dict):
    q = {int(k): v for k, v in inputs["q"].items()}
    return kalman.design(inputs["n"], inputs["a"], inputs["b"], inputs["Ts"], inputs["measured"], inputs["R"], q)


def _ref(case: dict) -> dict:
    return {k: np.array(v, dtype=float) for k, v in case["reference"].items()}


def _cov_error(X, ref):
    """``max |X_ij - ref_ij| / sqrt(ref_ii ref_jj)`` (a covariance's own scale)."""
    d = np.sqrt(np.abs(np.diag(ref)))
    return float(np.max(np.abs(X - ref) / np.outer(d, d)))


def _gain_error(M, ref):
    """``max |M_ij - ref_ij| sqrt(S_jj) / sqrt(P_ii)``: the gain's error in innovation units per state std."""
    scale = np.sqrt(np.diag(ref["S"]))[None, :] / np.sqrt(np.diag(ref["P"]))[:, None]
    return float(np.max(np.abs(M - ref["M"]) * scale))


@pytest.mark.parametrize("name", list(CASES))
def test_design_equals_the_50_digit_design(name):
    kd, ref = _design(CASES[name]["inputs"]), _ref(CASES[name])
    for key in ("Ad", "Bd"):  # exact zeros stay zeros, the rest to a few ulps
        got, want = getattr(kd, key), ref[key]
        assert np.array_equal(got == 0.0, want == 0.0), key
        np.testing.assert_allclose(got[want != 0], want[want != 0], rtol=2e-15, err_msg=key)
    assert _cov_error(kd.Qd, ref["Qd"]) <= 2e-15
    assert _gain_error(kd.M, ref) <= 1e-12
    # P itself: the EHA in position only is ill-conditioned in Ad (a change of 1e-16 in Ad moves P by 1.4e-9
    # in this measure, the gain by 3e-13: measured with the 50-digit solver), so its P is held to 1e-8
    assert _cov_error(kd.P, ref["P"]) <= (1e-8 if name == "eha-position" else 1e-12)


SCIPY_ACCURATE = ("eha-position, x + P1 + P2", "numerical, x1, q2 = 10", "numerical, x1 + x2, q = 1, 5")


@pytest.mark.parametrize("name", list(CASES))
def test_gain_equals_scipys_and_python_controls_riccati_solution(name):
    # the same Ad, C, Qd, R to scipy's solve_discrete_are and python-control's dlqe.  scipy's solution (QZ on the
    # symplectic pencil) is itself off the 50-digit one on two cases, measured with scipy 1.17.1: 9.0e-11 (the EHA
    # in position only) and 1.2e-7 (the noise-free numerical example in position only, q = 9.5e21) in the gain's
    # measure, against 3.8e-13 and 1.3e-15 for this design; there the two agree to scipy's own error, on the
    # other three (scipy within 8e-13 of the reference) to 1e-12
    from scipy.linalg import solve_discrete_are

    control = pytest.importorskip("control")
    kd, ref = _design(CASES[name]["inputs"]), _ref(CASES[name])
    Ps = solve_discrete_are(kd.Ad.T, kd.C.T, kd.Qd, kd.R)
    Ms = Ps @ kd.C.T @ np.linalg.inv(kd.C @ Ps @ kd.C.T + kd.R)
    L, P, _ = control.dlqe(kd.Ad, np.eye(kd.Ad.shape[0]), kd.C, kd.Qd, kd.R)
    scipy_error = _gain_error(Ms, ref)
    scale = {"S": ref["S"], "P": ref["P"]}
    assert _gain_error(kd.M, dict(scale, M=Ms)) <= max(1e-12, 1.01 * scipy_error + 1e-12)
    assert _gain_error(kd.L, dict(scale, M=L)) <= max(1e-12, 1.01 * _gain_error(L, dict(scale, M=kd.Ad @ ref["M"])))
    assert _cov_error(kd.P, P) <= max(1e-12, 1.01 * _cov_error(P, ref["P"]) + 1e-8)
    if name in SCIPY_ACCURATE:  # these scipy solves to 1e-12: the two agree to 1e-12
        assert scipy_error <= 1e-12 and _gain_error(kd.M, dict(scale, M=Ms)) <= 1e-12
    assert np.all(np.abs(np.linalg.eigvals(kd.Ad - kd.L @ kd.C)) < 1.0)  # a stable estimator


def test_scenario_designs_are_the_references_inputs():
    # the reference's inputs are what the scenarios give today, and the gain the spec carries is the design's
    import dobtsmc.sensors as sensors
    from dobtsmc import load_scenario

    for name, case in CASES.items():
        if "scenario" not in case["inputs"]:
            continue
        source, sets = case["inputs"]["scenario"]
        seen = []
        real = sensors.design

        def spy(*args, real=real, seen=seen):
            seen.append(args)
            return real(*args)

        sensors.design = spy
        try:
            spec = load_scenario(source, sets).spec("dobtsmc")
        finally:
            sensors.design = real
        n, a, b, Ts, measured, R, q = seen[-1]
        got = dict(n=n, a=list(a), b=b, Ts=Ts, measured=list(measured), R=np.asarray(R).tolist())
        assert got == {k: case["inputs"][k] for k in got}, name
        assert {str(k): v for k, v in q.items()} == case["inputs"]["q"], name
        assert spec.kf_gain == tuple(_design(case["inputs"]).M.ravel()), name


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
