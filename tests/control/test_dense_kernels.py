"""The compiled small dense linear algebra against numpy / LAPACK."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.dense_kernels import cholesky_lower, cholesky_solve, identity_index, lu_solve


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
