r"""Compiled kernel of the weighted local linear fits at fixed queries (numba).

For every query ``q`` with neighbours ``j`` (rows ``X_j = [1, (s_j - s_q)^T]``, kernel weights
``K_j``, sample weights ``u_j``, scalar targets ``y_j``) it forms and solves the normal
equations of :mod:`~ocskills.learn.regression.lwr`,

.. math:: \Big(\sum_j K_j u_j X_j X_j^T + \lambda I\Big) c
          = \sum_j K_j u_j y_j X_j + \lambda [y_g(q); S_g^T],

in one pass over the neighbours (no ``(Q, k, d + 1)`` temporaries) and a Cholesky solve (the
factor and substitutions of :func:`~ocskills.control.dense_kernels.cholesky_lower` and
:func:`~ocskills.control.dense_kernels.cholesky_solve`) of the ``(d + 1) x (d + 1)`` system, the
matrix being positive definite for ``lambda > 0`` in exact arithmetic (a non-positive pivot in
floating point raises :class:`~ocskills.core.exceptions.SolverError`). It is the
same mathematics as :func:`~ocskills.learn.regression.lwr.solve_local_fits` with the sums in
another order, so the two agree to round-off (tested). The queries are solved in parallel
(``numba.prange``) on the threads that :func:`numba_threads` allows (numba's default: all
cores); each query's
arithmetic is the same on any number of threads. :func:`gather_dot` is the data part of
:func:`~ocskills.learn.regression.lwr_smoother.smooth`, ``sum_j c_qj y_{idx_qj}``.
"""

from __future__ import annotations

from collections.abc import Iterator
from contextlib import contextmanager

import numba
import numpy as np
from numba import prange

from ocskills.control.dense_kernels import cholesky_lower, cholesky_solve
from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.numba_cache import njit
from ocskills.core.types import BoolArray, FloatArray, IntArray


@contextmanager
def numba_threads(threads: int) -> Iterator[None]:
    """Run the block with the compiled kernels on ``threads`` threads (capped at the cores).

    Raises
    ------
    ConfigError
        If ``threads`` is not a positive integer.
    """
    if int(threads) != threads or threads < 1:
        raise ConfigError(f"threads must be a positive integer, got {threads!r}")
    before = numba.get_num_threads()
    numba.set_num_threads(min(int(threads), numba.config.NUMBA_NUM_THREADS))  # type: ignore[attr-defined]
    try:
        yield
    finally:
        numba.set_num_threads(before)


@njit(cache=True, nogil=True, parallel=True)
def _weighted_fits(
    idx: IntArray,
    kernel: FloatArray,
    rows: FloatArray,
    sample_weights: FloatArray,
    targets: FloatArray,
    prior_value: FloatArray,
    prior_slope: FloatArray,
    ridge: float,
) -> tuple[FloatArray, BoolArray]:  # pragma: no cover - compiled; tested through the wrapper
    n_q, k, d1 = rows.shape
    coef = np.empty((n_q, d1))
    ok = np.ones(n_q, dtype=np.bool_)
    order = np.arange(d1)
    for q in prange(n_q):  # pylint: disable=not-an-iterable
        G = np.empty((d1, d1))
        r = np.empty(d1)
        for a in range(d1):
            r[a] = ridge * (prior_value[q] if a == 0 else prior_slope[a - 1])
            for b in range(a + 1):
                G[a, b] = ridge if a == b else 0.0
        for j in range(k):
            i = idx[q, j]
            w = kernel[q, j] * sample_weights[i]
            if w == 0.0:
                continue
            wy = w * targets[i]
            for a in range(d1):
                xa = rows[q, j, a]
                r[a] += wy * xa
                wa = w * xa
                for b in range(a + 1):
                    G[a, b] += wa * rows[q, j, b]
        # G = L L^T in place (column j reads only G's columns >= j, which are not yet written;
        # the upper triangle it zeroes is never read), or not positive definite
        if not cholesky_lower(G, order, d1, G):
            ok[q] = False
            coef[q, :] = np.nan
            continue
        cholesky_solve(G, d1, r)
        for a in range(d1):
            coef[q, a] = r[a]
    return coef, ok


def weighted_local_fits(
    idx: IntArray,
    kernel: FloatArray,
    rows: FloatArray,
    sample_weights: FloatArray,
    targets: FloatArray,
    prior_value: FloatArray,
    prior_slope: FloatArray,
    ridge: float,
) -> tuple[FloatArray, FloatArray]:
    """Intercepts and slopes of the weighted local fits (module docstring), scalar targets.

    Parameters
    ----------
    idx : ndarray of int, shape (Q, k)
        Neighbour indices into the padded data (``N`` = padding).
    kernel : ndarray, shape (Q, k)
        Kernel weights ``K_j`` (0 for padding).
    rows : ndarray, shape (Q, k, d + 1)
        ``X_j`` in scaled coordinates.
    sample_weights, targets : ndarray, shape (N + 1,)
        ``u`` and ``y`` with a padding entry.
    prior_value : ndarray, shape (Q,)
        ``y_g(q)``.
    prior_slope : ndarray, shape (d,)
        ``S_g`` w.r.t. the scaled inputs.
    ridge : float
        ``lambda > 0``.

    Returns
    -------
    value : ndarray, shape (Q,)
        Predictions ``b``.
    slope : ndarray, shape (Q, d)
        Slopes w.r.t. the scaled inputs.

    Raises
    ------
    SolverError
        If a query's normal-equation matrix is not positive definite in floating point (a
        non-positive Cholesky pivot, ``dpotrf``'s ``info > 0``), as when ``lambda`` is lost to
        round-off beside huge weights; the numpy path raises the same error.
    """
    coef, ok = _weighted_fits(
        np.ascontiguousarray(idx, dtype=np.int64),
        np.ascontiguousarray(kernel, dtype=np.float64),
        np.ascontiguousarray(rows, dtype=np.float64),
        np.ascontiguousarray(sample_weights, dtype=np.float64),
        np.ascontiguousarray(targets, dtype=np.float64),
        np.ascontiguousarray(prior_value, dtype=np.float64),
        np.ascontiguousarray(prior_slope, dtype=np.float64),
        float(ridge),
    )
    if not np.all(ok):
        raise SolverError("LWR normal equations could not be solved")
    return coef[:, 0], coef[:, 1:]


@njit(cache=True, nogil=True, parallel=True)
def _gather_dot(
    idx: IntArray, coef: FloatArray, values: FloatArray
) -> FloatArray:  # pragma: no cover - compiled; tested through gather_dot
    n_q, k = idx.shape
    out = np.empty(n_q)
    for q in prange(n_q):  # pylint: disable=not-an-iterable
        s = 0.0
        for j in range(k):
            s += coef[q, j] * values[idx[q, j]]
        out[q] = s
    return out


def gather_dot(idx: IntArray, coef: FloatArray, values: FloatArray) -> FloatArray:
    """``sum_j coef_qj values_{idx_qj}`` per query (Q,); ``values`` (N + 1,) padded."""
    return _gather_dot(
        np.ascontiguousarray(idx, dtype=np.int64), np.ascontiguousarray(coef, dtype=np.float64),
        np.ascontiguousarray(values, dtype=np.float64),
    )
