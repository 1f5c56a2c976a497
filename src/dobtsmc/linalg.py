"""Small dense linear algebra in a fixed order of operations, the same bits on every machine.

A design computation whose result enters a run (the Kalman estimator's gain, the command
prefilter's sampled matrices) must not depend on which BLAS or LAPACK kernel the CPU
selects: a sliding-mode loop turns a last-bit difference in a gain into another trajectory.
LAPACK and OpenBLAS choose kernels per CPU (FMA or not, the blocking, the order of a sum), and
numpy's ``@`` calls them too.  Everything here is written out in loops with one order of
additions and multiplications and no fused multiply-add (numba does not contract without
``fastmath``), using only ``+ - * /``, ``abs`` and ``sqrt`` (correctly rounded by IEEE 754):
no BLAS, no libm, so the results are the same on any IEEE-754 CPU, with numba compiled for
the host or for a generic CPU (tests/sim/test_cpu_independence.py).  For the matrices of a design
(at most a few dozen rows) speed is not the point; each function is compiled once and cached.

* :func:`matmul`, :func:`solve` (Gaussian elimination, partial pivoting), :func:`balance`
  (diagonal scaling by powers of two, LAPACK's ``gebal`` without permutations: exact);
* :func:`expm`: scaling and squaring with Pade approximants of degree 3 to 13 (Higham 2005,
  Algorithm 2.3), after balancing;
* :func:`noise_integral`: the sampled process noise (the integral of Van Loan's method) by a series and
  doubling;
* :func:`dare`: the stabilising solution of the discrete algebraic Riccati equation by the
  structured doubling algorithm (Chu, Fan and Lin 2005);
* :func:`null_space`: an orthonormal basis of a kernel by Householder QR with column pivoting;
* :func:`ipow`: an integer power by repeated multiplication (no ``pow``, whose last bit is libm's).

The Python wrappers take any array-like input and hand numba one C-contiguous float64 layout
(one compiled signature per function).
"""

from __future__ import annotations

import numpy as np
from numba import njit

__all__ = ["matmul", "solve", "balance", "expm", "dare", "noise_integral", "null_space", "ipow"]

# Higham (2005), Table 2.3 / 10.2: the largest 1-norm for which the [m/m] Pade approximant of degree m
# reaches double precision's unit roundoff (m = 3, 5, 7, 9, 13), and the coefficients b_0..b_m
_THETA = (1.495585217958292e-2, 2.539398330063230e-1, 9.504178996162932e-1, 2.097847961257068e0, 5.371920351148152e0)
_PADE = (
    (120.0, 60.0, 12.0, 1.0),
    (30240.0, 15120.0, 3360.0, 420.0, 30.0, 1.0),
    (17297280.0, 8648640.0, 1995840.0, 277200.0, 25200.0, 1512.0, 56.0, 1.0),
    (17643225600.0, 8821612800.0, 2075673600.0, 302702400.0, 30270240.0, 2162160.0, 110880.0, 3960.0, 90.0, 1.0),
    (
        64764752532480000.0,
        32382376266240000.0,
        7771770303897600.0,
        1187353796428800.0,
        129060195264000.0,
        10559470521600.0,
        670442572800.0,
        33522128640.0,
        1323241920.0,
        40840800.0,
        960960.0,
        16380.0,
        182.0,
        1.0,
    ),
)
_THETA_ARRAY = np.array(_THETA)
_COEF = np.array([b for coefs in _PADE for b in coefs])
_FIRST = np.cumsum([0] + [len(coefs) for coefs in _PADE]).astype(np.int64)


# ----------------------------------------------------------------------------- compiled kernels
# Loops only (no array expressions, no slicing): each compiles in a fraction of a second.
@njit(cache=True)
def _matmul(A, B):
    n, m = A.shape
    p = B.shape[1]
    out = np.zeros((n, p))
    for i in range(n):
        for j in range(p):
            s = 0.0
            for k in range(m):
                s += A[i, k] * B[k, j]
            out[i, j] = s
    return out


@njit(cache=True)
def _transpose(A):
    n, m = A.shape
    out = np.empty((m, n))
    for i in range(n):
        for j in range(m):
            out[j, i] = A[i, j]
    return out


@njit(cache=True)
def _axpy(Y, a, X):
    """``Y <- Y + a X`` in place."""
    n, m = X.shape
    for i in range(n):
        for j in range(m):
            Y[i, j] += a * X[i, j]


