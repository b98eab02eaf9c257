r"""Small dense linear algebra for the planners' compiled recursions (numba).

The iLQG backward pass, its box QP and AICO's message passes work on blocks of a few rows
(``n_x``, ``n_u`` up to a few tens), where a LAPACK call costs more in Python overhead than in
arithmetic. These kernels are the textbook algorithms LAPACK runs for such sizes, written as
loops that numba compiles:

- :func:`cholesky_lower`: ``M = L L^T`` column by column (the unblocked ``dpotf2``), on an index
  subset of ``M`` so that the free block ``H_ff`` of a box QP needs no copy;
- :func:`cholesky_solve`: ``L L^T x = b`` by forward and back substitution (``dpotrs``);
- :func:`lu_solve`: ``M X = B`` by Gaussian elimination with partial pivoting (``dgesv``);
- :func:`matmul`, :func:`matmul_tn`, :func:`matvec`, :func:`matvec_t`: ``X Y``, ``X^T Y``,
  ``X v``, ``X^T v`` into a given output, each sum in index order;
- :func:`symmetrize`: ``(X + X^T) / 2``;
- :func:`affine_rollout`: the recursion ``x_{t+1} = A_t x_t + a_t`` over a horizon.

Each reports failure the way LAPACK's ``info`` does (a non-positive pivot of the Cholesky
factor, an exactly zero pivot of the LU factorisation) instead of raising: the callers decide.
The sums run in index order, so results agree with LAPACK to round-off, not bit for bit.
"""

from __future__ import annotations

import math

import numpy as np

from ocskills.core.numba_cache import njit
from ocskills.core.types import FloatArray, IntArray


@njit(cache=True, nogil=True)
def cholesky_lower(M: FloatArray, idx: IntArray, n: int, L: FloatArray) -> bool:
    """Lower Cholesky factor of ``M[idx[:n]][:, idx[:n]]`` into ``L[:n, :n]``.

    Parameters
    ----------
    M : ndarray, shape (m, m)
        Symmetric matrix; only its lower triangle (in ``idx`` order) is read.
    idx : ndarray of int, shape (>= n,)
        Rows and columns of the block, in order.
    n : int
        Size of the block.
    L : ndarray, shape (>= n, >= n)
        Output; its upper triangle is set to zero. It may be ``M`` itself when ``idx[:n]`` is
        ``0, ..., n - 1`` (in place, as ``dpotrf``: column ``j`` reads only ``M``'s lower
        triangle in columns ``>= j``, not yet written).

    Returns
    -------
    bool
        Whether the block is positive definite (``dpotrf``'s ``info == 0``).
    """
    for j in range(n):
        s = M[idx[j], idx[j]]
        for c in range(j):
            s -= L[j, c] * L[j, c]
        if not s > 0.0:  # also NaN
            return False
        d = math.sqrt(s)
        L[j, j] = d
        for i in range(j + 1, n):
            s = M[idx[i], idx[j]]
            for c in range(j):
                s -= L[i, c] * L[j, c]
            L[i, j] = s / d
        for i in range(j):
            L[i, j] = 0.0
    return True


@njit(cache=True, nogil=True)
def cholesky_solve(L: FloatArray, n: int, b: FloatArray) -> None:
    """Overwrite ``b[:n]`` with ``(L L^T)^{-1} b`` for the factor ``L[:n, :n]`` (``dpotrs``)."""
    for i in range(n):  # L z = b
        s = b[i]
        for c in range(i):
            s -= L[i, c] * b[c]
        b[i] = s / L[i, i]
    for i in range(n - 1, -1, -1):  # L^T x = z
        s = b[i]
        for c in range(i + 1, n):
            s -= L[c, i] * b[c]
        b[i] = s / L[i, i]


@njit(cache=True, nogil=True)
def lu_solve(M: FloatArray, B: FloatArray) -> bool:
    """Overwrite ``B`` (n, k) with ``M^{-1} B`` by LU with partial pivoting (``dgesv``).

    ``M`` (n, n) is overwritten by its factors. Returns False, leaving ``B`` partly
    eliminated, if a pivot is exactly zero (``dgesv``'s ``info > 0``: ``M`` singular).
    """
    n, k = B.shape
    for j in range(n):
        p = j
        big = abs(M[j, j])
        for i in range(j + 1, n):
            if abs(M[i, j]) > big:
                big = abs(M[i, j])
                p = i
        if M[p, j] == 0.0:
            return False
        if p != j:
            for c in range(n):
                M[j, c], M[p, c] = M[p, c], M[j, c]
            for c in range(k):
                B[j, c], B[p, c] = B[p, c], B[j, c]
        inv = 1.0 / M[j, j]
        for i in range(j + 1, n):
            f = M[i, j] * inv
            M[i, j] = f
            for c in range(j + 1, n):
                M[i, c] -= f * M[j, c]
            for c in range(k):
                B[i, c] -= f * B[j, c]
    for c in range(k):  # U X = B
        for i in range(n - 1, -1, -1):
            s = B[i, c]
            for q in range(i + 1, n):
                s -= M[i, q] * B[q, c]
            B[i, c] = s / M[i, i]
    return True


@njit(cache=True, nogil=True)
def matmul(X: FloatArray, Y: FloatArray, out: FloatArray) -> None:
    """``out = X Y``."""
    n, m = X.shape
    p = Y.shape[1]
    for i in range(n):
        for j in range(p):
            s = 0.0
            for c in range(m):
                s += X[i, c] * Y[c, j]
            out[i, j] = s


@njit(cache=True, nogil=True)
def matmul_tn(X: FloatArray, Y: FloatArray, out: FloatArray) -> None:
    """``out = X^T Y``."""
    m, n = X.shape
    p = Y.shape[1]
    for i in range(n):
        for j in range(p):
            s = 0.0
            for c in range(m):
                s += X[c, i] * Y[c, j]
            out[i, j] = s


@njit(cache=True, nogil=True)
def matvec(X: FloatArray, v: FloatArray, out: FloatArray) -> None:
    """``out = X v``."""
    n, m = X.shape
    for i in range(n):
        s = 0.0
        for c in range(m):
            s += X[i, c] * v[c]
        out[i] = s


@njit(cache=True, nogil=True)
def matvec_t(X: FloatArray, v: FloatArray, out: FloatArray) -> None:
    """``out = X^T v``."""
    m, n = X.shape
    for i in range(n):
        s = 0.0
        for c in range(m):
            s += X[c, i] * v[c]
        out[i] = s


@njit(cache=True, nogil=True)
def symmetrize(X: FloatArray, out: FloatArray) -> None:
    """``out = (X + X^T) / 2``."""
    n = X.shape[0]
    for i in range(n):
        for j in range(n):
            out[i, j] = 0.5 * (X[i, j] + X[j, i])


@njit(cache=True, nogil=True)
def affine_rollout(A: FloatArray, a: FloatArray, X: FloatArray) -> None:
    """``X[t + 1] = A_t X[t] + a_t`` for ``t = 0 .. T-1`` from the given ``X[0]``.

    ``A`` (T, n, n), ``a`` (T, n), ``X`` (T + 1, n); non-finite states propagate.
    """
    n = a.shape[1]
    for t in range(a.shape[0]):
        for i in range(n):
            s = 0.0
            for c in range(n):
                s += A[t, i, c] * X[t, c]
            X[t + 1, i] = s + a[t, i]


def identity_index(n: int) -> IntArray:
    """``[0, 1, ..., n - 1]``: the index of a whole matrix for :func:`cholesky_lower`."""
    return np.arange(n, dtype=np.int64)
