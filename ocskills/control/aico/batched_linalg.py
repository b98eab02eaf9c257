"""Batched linear algebra of the Gaussian message passes (stacks of matrices over ``...``).

Every function accepts single matrices or stacks of them over leading axes; solves of singular
systems raise :class:`~ocskills.core.exceptions.SolverError` naming the system.
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import SolverError
from ocskills.core.types import FloatArray


def transpose(M: FloatArray) -> FloatArray:
    """``M^T`` of every matrix of a stack, shape (..., m, n) -> (..., n, m)."""
    return M.swapaxes(-1, -2)


def sym(M: FloatArray) -> FloatArray:
    """Symmetric part ``(M + M^T) / 2`` of every matrix of a stack (..., n, n)."""
    return 0.5 * (M + transpose(M))


def matvec(M: FloatArray, v: FloatArray) -> FloatArray:
    """``M v`` for stacks ``M`` (..., m, n) and ``v`` (..., n); returns (..., m)."""
    return (M @ v[..., None])[..., 0]


def solve(M: FloatArray, b: FloatArray, what: str) -> FloatArray:
    """``M^{-1} b`` for stacks ``M`` (..., n, n) and ``b`` (..., n, k).

    Raises
    ------
    SolverError
        If some ``M`` is singular; the message names it as ``what``.
    """
    try:
        return np.asarray(np.linalg.solve(M, b), dtype=np.float64)
    except np.linalg.LinAlgError as exc:
        raise SolverError(f"AICO: {what} is singular") from exc


def solve_vec(M: FloatArray, b: FloatArray, what: str) -> FloatArray:
    """``M^{-1} b`` for stacks ``M`` (..., n, n) and vectors ``b`` (..., n) (see :func:`solve`)."""
    return solve(M, b[..., None], what)[..., 0]