@njit(cache=True)
def _symmetrise(X):
    """``(X + X^T) / 2`` in place."""
    n = X.shape[0]
    for i in range(n):
        for j in range(i + 1, n):
            v = 0.5 * (X[i, j] + X[j, i])
            X[i, j] = v
            X[j, i] = v


@njit(cache=True)
def _solve(A, B):
    """``A^-1 B`` by Gaussian elimination with partial pivoting (the first largest pivot); NaNs if singular."""
    n = A.shape[0]
    m = B.shape[1]
    U = A.copy()
    X = B.copy()
    for k in range(n):
        p = k
        big = abs(U[k, k])
        for i in range(k + 1, n):
            if abs(U[i, k]) > big:
                big = abs(U[i, k])
                p = i
        if not big > 0.0:
            X[:, :] = np.nan
            return X
        if p != k:
            for j in range(n):
                U[k, j], U[p, j] = U[p, j], U[k, j]
            for j in range(m):
                X[k, j], X[p, j] = X[p, j], X[k, j]
        for i in range(k + 1, n):
            f = U[i, k] / U[k, k]
            U[i, k] = 0.0
            for j in range(k + 1, n):
                U[i, j] = U[i, j] - f * U[k, j]
            for j in range(m):
                X[i, j] = X[i, j] - f * X[k, j]
    for i in range(n - 1, -1, -1):
        for j in range(m):
            s = X[i, j]
            for q in range(i + 1, n):
                s = s - U[i, q] * X[q, j]
            X[i, j] = s / U[i, i]
    return X


@njit(cache=True)
def _balance(A):
    """Powers of two ``d`` with ``D^-1 A D`` (``D = diag(d)``) of comparable row and column norms.

    LAPACK's ``gebal`` (job ``'S'``) in its classic form (Parlett and Reinsch): off-diagonal 1-norms,
    radix 2, until no scaling changes a row and column pair's norm sum by 5 %.
    """
    n = A.shape[0]
    B = A.copy()
    d = np.ones(n)
    for _sweep in range(100):
        done = True
        for i in range(n):
            c = 0.0
            r = 0.0
            for j in range(n):
                if j != i:
                    c += abs(B[j, i])
                    r += abs(B[i, j])
            if c == 0.0 or r == 0.0:
                continue
            g = r / 2.0
            f = 1.0
            s = c + r
            while c < g and f < 1e300:
                f *= 2.0
                c *= 4.0
            g = r * 2.0
            while c >= g and f > 1e-300:
                f /= 2.0
                c /= 4.0
            if (c + r) / f < 0.95 * s:
                done = False
                d[i] *= f
                for j in range(n):
                    B[i, j] /= f
                    B[j, i] *= f
        if done:
            break
    return d


@njit(cache=True)
def _norm1(A):
    best = 0.0
    for j in range(A.shape[1]):
        s = 0.0
        for i in range(A.shape[0]):
            s += abs(A[i, j])
        if s > best:
            best = s
    return best


