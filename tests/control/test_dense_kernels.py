"""The compiled small dense linear algebra against numpy / LAPACK."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.dense_kernels import (
    affine_rollout,
    cholesky_lower,
    cholesky_solve,
    identity_index,
    lu_solve,
    matmul,
    matmul_tn,
    matvec,
    matvec_t,
    symmetrize,
)


@pytest.mark.parametrize("seed", range(5))
def test_cholesky_of_a_block_factors_it_and_solves(seed: int) -> None:
    rng = np.random.default_rng(seed)
    n = 6
    M = rng.standard_normal((n, n))
    H = M @ M.T + 0.1 * np.eye(n)
    idx = np.array([4, 0, 2], dtype=np.int64)  # a block in permuted order
    L = np.full((n, n), np.nan)
    assert cholesky_lower(H, idx, 3, L)
    block = H[np.ix_(idx, idx)]
    # round-off of O(1) entries of a well-conditioned factor: 1e-13
    np.testing.assert_allclose(L[:3, :3], np.linalg.cholesky(block), rtol=0.0, atol=1e-13)
    b = rng.standard_normal(n)
    x = b.copy()
    cholesky_solve(L, 3, x)
    np.testing.assert_allclose(x[:3], np.linalg.solve(block, b[:3]), rtol=1e-12, atol=1e-13)
    assert np.array_equal(x[3:], b[3:])  # only the block's entries are touched


def test_cholesky_reports_an_indefinite_or_nan_matrix() -> None:
    H = np.diag([1.0, -1e-12, 2.0])
    L = np.zeros((3, 3))
    assert not cholesky_lower(H, identity_index(3), 3, L)
    assert cholesky_lower(H, np.array([0, 2], dtype=np.int64), 2, L)  # the PD block is fine
    assert not cholesky_lower(np.full((2, 2), np.nan), identity_index(2), 2, L)


@pytest.mark.parametrize("seed", range(5))
def test_lu_solve_with_pivoting(seed: int) -> None:
    rng = np.random.default_rng(seed)
    M = rng.standard_normal((5, 5))
    M[0, 0] = 0.0  # needs a row exchange
    B = rng.standard_normal((5, 3))
    X = B.copy()
    assert lu_solve(M.copy(), X)
    # residual of a random (condition ~1e2) system: 1e-12 relative
    np.testing.assert_allclose(M @ X, B, rtol=0.0, atol=1e-12 * np.abs(B).max())


def test_lu_solve_reports_a_singular_matrix() -> None:
    M = np.array([[1.0, 2.0], [2.0, 4.0]])
    assert not lu_solve(M, np.ones((2, 1)))


def test_small_products_equal_numpy() -> None:
    """matmul, matmul_tn, matvec, matvec_t, symmetrize (seed 7; round-off of O(1) sums: 1e-13)."""
    rng = np.random.default_rng(7)
    X, Y, Z = rng.standard_normal((4, 3)), rng.standard_normal((3, 5)), rng.standard_normal((4, 5))
    v, w = rng.standard_normal(3), rng.standard_normal(4)
    out = np.empty((4, 5))
    matmul(X, Y, out)
    np.testing.assert_allclose(out, X @ Y, rtol=0.0, atol=1e-13)
    out_tn = np.empty((3, 5))
    matmul_tn(X, Z, out_tn)
    np.testing.assert_allclose(out_tn, X.T @ Z, rtol=0.0, atol=1e-13)
    xv, xw = np.empty(4), np.empty(3)
    matvec(X, v, xv)
    matvec_t(X, w, xw)
    np.testing.assert_allclose(xv, X @ v, rtol=0.0, atol=1e-13)
    np.testing.assert_allclose(xw, X.T @ w, rtol=0.0, atol=1e-13)
    S = np.empty((4, 4))
    M = rng.standard_normal((4, 4))
    symmetrize(M, S)
    assert np.array_equal(S, S.T) and np.array_equal(S, 0.5 * (M + M.T))


def test_affine_rollout_equals_the_numpy_recursion() -> None:
    """x_{t+1} = A_t x_t + a_t over 100 contracting steps (seed 8, 1e-12 relative)."""
    rng = np.random.default_rng(8)
    T, n = 100, 5
    A = 0.9 * np.eye(n) + 0.05 * rng.standard_normal((T, n, n))
    a = rng.standard_normal((T, n))
    X = np.empty((T + 1, n))
    X[0] = rng.standard_normal(n)
    ref = X.copy()
    affine_rollout(A, a, X)
    for t in range(T):
        ref[t + 1] = A[t] @ ref[t] + a[t]
    np.testing.assert_allclose(X, ref, rtol=1e-12, atol=1e-12)
    X[0, 2] = np.nan  # a non-finite state propagates, as numpy's does
    affine_rollout(A, a, X)
    assert np.isnan(X[1:]).any(axis=1).all()
