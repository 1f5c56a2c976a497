"""Finite-time nonlinear disturbance observer (eq. 15; any order, eqs. 34-35).

The observer is Levant's robust exact differentiator with added linear terms.
For one channel ``i`` of ``x_i' = x_{i+1} + d_i`` with ``N`` observer states

    z_1' = v_1 + x_{i+1},  v_1 = phi_1(z_1 - x_i) + z_2          (eq. 34)
    z_j' = v_j,            v_j = phi_j(z_j - v_{j-1}) + z_{j+1}
    z_N' = phi_N(z_N - v_{N-1})
    phi_j(s) = -lambda_j L^(1/(N-j+1)) |s|^((N-j)/(N-j+1)) sgn(s) - mu_j s   (eq. 35)

so that ``z_1 -> x_i``, ``z_2 -> d_i``, ``z_{j} -> d_i^{(j-2)}``.  With ``N = 3`` this is
eq. 15 exactly; the paper's nth-order controller uses ``N = n + 1`` (eq. 34).
Fed with ``x_{i+1} = 0`` it is a standalone differentiator: ``z_j -> f^{(j-1)}``.
"""

from __future__ import annotations


import numpy as np
from numba import njit

from .._math import sgn, spow
from ..controllers.tuning import observer_gain

__all__ = ["dob_coefficients", "dob_v1", "chain_deriv", "dob_deriv", "differentiate"]


def dob_coefficients(L, lam, mu) -> tuple:
    """Precompute ``k_j = lambda_j L^(1/(N-j+1))`` and exponents of eq. 35.

    Parameters
    ----------
    L : float
        Lipschitz constant (> 0) of the highest estimated derivative (Assumption 2).
    lam, mu : sequence of float
        ``lambda_1..lambda_N`` and ``mu_1..mu_N`` (all > 0), ``N >= 2``.

    Returns
    -------
    k, e, mu : ndarray
        Gains, exponents ``(N-j)/(N-j+1)`` and linear gains, each of length ``N``
        (the kernel computes the exponents from ``N`` itself).
    """
    lam = np.asarray(lam, dtype=np.float64)
    mu = np.asarray(mu, dtype=np.float64)
    N = lam.size
    if N < 2 or mu.size != N:
        raise ValueError(f"lambda and mu must have the same length >= 2, got {lam.size} and {mu.size}")
    j = np.arange(1, N + 1)
    # eq. (35), controllers/tuning.observer_gain (math.pow per gain): numpy's power on arrays uses SVML on AVX-512 CPUs, whose last bits differ from libm's
    k = np.array([observer_gain(float(lam[jj - 1]), float(L), N, jj) for jj in range(1, N + 1)])
    e = (N - j) / (N - j + 1.0)  # eq. (35); last exponent 0 -> sgn
    return k, e.astype(np.float64), mu.copy()


@njit(cache=True, forceinline=True)
def dob_v1(z, base, N, xi, pc, ok, om) -> float:
    """``v_1 = phi_1(z_1 - x_i) + z_2`` of eq. (34)-(35): the estimate of ``x_i' - x_{i+1}``."""
    s = z[base] - xi
    return -pc[ok] * spow(s, (N - 1) / N) - pc[om] * s + z[base + 1]  # v_1, eq. (35)


@njit(cache=True, forceinline=True)
def chain_deriv(z, base, N, y, level, known, pc, ok, om, dz, dbase) -> float:
    """The observer of eqs. (34)-(35) with its known input entering at line ``level``, in place.

    ``z[base:base+N]`` are the observer states, ``y`` the measured signal and ``known`` the
    known part of the rate of line ``level`` (0-based):

        z_j' = v_j (+ known if j = level),  v_j = phi_j(z_j - v_{j-1}) + z_{j+1},  v_0 = phi_1(z_1 - y) + z_2

    ``level = 0`` is the DOB of one channel (eqs. 15, 34: ``known = x_{i+1}``).  On the
    output chain ``y = x_1`` of an nth-order plant, ``level = n - 1`` and ``known = f + g u``
    make ``z_1..z_n`` estimate ``y, y', .., y^{(n-1)}`` and ``z_{n+1}, ..`` the lumped
    disturbance and its derivatives (the disturbance-state observer of Sec. 5's future
    work, same family).  ``pc[ok + j]`` holds ``k_j = lambda_j L^(1/(N-j+1))`` and ``pc[om + j]``
    ``mu_j`` of :func:`dob_coefficients`; the exponents ``(N-j)/(N-j+1)`` of eq. (35)
    follow from ``N`` (a compile-time constant in a kernel, so 1/2 becomes a square root).
    The rates go to ``dz[dbase:dbase+N]``.  Returns ``v_1`` (the estimate of ``y' - known``
    for ``level = 0``).
    """
    vprev = dob_v1(z, base, N, y, pc, ok, om)
    dz[dbase] = vprev
    if level == 0:
        dz[dbase] = vprev + known  # eq. (34), first line
    v1 = vprev
    for j in range(1, N - 1):
        s = z[base + j] - vprev
        vj = -pc[ok + j] * spow(s, (N - 1 - j) / (N - j)) - pc[om + j] * s + z[base + j + 1]  # v_j, eq. (35)
        dz[dbase + j] = vj
        if j == level:
            dz[dbase + j] = vj + known
        vprev = vj
    s = z[base + N - 1] - vprev
    dz[dbase + N - 1] = -pc[ok + N - 1] * sgn(s) - pc[om + N - 1] * s  # phi_N: exponent 0
    return v1


