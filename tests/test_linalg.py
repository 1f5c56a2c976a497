"""dobtsmc.linalg: the design's linear algebra in a fixed order of operations.

- values against independent implementations: numpy's ``@`` and ``solve``, scipy's ``expm``,
  ``solve_discrete_are`` and ``null_space``, a quadrature of the process-noise integral, on random
  well-conditioned problems (where those libraries are accurate to about 1e-15);
- bits against itself: every compiled function gives the same bits as its own source run by the
  Python interpreter (``py_func``, IEEE double arithmetic one operation at a time), so the compiled
  code neither reorders nor fuses operations (no FMA, no vectorised sums): what it computes is
  what the source says, on any CPU numba compiles for (tests/sim/test_cpu_independence.py checks the
  records across CPUs);
- the balancing is exact: powers of two.
"""

import numpy as np
import pytest

from dobtsmc import linalg as la

RNG = np.random.default_rng(20240611)
COMPILED = [name for name in vars(la) if name.startswith("_") and hasattr(getattr(la, name), "py_func")]


def _random(n, m=None, scale=1.0):
    return scale * RNG.standard_normal((n, n if m is None else m)) / np.sqrt(n)


def test_matmul_and_solve_against_numpy():
    for n in (1, 3, 7, 14):
        A, B = _random(n), _random(n, 3)
        np.testing.assert_allclose(la.matmul(A, B), A @ B, rtol=1e-13, atol=1e-15)
        A = A + 3.0 * np.eye(n)  # well conditioned
        np.testing.assert_allclose(la.solve(A, B), np.linalg.solve(A, B), rtol=1e-12, atol=1e-14)
        np.testing.assert_allclose(la.matmul(A, B[:, 0]), A @ B[:, 0], rtol=1e-13, atol=1e-15)  # a vector
    with pytest.raises(np.linalg.LinAlgError):
        la.solve(np.zeros((2, 2)), np.eye(2))


@pytest.mark.parametrize("scale", [1e-4, 0.05, 0.5, 2.0, 8.0, 40.0])
def test_expm_against_scipy(scale):
    from scipy.linalg import expm

    for n in (2, 5, 9):
        A = _random(n, scale=scale)
        ref = expm(A)
        assert np.linalg.norm(la.expm(A) - ref) <= 1e-12 * np.linalg.norm(ref)


def test_expm_of_a_badly_scaled_block_keeps_relative_accuracy():
    # the zero-order hold of an EHA-like chain: rows spanning eleven decades; entrywise against scipy
    from scipy.linalg import expm

    A = np.array([[0.0, 1.0, 0.0, 0.0], [0.0, 0.0, 1.0, 0.0], [0.0, -8e5, -300.0, 9e3], [0.0, 0.0, 0.0, 0.0]]) * 1e-3
    mine, ref = la.expm(A), expm(A)
    assert np.array_equal(mine[:, 0], [1.0, 0.0, 0.0, 0.0]) and np.array_equal(mine[3], [0.0, 0.0, 0.0, 1.0])
    np.testing.assert_allclose(mine[:3, 1:], ref[:3, 1:], rtol=1e-12)  # the block that is not exact


def test_noise_integral_against_van_loan_and_quadrature():
    from scipy.linalg import expm

    n, T = 4, 0.3
    A = _random(n, scale=2.0)
    Gm = _random(n, 2)
    W = Gm @ Gm.T
    van = np.block([[-A, W], [np.zeros((n, n)), A.T]]) * T
    F = expm(van)
    ref = F[n:, n:].T @ F[:n, n:]
    Q = la.noise_integral(A, W, T)
    np.testing.assert_allclose(Q, 0.5 * (ref + ref.T), rtol=1e-12, atol=1e-14 * np.abs(ref).max())
    assert np.array_equal(Q, Q.T)
    s = np.linspace(0.0, T, 4001)
    vals = np.array([expm(A * si) @ W @ expm(A.T * si) for si in s])
    np.testing.assert_allclose(Q, np.trapezoid(vals, s, axis=0), rtol=1e-6, atol=1e-9)


def _scaled_error(X, ref):
    """``max |X_ij - ref_ij| / sqrt(ref_ii ref_jj)``: entrywise, independent of a diagonal scaling of the states."""
    d = np.sqrt(np.abs(np.diag(ref)))
    return float(np.max(np.abs(X - ref) / np.outer(d, d)))


