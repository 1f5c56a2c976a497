"""Design of a steady-state Kalman filter for the canonical chain with disturbance states.

The paper's controllers act on the canonical form (eq. 33)

    x_i' = x_{i+1} + d_i   (i < n),      x_n' = f(x, t) + g(x, t) u + d_n

and assume every state is measured (Sec. 2).  Its future work (Sec. 5) is an estimator
for a plant measured by fewer sensors in a noisy environment.  This module computes, at
design time, the gains of such an estimator (nothing of it is in the paper):

* the model is eq. (33) linearised at a set-point, ``x_n' ~ a . x + b u + d_n``;
* each modelled disturbance ``d_i`` is an *integrated random walk*
  (``d_i' = r_i``, ``r_i' = w_i``, ``w_i`` white with spectral density ``q_i``), so a
  ramp is followed without bias;
* the measurement is ``y = C x + v`` with ``v`` white of covariance ``R`` (the sensors'
  noise variances);
* the model is sampled at ``Ts`` with the input held (zero-order hold), and the
  process-noise covariance is Van Loan's integral;
* the gains are those of the stationary filter, from the discrete algebraic Riccati
  equation (the structured doubling algorithm).

The filter this designs runs as (``P`` the stationary *prediction* covariance)

    xhat_k|k   = xhat_k|k-1 + M (y_k - C xhat_k|k-1),   M = P C^T (C P C^T + R)^-1
    xhat_k+1|k = Phi(xhat_k|k, u_k)                      (the nominal model over Ts)

which is the predictor form ``xhat_k+1|k = Ad xhat_k|k-1 + Bd u_k + L (y_k - C xhat_k|k-1)``
with ``L = Ad M`` for the linear model: python-control's ``dlqe`` returns that ``L`` and
that ``P`` (an independent check in the tests).

Every number that reaches the gain is computed by :mod:`dobtsmc.linalg` (fixed order of
operations, no BLAS, LAPACK or libm), so a design gives the same bits on every CPU; a sliding
loop would turn a last-bit difference into another trajectory.  The tests check it against
scipy's ``expm`` and ``solve_discrete_are``, python-control's ``dlqe`` and a 50-digit solution.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .. import linalg as la
from ..errors import ConfigError

__all__ = ["KalmanDesign", "chain_model", "sample", "unobservable", "design"]


@dataclass(frozen=True)
class KalmanDesign:
    """The result of :func:`design`: the sampled model and the stationary gains.

    Attributes
    ----------
    names : tuple of str
        The estimator's states: ``x1..xn``, then ``d_i``, ``d_i_rate`` per modelled channel.
    Ad, Bd, C : ndarray
        The sampled model ``x_k+1 = Ad x_k + Bd u_k + w_k``, ``y_k = C x_k + v_k``.
    Qd, R : ndarray
        Covariances of ``w_k`` (Van Loan) and ``v_k``.
    P : ndarray
        Stationary prediction error covariance (the DARE's solution).
    M : ndarray
        Measurement-update gain ``P C^T (C P C^T + R)^-1``.
    L : ndarray
        Predictor gain ``Ad M`` (python-control's ``dlqe`` convention).
    """

    names: tuple
    Ad: np.ndarray
    Bd: np.ndarray
    C: np.ndarray
    Qd: np.ndarray
    R: np.ndarray
    P: np.ndarray
    M: np.ndarray
    L: np.ndarray

    @property
    def filtered_covariance(self) -> np.ndarray:
        """Stationary error covariance after the measurement update, ``(I - M C) P``."""
        return la.matmul(np.eye(self.P.shape[0]) - la.matmul(self.M, self.C), self.P)


def chain_model(n: int, a: "np.ndarray | list", b: float, channels: "list | tuple") -> tuple:
    """Continuous linear model of eq. (33) with integrated-random-walk disturbance states.

    Parameters
    ----------
    n : int
        Order of the canonical chain (>= 2).
    a : sequence of n floats
        ``d f / d x`` at the set-point (eq. 33 linearised: ``x_n' ~ a . x + b u + d_n``).
    b : float
        ``g`` at the set-point.
    channels : sequence of int
        0-based channels ``i`` whose disturbance ``d_i`` is a state (eq. 33's ``d_{i+1}``).

    Returns
    -------
    A, B, G, names
        ``x' = A x + B u + G w`` with one white input ``w`` per channel (it drives
        ``d_i'' ``), and the state names.
    """
    a = np.asarray(a, dtype=np.float64)
    if a.shape != (n,):
        raise ValueError(f"a must have n = {n} entries, got shape {a.shape}")
    channels = tuple(channels)
    size = n + 2 * len(channels)
    A = np.zeros((size, size))
    for i in range(n - 1):
        A[i, i + 1] = 1.0  # x_i' = x_{i+1} + d_i (eq. 33)
    A[n - 1, :n] = a  # x_n' = a . x + b u + d_n (eq. 33 linearised)
    B = np.zeros((size, 1))
    B[n - 1, 0] = float(b)
    G = np.zeros((size, len(channels)))
    names = [f"x{i + 1}" for i in range(n)]
    for k, i in enumerate(channels):
        d, r = n + 2 * k, n + 2 * k + 1
        A[i, d] = 1.0  # d_i enters channel i
        A[d, r] = 1.0  # d_i' = r_i
        G[r, k] = 1.0  # r_i' = w_i
        names += [f"d{i + 1}", f"d{i + 1}_rate"]
    return A, B, G, tuple(names)


def sample(A: np.ndarray, B: np.ndarray, G: np.ndarray, Qc: np.ndarray, Ts: float) -> tuple:
    """Zero-order-hold ``Ad, Bd`` and the sampled process noise ``Qd`` for ``x' = A x + B u + G w``.

    ``[[Ad, Bd], [0, I]] = e^([[A, B], [0, 0]] Ts)``, and ``Qd = int_0^Ts e^(A s) G Qc G^T e^(A^T s) ds``
    (the integral of Van Loan's method), each in balanced coordinates (:mod:`dobtsmc.linalg`).
    """
    size, m = A.shape[0], B.shape[1]
    zoh = np.zeros((size + m, size + m))
    zoh[:size, :size], zoh[:size, size:] = A, B
    E = la.expm(zoh * Ts)
    Ad, Bd = E[:size, :size].copy(), E[:size, size:].copy()
    Qd = la.noise_integral(A, la.matmul(la.matmul(G, Qc), G.T), Ts)
    return Ad, Bd, Qd


def _row_norms(M: np.ndarray) -> np.ndarray:
    """Euclidean norm of each row, summed in column order."""
    return np.sqrt(la.matmul(M * M, np.ones(M.shape[1])))


def unobservable(A: np.ndarray, C: np.ndarray, names: "tuple | list", tol: float = 1e-9) -> list:
    """Names of the states that the unobservable subspace of ``(A, C)`` involves (empty: observable).

    The unobservable subspace is the largest ``A``-invariant subspace inside ``ker C``:
    ``V_0 = ker C``, ``V_k+1 = {v in V_k : A v in V_k}`` until it stops shrinking.  It is
    computed on the *continuous* model after a diagonal balancing of ``A`` (the EHA's
    rows span twelve decades; a diagonal scaling keeps which states a subspace involves)
    with orthonormal bases, not from powers of ``A``.  A state is named when its unit
    vector is not orthogonal to that subspace: it cannot be told apart from some
    combination of the others.
    """
    scale = la.balance(A)
    Ab = A / scale[:, None] * scale[None, :]  # D^-1 A D
    Cb = C * scale[None, :]
    V = la.null_space(Cb / np.maximum(_row_norms(Cb), 1e-300)[:, None], tol)
    while V.shape[1]:
        AV = la.matmul(Ab, V)
        coef = la.null_space(AV - la.matmul(V, la.matmul(V.T, AV)), tol)
        if coef.shape[1] == V.shape[1]:
            break
        V = la.matmul(V, coef) if coef.shape[1] else V[:, :0]
    share = _row_norms(V) if V.shape[1] else np.zeros(A.shape[0])  # |projection of each unit vector on it|
    return [nm for j, nm in enumerate(names) if share[j] > tol * 1e-1]


def _dare(Ad: np.ndarray, C: np.ndarray, Qd: np.ndarray, R: np.ndarray, A: np.ndarray) -> np.ndarray:
    """The stationary prediction covariance ``P = Ad P Ad^T - Ad P C^T (C P C^T + R)^-1 C P Ad^T + Qd``.

    scipy's ``solve_discrete_are(Ad^T, C^T, Qd, R)``, by the structured doubling algorithm, in
    balanced coordinates: with ``x = D xt`` (``D`` the diagonal balancing of the continuous
    ``A``, powers of two, as :func:`unobservable` uses) the same equation reads
    ``Adt = D^-1 Ad D``, ``Ct = C D``, ``Qt = D^-1 Qd D^-1``, and ``P = D Pt D``.
    """
    scale = la.balance(A)
    Di = 1.0 / scale
    Adt = Ad * Di[:, None] * scale[None, :]
    Pt = la.dare(Adt.T, (C * scale[None, :]).T, Qd * Di[:, None] * Di[None, :], R)
    P = Pt * scale[:, None] * scale[None, :]
    return 0.5 * (P + P.T)


def design(
    n: int,
    a: "np.ndarray | list",
    b: float,
    Ts: float,
    measured: "list | tuple",
    noise_variance: "list | tuple",
    process_noise: dict,
) -> KalmanDesign:
    """Stationary Kalman filter for eq. (33) measured in the canonical states ``measured``.

    Parameters
    ----------
    n, a, b
        The linearised chain (see :func:`chain_model`).
    Ts : float
        Sampling period (s).
    measured : sequence of int
        0-based canonical states that a sensor gives (``[0]``: position only).
    noise_variance : sequence of float, or a matrix
        The measurement noise variance of each entry of ``measured`` (> 0), or their covariance.
    process_noise : {channel: q}
        Spectral density ``q >= 0`` of the white input driving ``d_i''`` for each modelled
        0-based channel ``i``: the design knob (too low: the disturbance estimate lags;
        too high: noisy estimates).

    Raises
    ------
    ConfigError
        A negative process noise, a non-positive noise variance, or a sensor set from
        which some state is not observable (the message names the states).
    """
    for i, q in process_noise.items():
        if not (np.isfinite(q) and q >= 0):
            raise ConfigError(f"observer.kalman.q_d{i + 1}", q, "must be a finite number >= 0 (process noise)")
    R = np.asarray(noise_variance, dtype=np.float64)
    R = np.diag(R) if R.ndim == 1 else R  # variances, or a full covariance (a canonical state of several sensors)
    if R.shape != (len(measured), len(measured)) or not np.all(np.isfinite(R)) or np.any(np.diag(R) <= 0):
        raise ConfigError(
            "noise.level",
            np.diag(R).tolist() if R.ndim == 2 else list(noise_variance),
            "must be > 0 for every measured signal (a Kalman filter needs R > 0)",
        )
    A, B, G, names = chain_model(n, a, b, sorted(process_noise))
    Qc = np.diag([float(process_noise[i]) for i in sorted(process_noise)])
    Ad, Bd, Qd = sample(A, B, G, Qc, Ts)
    C = np.zeros((len(measured), A.shape[0]))
    for row, i in enumerate(measured):
        C[row, i] = 1.0
    lost = unobservable(A, C, names)
    if lost:
        shown = [f"x{i + 1}" for i in measured]
        raise ConfigError("sensors.measured", shown, f"leaves {', '.join(lost)} unobservable; measure more signals")
    P = _dare(Ad, C, Qd, R, A)
    S = la.matmul(la.matmul(C, P), C.T) + R
    M = la.solve(S, la.matmul(C, P)).T.copy()  # P C^T S^-1, S symmetric
    return KalmanDesign(names, Ad, Bd, C, Qd, R, P, M, la.matmul(Ad, M))