@njit(cache=True, forceinline=True)
def dob_deriv(z, base, N, xi, xnext, pc, ok, om, dz) -> float:
    """Right-hand side of one observer channel (eqs. 15 / 34-35), in place.

    ``z[base:base+N]`` are the observer states, ``xi`` the measured ``x_i``,
    ``xnext`` the measured ``x_{i+1}`` (0 for a plain differentiator); see
    :func:`chain_deriv` (``level = 0``).  Returns ``v_1`` (the estimate of ``x_i' - x_{i+1}``).
    """
    return chain_deriv(z, base, N, xi, 0, xnext, pc, ok, om, dz, base)


@njit(cache=True)
def _differentiate(f, dt, nsub, coef, z0):
    N = z0.size
    n = f.size
    out = np.empty((n, N))
    z = z0.copy()
    k1 = np.empty(N)
    k2 = np.empty(N)
    k3 = np.empty(N)
    k4 = np.empty(N)
    zt = np.empty(N)
    h = dt / nsub
    for i in range(n):
        out[i, :] = z
        if i == n - 1:
            break
        for _ in range(nsub):  # signal held over the sample (ZOH)
            dob_deriv(z, 0, N, f[i], 0.0, coef, 0, N, k1)
            for j in range(N):
                zt[j] = z[j] + 0.5 * h * k1[j]
            dob_deriv(zt, 0, N, f[i], 0.0, coef, 0, N, k2)
            for j in range(N):
                zt[j] = z[j] + 0.5 * h * k2[j]
            dob_deriv(zt, 0, N, f[i], 0.0, coef, 0, N, k3)
            for j in range(N):
                zt[j] = z[j] + h * k3[j]
            dob_deriv(zt, 0, N, f[i], 0.0, coef, 0, N, k4)
            for j in range(N):
                z[j] += h / 6.0 * (k1[j] + 2.0 * k2[j] + 2.0 * k3[j] + k4[j])
    return out


def differentiate(samples, dt, *, L, lam, mu, z0=None, substeps=1) -> np.ndarray:
    """Run the observer as a robust exact differentiator over a sampled signal.

    Parameters
    ----------
    samples : array_like
        Signal values at ``t_k = k dt``; held between samples.
    dt : float
        Sampling step (> 0).
    L, lam, mu
        Observer parameters as in :func:`dob_coefficients`; ``N = len(lam)``.
    z0 : array_like, optional
        Initial observer state (default: ``[f(0), 0, ..., 0]``, Remark 4).
    substeps : int
        RK4 substeps per sample.

    Returns
    -------
    ndarray, shape (len(samples), N)
        Column ``j`` estimates the ``j``-th derivative of the signal.

    Examples
    --------
    >>> import numpy as np
    >>> t = np.arange(0, 5, 1e-3)
    >>> z = differentiate(np.sin(t), 1e-3, L=2.0, lam=[6, 11, 6], mu=[1, 1, 1])
    >>> bool(abs(z[-1, 1] - np.cos(t[-1])) < 2e-3)   # z[:, 1] estimates the derivative cos(t)
    True
    """
    f = np.ascontiguousarray(samples, dtype=np.float64)
    if not dt > 0:
        raise ValueError(f"dt = {dt!r}: must be > 0")
    k, e, m = dob_coefficients(L, lam, mu)
    if z0 is None:
        z0 = np.zeros(k.size)
        z0[0] = f[0]
    return _differentiate(f, float(dt), int(substeps), np.concatenate([k, m]), np.asarray(z0, dtype=np.float64))