@pytest.mark.parametrize("seed", range(6))
def test_dare_against_scipy(seed):
    from scipy.linalg import solve_discrete_are

    rng = np.random.default_rng(seed)
    n, m = 2 + seed % 4, 1 + seed % 2
    A = rng.standard_normal((n, n)) / np.sqrt(n) * (0.6 + 0.15 * seed)  # some unstable, all stabilisable
    B = rng.standard_normal((n, m))
    Gq = rng.standard_normal((n, n))
    Q, R = Gq @ Gq.T + 1e-3 * np.eye(n), np.diag(rng.uniform(0.5, 2.0, m))
    X = la.dare(A, B, Q, R)
    assert _scaled_error(X, solve_discrete_are(A, B, Q, R)) <= 1e-12
    assert np.array_equal(X, X.T)
    K = np.linalg.solve(R + B.T @ X @ B, B.T @ X @ A)
    assert np.max(np.abs(np.linalg.eigvals(A - B @ K))) < 1.0  # the stabilising solution


def test_dare_without_a_stabilising_solution_is_an_error():
    # an unstable mode the input cannot reach: no stabilising solution
    A, B = np.diag([2.0, 0.5]), np.array([[0.0], [1.0]])
    with pytest.raises(np.linalg.LinAlgError, match="did not converge"):
        la.dare(A, B, np.eye(2), np.eye(1))


def test_null_space_against_scipy():
    from scipy.linalg import null_space

    for rows, cols, rank in ((1, 4, 1), (2, 5, 2), (3, 6, 2), (4, 4, 3), (5, 3, 3)):
        M = RNG.standard_normal((rows, rank)) @ RNG.standard_normal((rank, cols))
        V, ref = la.null_space(M, 1e-9), null_space(M, rcond=1e-9)
        assert V.shape == ref.shape
        np.testing.assert_allclose(V.T @ V, np.eye(V.shape[1]), atol=1e-14)
        np.testing.assert_allclose(V @ V.T, ref @ ref.T, atol=1e-12)  # the same subspace
    assert la.null_space(np.zeros((0, 3)), 1e-9).shape == (3, 3)
    assert la.null_space(np.zeros((2, 3)), 1e-9).shape == (3, 3)


def test_balance_is_by_powers_of_two():
    A = np.array([[1.0, 1e6, 0.0], [1e-6, 2.0, 1e3], [0.0, 1e-3, 3.0]])
    d = la.balance(A)
    mant, _ = np.frexp(d)
    assert np.all(mant == 0.5)
    Ab = A / d[:, None] * d[None, :]
    assert np.abs(Ab).max() < 1e3 and np.array_equal(np.diag(Ab), np.diag(A))
    assert np.array_equal(Ab / d[None, :] * d[:, None], A)  # undone exactly


def test_ipow_is_repeated_multiplication():
    assert la.ipow(3.0, 0) == 1.0 and la.ipow(3.0, 5) == 243.0
    assert la.ipow(16.0, 10) == 16.0**10  # exact in double
    w = 18.0 * 1.1
    assert la.ipow(w, 10) == w * w * w * w * w * w * w * w * w * w
    with pytest.raises(ValueError):
        la.ipow(2.0, -1)


def _everything():
    """One result of every public function on fixed inputs (every compiled function runs)."""
    A = _random(5, scale=3.0)
    W = _random(5, 2)
    W = W @ W.T
    B, R = _random(5, 2), np.diag([1.0, 2.0])
    return [
        la.matmul(A, B),
        la.solve(A + 4 * np.eye(5), B),
        la.balance(A * [[1e3], [1], [1e-3], [1], [1]]),
        la.expm(A),
        la.expm(A * 1e-3),
        la.noise_integral(A, W, 0.2),
        la.dare(A * 0.5, B, W + np.eye(5), R),
        la.null_space(B.T @ np.eye(5)[:, [0, 0, 1, 2, 3]].T[:4].T, 1e-9),
    ]


def test_compiled_functions_give_the_bits_of_their_source(monkeypatch):
    assert {"_matmul", "_solve", "_expm", "_pade", "_dare", "_noise_integral", "_null_space"} <= set(COMPILED)
    state = RNG.bit_generator.state
    compiled = _everything()
    for name in COMPILED:
        monkeypatch.setattr(la, name, getattr(la, name).py_func)
    RNG.bit_generator.state = state
    interpreted = _everything()
    for a, b in zip(compiled, interpreted):
        assert a.shape == b.shape and np.array_equal(a, b)
