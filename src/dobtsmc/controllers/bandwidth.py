"""Design defaults that scale with one closed-loop bandwidth ``w`` (rad/s): the formulas, from numbers alone.

The paper's numbers (eq. 38: ``c = [5, 5]``, gain 3, ``L = 3``, the ESO's 20 / 14 / 21) were chosen for the
numerical example's time scale of seconds; a user's plant sampled at 1 kHz or 50 kHz needs its own.  A user or
physical plant that leaves a key out gets the value below (:mod:`dobtsmc.scenario.defaults` evaluates the plant
and calls :func:`design_values`); ``dobtsmc design`` starts from the same values and verifies them by runs.
Every formula is a choice (the paper has none); docs/design.md lists them with what they were measured on.

* the bandwidth (:func:`default_bandwidth`): ``w = min(w_s, max(w_s / 100, sqrt(w_p w_s)))`` with the sampling
  limit ``w_s = 0.1 / Ts`` (the surface's fastest root at the sampling check's pass limit) and the plant's own
  rate ``w_p``, the slowest non-zero ``|eigenvalue|`` of the nominal model's Jacobian at ``x0`` (``w_s / 10``
  for a chain of integrators); a wished settle time ``t_s`` gives ``w = x_n / t_s`` (:func:`settle_bandwidth`);
* the surface (eqs. 36-37): ``c`` from ``(p + w)^n`` (all roots at ``-w``), ``alpha_n`` from the sampling
  (:func:`sampled_alpha`), the other exponents by eq. (37);
* the switching filter (eqs. 22-23): ``T = w / 100``; the gain ``1.25 (rho_n + T phi_n + 0.2 delta X w^(n+1))``
  (at least ``0.01 X w^(n+1)``):
  ``rho_n``, ``phi_n`` of the matched disturbance's expression, ``delta`` the largest relative model error the
  scenario declares (``|p - pn| + variance`` over ``|pn|``), ``X`` the position scale (:func:`design_values`);
* every observer's linear part with all poles at ``w_o = min(3 w, w_s)``: the channel DOB's ``mu_j`` (eq. 35)
  so that ``p^N + mu_1 p^(N-1) + mu_1 mu_2 p^(N-2) + ... = (p + w_o)^N`` (``mu_j = w_o (N - j + 1) / j``: the
  paper's 18, 6, 2 are ``w_o = 6``), its ``lambda_j`` the coefficients of ``(p + 1) ... (p + N)`` (the paper's
  6, 11, 6), ``L`` 1.25 x the observed disturbance's ``sup |d^(N-1)|``; eq. (32)'s the same with ``N = 3``; the
  ESO (eq. 39) linearised ``p^2 + a1 p + a2 b = (p + w_o)^2``; the Kalman estimator's bandwidth ``w / 2``;
* the plant's integration: ``sim.substeps`` so that ``|lambda|max Ts / substeps <= 0.5`` (RK4 accurate).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = [
    "ALPHA_FLOOR",
    "GAIN_FLOOR",
    "GAIN_MARGIN",
    "GAIN_MODEL",
    "OBSERVER_FACTOR",
    "SAMPLING_FRACTION",
    "SUBSTEP_TARGET",
    "alpha_rule",
    "binomial_mu",
    "default_bandwidth",
    "design_values",
    "dob2_cap",
    "gain_floor",
    "observer_bandwidth",
    "plant_rates",
    "pole_c",
    "sampled_alpha",
    "sampling_limit",
    "settle_bandwidth",
    "substeps_for",
]

SAMPLING_FRACTION = 0.1  # w_s = 0.1 / Ts: ten samples per time constant of the fastest surface root
OBSERVER_FACTOR = 3.0  # observers three times faster than the loop (at most w_s)
GAIN_MARGIN = 1.25  # eta = 0.25 x the bound (as dobtsmc check suggests)
# the matched lumped disturbance's rate a model error delta makes, over delta X w^(n+1): measured at the default
# bandwidth as the true-state bound rho + T phi of runs (DC motor 1 kHz, n = 3: 0.20; buck converter 50 kHz, n = 2: 0.17)
GAIN_MODEL = 0.2
GAIN_FLOOR = 0.01  # the gain never below 1 % of X w^(n+1) (a plant without disturbance or model error needs > 0)
SUBSTEP_TARGET = 0.5  # |lambda| h of one RK4 step: relative error of the mode 3e-4 per step
ALPHA_KNEE = 0.0015  # 1 - alpha_n = ALPHA_KNEE / (w Ts): measured, docs/design.md ("Terminal exponents")
ALPHA_FLOOR = {2: 0.6, 3: 0.8}  # the smallest alpha_n: the paper's 0.6 for n = 2; 0.8 measured for n >= 3
ALPHA_CEIL = 0.99  # the largest (a terminal surface, not a linear one)
SETTLE_BAND = 0.02  # the settle time of a wish is the 2 % time of (p + w)^n's step response


def pole_c(omega: float, n: int) -> list:
    """``c_1..c_n`` of ``(p + omega)^n = p^n + c_n p^(n-1) + ... + c_1`` (all roots at ``-omega``)."""
    return [math.comb(n, k - 1) * omega ** (n - k + 1) for k in range(1, n + 1)]


def gain_floor(X: float, omega: float, n: int) -> float:
    """The smallest default switching gain: ``GAIN_FLOOR X w^(n+1)`` (the matched channel's rate scale)."""
    return GAIN_FLOOR * X * omega ** (n + 1)


def sampling_limit(Ts: float) -> float:
    """``w_s = SAMPLING_FRACTION / Ts`` (rad/s)."""
    return SAMPLING_FRACTION / Ts


def plant_rates(a: np.ndarray) -> np.ndarray:
    """``|eigenvalues|`` of the chain ``x_i' = x_(i+1)``, ``x_n' = a . x`` (the companion matrix of the nominal
    model's Jacobian ``a = df/dx`` at a point), largest first."""
    n = len(a)
    A = np.zeros((n, n))
    A[: n - 1, 1:] = np.eye(n - 1)
    A[n - 1] = a
    return np.sort(np.abs(np.linalg.eigvals(A)))[::-1]


def default_bandwidth(Ts: float, rates) -> float:
    """``min(w_s, max(w_s / 100, sqrt(w_p w_s)))``: ``w_p`` the slowest non-zero plant rate (``w_s / 10`` without)."""
    ws = sampling_limit(Ts)
    r = np.asarray(rates, dtype=np.float64)
    r = r[np.isfinite(r)]
    big = float(r.max()) if r.size else 0.0
    slow = r[r > 1e-9 * big] if big > 0 else r[:0]
    wp = float(slow.min()) if slow.size else ws / 10.0
    return float(min(ws, max(ws / 100.0, math.sqrt(wp * ws))))


def settle_bandwidth(ts: float, n: int, band: float = SETTLE_BAND) -> float:
    """The ``w`` whose ``(p + w)^n`` step response settles inside ``band`` at ``ts``: ``x / ts``, ``x`` the root of
    ``exp(-x) sum_(k<n) x^k / k! = band`` (n = 2: 5.83, n = 3: 7.52)."""
    lo, hi = 0.0, 100.0 + 10.0 * n
    for _ in range(200):  # bisection: the tail is decreasing in x
        x = 0.5 * (lo + hi)
        tail = math.exp(-x) * sum(x**k / math.factorial(k) for k in range(n))
        lo, hi = (x, hi) if tail > band else (lo, x)
    return 0.5 * (lo + hi) / ts


def alpha_rule(omega: float, Ts: float, n: int) -> float:
    """``alpha_n`` of a sampled loop: ``1 - ALPHA_KNEE / (w Ts)``, within ``[ALPHA_FLOOR[n], ALPHA_CEIL]`` (exponents
    closer to 1 as the loop's bandwidth nears the sampling rate: measured, docs/design.md)."""
    floor = ALPHA_FLOOR[2] if n <= 2 else ALPHA_FLOOR[3]
    a = 1.0 - ALPHA_KNEE / max(omega * Ts, 1e-300)
    return float(min(ALPHA_CEIL, max(floor, a)))


def sampled_alpha(omega: float, Ts: float, n: int) -> list:
    """``alpha_1..alpha_n``: eq. (37) from :func:`alpha_rule`'s ``alpha_n``."""
    from .spec import alpha_eq37

    return [float(a) for a in alpha_eq37(alpha_rule(omega, Ts, n), n)]


def binomial_mu(N: int, omega_o: float) -> list:
    """``mu_1..mu_N`` of eq. (35) whose linear part has every pole at ``-omega_o``: ``omega_o (N - j + 1) / j``."""
    return [omega_o * (N - j + 1) / j for j in range(1, N + 1)]


def levant_lambda(N: int) -> list:
    """``lambda_1..lambda_N``: the coefficients of ``(p + 1)(p + 2)...(p + N)`` after the leading 1 (N = 3: 6, 11, 6)."""
    coeffs = np.poly(-np.arange(1.0, N + 1.0))
    return [float(round(c)) for c in coeffs[1:]]


def observer_bandwidth(omega: float, Ts: float) -> float:
    """``w_o = min(OBSERVER_FACTOR w, w_s)``."""
    return float(min(OBSERVER_FACTOR * omega, sampling_limit(Ts)))


def substeps_for(rate: float, Ts: float, target: float = SUBSTEP_TARGET) -> int:
    """RK4 steps per sample so that ``rate * Ts / substeps <= target``."""
    if not rate > 0 or not math.isfinite(rate):
        return 1
    return max(1, math.ceil(rate * Ts / target - 1e-12))


def dob2_cap(Ts: float) -> float:
    """Eq. (32)'s largest default ``L``: where its rate ``lambda_1 L^(1/3)`` meets the sampling limit ``0.1 / Ts``
    (the sampling check's pass line). A choice: above it the sampled observer's nonlinear term, not the matched
    disturbance, sets its rate (the motor of docs/design.md: L = 2e7 gave Ts x rate = 1.6), and on the motor a
    capped L gave a 2.0-2.2 mrad window against 1.5 mrad uncapped, at half the switching gain."""
    return float((sampling_limit(Ts) / levant_lambda(3)[0]) ** 3)


def design_values(n: int, omega: float, Ts: float, *, X: float, delta: float, matched: tuple, observed: dict,
                  fastest: float) -> dict:  # fmt: skip
    """Every design default by scenario key, for order ``n``, bandwidth ``omega`` and sampling ``Ts``.

    ``X``: the position scale (``|x1(0) - r(0)|``, the reference's span, or 10 x the settle band); ``delta``:
    the largest relative model error declared; ``matched = (phi, rho, dd)``: ``sup |d_n|``, ``sup |d_n'|`` and
    ``sup |d_n''|`` of the matched disturbance's expression (0 for none or one of the state); ``observed``:
    ``{channel (0-based): (sup |d_i'|, sup |d_i^(N-1)|)}`` of each observed mismatched disturbance's expression;
    ``fastest``: the plant's fastest rate (``sim.substeps``).
    """
    N = n + 1
    wo = observer_bandwidth(omega, Ts)
    T = omega / 100.0
    phi, rho, dd = matched
    gain = max(GAIN_MARGIN * (rho + T * phi + GAIN_MODEL * delta * X * omega ** (n + 1)), gain_floor(X, omega, n))
    scale = X * omega**n  # the size of the matched channel's signals (x1 / s^n)
    L = max([GAIN_MARGIN * v[1] for v in observed.values()] + [1e-6 * X * omega ** (N + 1)])
    L2 = min(max(GAIN_MARGIN * dd + delta * scale * wo * wo, 1e-6 * scale * wo * wo), dob2_cap(Ts))
    ch = min(observed) if observed else 0
    rate = max([GAIN_MARGIN * v[0] for v in observed.values()] + [X * omega ** (ch + 1) * wo])  # ESO a2
    return {
        "controller.c": pole_c(omega, n),
        "controller.alpha": sampled_alpha(omega, Ts, n),
        "controller.T": T,
        "controller.gain": gain,
        "observer.dob.L": L,
        "observer.dob.lambda": levant_lambda(N),
        "observer.dob.mu": binomial_mu(N, wo),
        "observer.dob2.L": L2,
        "observer.dob2.lambda": levant_lambda(3),
        "observer.dob2.mu": binomial_mu(3, wo),
        "observer.eso.a1": 2.0 * wo,
        "observer.eso.a2": rate,
        "observer.eso.b": wo * wo / rate,
        "observer.kalman.bandwidth": omega / 2.0,
        "sim.substeps": substeps_for(fastest, Ts),
    }