@njit(cache=True)
def _pade(X, b):
    """``(U, V)``: the odd and even parts of the ``[m/m]`` Pade numerator of ``e^X`` (``b``: ``b_0..b_m``).

    Degree 13 with ``X^2, X^4, X^6`` only (Higham 2005, eq. 2.6); lower degrees by powers of ``X^2``,
    lowest first.
    """
    n = X.shape[0]
    m = b.size - 1
    X2 = _matmul(X, X)
    if m == 13:
        X4 = _matmul(X2, X2)
        X6 = _matmul(X4, X2)
        W = np.zeros((n, n))
        Z = np.zeros((n, n))
        for i in range(n):
            for j in range(n):
                W[i, j] = b[13] * X6[i, j] + b[11] * X4[i, j] + b[9] * X2[i, j]
                Z[i, j] = b[12] * X6[i, j] + b[10] * X4[i, j] + b[8] * X2[i, j]
        Uo = _matmul(X6, W)
        V = _matmul(X6, Z)
        for i in range(n):
            for j in range(n):
                Uo[i, j] = Uo[i, j] + b[7] * X6[i, j] + b[5] * X4[i, j] + b[3] * X2[i, j]
                V[i, j] = V[i, j] + b[6] * X6[i, j] + b[4] * X4[i, j] + b[2] * X2[i, j]
            Uo[i, i] += b[1]
            V[i, i] += b[0]
    else:
        Uo = np.zeros((n, n))  # sum of b_(2k+1) X^(2k)
        V = np.zeros((n, n))  # sum of b_(2k) X^(2k)
        for i in range(n):
            Uo[i, i] = b[1]
            V[i, i] = b[0]
        P = X2.copy()
        for k in range(1, m // 2 + 1):
            if k > 1:
                P = _matmul(P, X2)
            _axpy(Uo, b[2 * k + 1], P)
            _axpy(V, b[2 * k], P)
    return _matmul(X, Uo), V


@njit(cache=True)
def _expm(A, theta, coef, first):
    """``e^A`` by scaling and squaring with a diagonal Pade approximant (Higham 2005, Algorithm 2.3).

    ``coef`` holds the approximants' ``b_0..b_m`` one after another (degrees 3, 5, 7, 9, 13), ``first``
    where each starts; ``theta`` the largest 1-norm of each degree.
    """
    n = A.shape[0]
    nrm = _norm1(A)
    deg = 4
    for i in range(4):
        if nrm <= theta[i]:
            deg = i
            break
    s = 0
    X = A.copy()
    if deg == 4:
        while nrm > theta[4]:  # s = ceil(log2(|A| / theta_13)), by halving (exact)
            nrm /= 2.0
            s += 1
        scale = 1.0
        for _ in range(s):
            scale /= 2.0
        for i in range(n):
            for j in range(n):
                X[i, j] *= scale
    U, V = _pade(X, coef[first[deg] : first[deg + 1]])
    num = V.copy()
    _axpy(num, 1.0, U)
    den = V.copy()
    _axpy(den, -1.0, U)
    E = _solve(den, num)  # (V - U)^-1 (V + U)
    for _ in range(s):
        E = _matmul(E, E)
    return E


@njit(cache=True)
def _noise_integral(A, W, T, terms):
    """``int_0^T e^(A s) W e^(A^T s) ds``: its Taylor series at ``h = T / 2^s`` (``|A h|_1 <= 1``), then doubling.

    ``Q(h) = sum_k h^(k+1) / (k+1)! M_k`` with ``M_0 = W``, ``M_k = A M_k-1 + M_k-1 A^T``, and ``e^(A h)``
    by its series, ``terms`` terms each; then ``Q(2h) = Q(h) + e^(A h) Q(h) e^(A^T h)`` and
    ``e^(2 A h) = (e^(A h))^2``: sums of positive semidefinite terms, which keep each entry accurate
    relative to ``sqrt(Q_ii Q_jj)`` (Van Loan's block exponential loses that at the EHA's scales).
    """
    n = A.shape[0]
    nrm = _norm1(A) * T
    h = T
    s = 0
    while nrm > 1.0:
        nrm /= 2.0
        h /= 2.0
        s += 1
    At = _transpose(A)
    E = np.zeros((n, n))
    term = np.zeros((n, n))  # (A h)^k / k!
    for i in range(n):
        E[i, i] = 1.0
        term[i, i] = 1.0
    Mk = W.copy()
    Q = np.zeros((n, n))
    _axpy(Q, h, W)
    c = h  # h^(k+1) / (k+1)!
    for k in range(1, terms + 1):
        term = _matmul(term, A)
        f = h / k
        for i in range(n):
            for j in range(n):
                term[i, j] *= f
        _axpy(E, 1.0, term)
        Mn = _matmul(A, Mk)
        _axpy(Mn, 1.0, _matmul(Mk, At))
        Mk = Mn
        c = c * h / (k + 1)
        _axpy(Q, c, Mk)
    for _ in range(s):
        _axpy(Q, 1.0, _matmul(_matmul(E, Q), _transpose(E)))
        E = _matmul(E, E)
    _symmetrise(Q)
    return Q


@njit(cache=True)
def _dare(A, G, H, tol, maxit):
    """Structured doubling for ``X = A^T X (I + G X)^-1 A + H`` (G, H symmetric >= 0).

    ``A_k+1 = A_k W^-1 A_k``, ``G_k+1 = G_k + A_k W^-1 G_k A_k^T``, ``H_k+1 = H_k + A_k^T H_k W^-1 A_k``
    with ``W = I + G_k H_k``; ``H_k`` converges quadratically to the stabilising ``X``.  It stops when no
    entry changed by more than ``tol`` relative to ``sqrt(X_ii X_jj)``, or when the change, below 1e-10,
    no longer shrinks (the rounding level).  Returns ``(X, iterations, |A_k|_1)``; ``iterations = -1``:
    no convergence within ``maxit``.  ``A_k`` is the closed loop's power ``2^k``: near zero for the
    stabilising solution.
    """
    n = A.shape[0]
    Ak = A.copy()
    Gk = G.copy()
    Hk = H.copy()
    last = np.inf
    for it in range(1, maxit + 1):
        W = _matmul(Gk, Hk)
        for i in range(n):
            W[i, i] += 1.0
        Y1 = _solve(W, Ak)
        Y2 = _solve(W, Gk)
        Akt = _transpose(Ak)
        Hn = _matmul(_matmul(Akt, Hk), Y1)
        _axpy(Hn, 1.0, Hk)
        Gn = _matmul(_matmul(Ak, Y2), Akt)
        _axpy(Gn, 1.0, Gk)
        Ak = _matmul(Ak, Y1)
        _symmetrise(Hn)
        _symmetrise(Gn)
        Gk = Gn
        change = 0.0
        for i in range(n):
            for j in range(n):
                if not np.isfinite(Hn[i, j]):
                    return Hn, -1, np.inf
                den = max(np.sqrt(abs(Hn[i, i] * Hn[j, j])), 1e-300)
                r = abs(Hn[i, j] - Hk[i, j]) / den
                if r > change:
                    change = r
        Hk = Hn
        if change <= tol or (change < 1e-10 and change >= last):  # converged, or at the rounding level
            return Hk, it, _norm1(Ak)
        last = change
    return Hk, -1, _norm1(Ak)


@njit(cache=True)
def _reflect(R, Q, v, k):
    """``R <- H R`` and ``Q <- Q H`` in place, ``H = I - 2 v v^T / v^T v`` (``v`` zero above row ``k``)."""
    n, m = R.shape
    vv = 0.0
    for i in range(k, n):
        vv += v[i] * v[i]
    if not vv > 0.0:
        return
    for j in range(k, m):
        s = 0.0
        for i in range(k, n):
            s += v[i] * R[i, j]
        f = 2.0 * s / vv
        for i in range(k, n):
            R[i, j] -= f * v[i]
    for i in range(n):
        s = 0.0
        for q in range(k, n):
            s += Q[i, q] * v[q]
        f = 2.0 * s / vv
        for q in range(k, n):
            Q[i, q] -= f * v[q]


@njit(cache=True)
def _null_space(M, tol):
    """Orthonormal columns spanning ``ker M`` (``(n, n - rank)``): Householder QR with column pivoting of ``M^T``.

    ``M^T P = Q R``; the rank ``r`` counts the ``|R_kk| > tol * max(|R_00|, 1)``, and the last
    ``n - r`` columns of ``Q`` span the orthogonal complement of ``M``'s row space.
    """
    m, n = M.shape
    R = _transpose(M)  # n x m
    Q = np.zeros((n, n))
    for i in range(n):
        Q[i, i] = 1.0
    norms = np.zeros(m)
    v = np.zeros(n)
    rank = 0
    first = 1.0
    for k in range(min(n, m)):
        for j in range(k, m):  # the columns' norms below row k
            s = 0.0
            for i in range(k, n):
                s += R[i, j] * R[i, j]
            norms[j] = s
        p = k  # the column of largest remaining norm (the first of equals)
        for j in range(k + 1, m):
            if norms[j] > norms[p]:
                p = j
        if p != k:
            for i in range(n):
                R[i, k], R[i, p] = R[i, p], R[i, k]
        alpha = np.sqrt(norms[p])
        if k == 0:
            first = max(alpha, 1.0)
        if not alpha > tol * first:
            break
        rank += 1
        if R[k, k] > 0.0:
            alpha = -alpha
        for i in range(n):
            v[i] = R[i, k] if i >= k else 0.0
        v[k] -= alpha
        _reflect(R, Q, v, k)
    out = np.empty((n, n - rank))
    for i in range(n):
        for j in range(n - rank):
            out[i, j] = Q[i, rank + j]
    return out


# ----------------------------------------------------------------------------- the public wrappers
def _mat(x) -> np.ndarray:
    a = np.ascontiguousarray(x, dtype=np.float64)
    return a.reshape(a.shape[0], -1) if a.ndim == 1 else a


def matmul(A, B) -> np.ndarray:
    """``A @ B`` with each entry summed over ``k`` in ascending order (a vector ``B`` is one column)."""
    Bm = _mat(B)
    out = _matmul(_mat(A), Bm)
    return out[:, 0] if np.ndim(B) == 1 else out


def solve(A, B) -> np.ndarray:
    """``A^-1 B`` (Gaussian elimination, partial pivoting); ``LinAlgError`` if ``A`` is singular."""
    out = _solve(_mat(A), _mat(B))
    if not np.all(np.isfinite(out)):
        raise np.linalg.LinAlgError("singular matrix")
    return out[:, 0] if np.ndim(B) == 1 else out


def balance(A) -> np.ndarray:
    """The powers of two ``d`` of a diagonal balancing ``D^-1 A D``, ``D = diag(d)`` (exact in floating point)."""
    return _balance(_mat(A))


def expm(A) -> np.ndarray:
    """``e^A``: balanced (exactly, by powers of two), then scaling and squaring with Pade (degree 3 to 13).

    With ``D`` the balancing, ``e^A = D e^(D^-1 A D) D^-1``: the balanced matrix has a smaller norm
    (fewer squarings) when its rows span decades, as a sampled EHA's do.
    """
    A = _mat(A)
    d = _balance(A)
    Ab = A / d[:, None] * d[None, :]
    E = _expm(np.ascontiguousarray(Ab), _THETA_ARRAY, _COEF, _FIRST)
    return E * d[:, None] / d[None, :]


def dare(A, B, Q, R, *, tol: float = 1e-14, maxit: int = 100) -> np.ndarray:
    """Stabilising ``X`` of ``X = A^T X A - A^T X B (R + B^T X B)^-1 B^T X A + Q`` (scipy's ``solve_discrete_are``).

    Structured doubling on ``G = B R^-1 B^T``, ``H = Q``; ``tol`` bounds the last step's change of
    every entry relative to ``sqrt(X_ii X_jj)``.  ``LinAlgError`` if it does not converge (no
    stabilising solution: an unstabilisable or undetectable pair).
    """
    A, B, Q, R = _mat(A), _mat(B), _mat(Q), _mat(R)
    G = _matmul(B, _solve(R, B.T.copy()))
    G = 0.5 * (G + G.T)
    X, its, rest = _dare(A, G, 0.5 * (Q + Q.T), float(tol), int(maxit))
    if its < 0 or not np.all(np.isfinite(X)) or not rest <= 1e-6 * (1.0 + _norm1(A)):
        raise np.linalg.LinAlgError("the Riccati equation's doubling did not converge (no stabilising solution)")
    return X


def noise_integral(A, W, T: float) -> np.ndarray:
    """``int_0^T e^(A s) W e^(A^T s) ds`` (the sampled process noise of ``x' = A x + w``, ``E w w^T = W``).

    Computed in balanced coordinates (``A -> D^-1 A D``, ``W -> D^-1 W D^-1``, exact by powers of two)
    by a 30-term series and doubling (:func:`_noise_integral`).
    """
    A, W = _mat(A), _mat(W)
    d = _balance(A)
    Ab = A / d[:, None] * d[None, :]
    Wb = W / d[:, None] / d[None, :]
    Q = _noise_integral(Ab, 0.5 * (Wb + Wb.T), float(T), 30)
    return Q * d[:, None] * d[None, :]


def null_space(M, tol: float) -> np.ndarray:
    """Orthonormal basis (columns) of ``ker M``; rank by ``tol`` relative to ``max(1, |largest row-space pivot|)``."""
    M = _mat(M)
    if M.shape[0] == 0:
        return np.eye(M.shape[1])
    return _null_space(M, float(tol))


def ipow(x: float, k: int) -> float:
    """``x**k`` for an integer ``k >= 0`` as ``((x * x) * x) ...`` (libm's ``pow``, whose last bit varies, is not used)."""
    if isinstance(k, bool) or int(k) != k or k < 0:
        raise ValueError(f"ipow: the exponent must be an integer >= 0, got {k!r}")
    out = 1.0
    for _ in range(int(k)):
        out *= float(x)
    return out
