r"""Locally weighted regression with an explicit (sparse) kernel matrix, for any state kernel.

Given kernel weights ``W`` (Q, N) between queries ``x_q`` and data inputs ``x_i`` and sample
weights ``u_i`` (the advantage weighting of LAWER), the local linear fit at query ``q`` solves

.. math:: \beta_q = \arg\min_\beta \sum_i W_{qi} u_i (y_i - \phi_i^T \beta)^2
          + \rho\, S_q\, |\beta_{1:}|^2, \qquad \phi_i = [1, (x_i - c) / h],

(``S_q = sum_i W_qi u_i``, ``c`` the data mean, ``h`` a per-input scale, ``rho`` a small ridge on
the slopes only, so a query with a single neighbor gets that neighbor's value) and predicts
``phi_q^T beta_q``. All queries are solved at once from sparse products ``W (u phi phi^T)``.
The Gaussian kernel ``w_i(x) = exp(-(x_i - x)^T D (x_i - x))`` is built as a sparse matrix with
its entries below ``cutoff`` dropped (:func:`gaussian_kernel_matrix`); the tree kernel of
eq. (7.5) is :mod:`~ocskills.learn.regression.tree_kernel`.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy import sparse
from scipy.spatial import cKDTree

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

#: Ridge ``rho`` on the local slopes (relative to the local weight sum).
KERNEL_RIDGE = 1e-3
#: Kernel entries below this are dropped from the sparse Gaussian kernel.
GAUSS_CUTOFF = 1e-3


class KernelFit(NamedTuple):
    """Predictions (Q, m) and total weights ``S_q`` (Q,) of :func:`kernel_lwr`."""

    value: FloatArray
    total: FloatArray


def gaussian_kernel_matrix(
    a: FloatArray, b: FloatArray, metric: ArrayLike, cutoff: float = GAUSS_CUTOFF
) -> sparse.csr_matrix:
    """``exp(-(a_q - b_i)^T D (a_q - b_i))`` as a sparse (Q, N) matrix, entries >= ``cutoff``.

    Parameters
    ----------
    a : ndarray, shape (Q, n)
        Queries.
    b : ndarray, shape (N, n)
        Data inputs.
    metric : array_like, shape (n,)
        Diagonal of ``D`` (> 0), e.g. ``(30, 3)`` for the pendulum.
    cutoff : float
        Smallest kept entry, in (0, 1).
    """
    d = check_array("metric", metric, (None,))
    if np.any(d <= 0) or not 0.0 < cutoff < 1.0:
        raise ConfigError(f"need a metric > 0 and 0 < cutoff < 1, got {d.tolist()}, {cutoff}")
    qa = check_array("queries", a, (None, d.shape[0])) * np.sqrt(d)
    qb = check_array("inputs", b, (None, d.shape[0])) * np.sqrt(d)
    radius = float(np.sqrt(-np.log(cutoff)))
    dist = cKDTree(qa).sparse_distance_matrix(cKDTree(qb), radius, output_type="coo_matrix")
    w = sparse.coo_matrix((np.exp(-dist.data**2), (dist.row, dist.col)), shape=dist.shape)
    return sparse.csr_matrix(w)


class LwrData(NamedTuple):
    """The query-independent part of :func:`kernel_lwr` for ``N`` data (:func:`lwr_data`).

    Attributes
    ----------
    center, scale : ndarray, shape (n,)
        ``c`` and ``h`` of the features.
    outer : ndarray, shape (N, (n + 1)^2)
        ``u_i phi_i phi_i^T``, flattened.
    moments : ndarray, shape (N, (n + 1) m)
        ``u_i phi_i y_i^T``, flattened.
    n_targets : int
        ``m``.
    """

    center: FloatArray
    scale: FloatArray
    outer: FloatArray
    moments: FloatArray
    n_targets: int


def lwr_data(
    inputs: FloatArray,
    targets: FloatArray,
    sample_weight: FloatArray | None = None,
    scale: FloatArray | None = None,
) -> LwrData:
    """The per-sample terms of :func:`kernel_lwr` (arguments as there), reusable over queries.

    Raises
    ------
    ShapeError, NonFiniteError
        Malformed inputs, targets or sample weights.
    """
    x = check_array("inputs", inputs, (None, None))
    n_data, n = x.shape
    y = check_array("targets", targets, (n_data, None))
    u = np.ones(n_data) if sample_weight is None else check_array(
        "sample_weight", sample_weight, (n_data,))
    center = x.mean(axis=0) if n_data else np.zeros(n)
    if scale is None:
        sd = x.std(axis=0) if n_data else np.ones(n)
        scale = np.where(sd > 0, sd, 1.0)
    phi = np.hstack([np.ones((n_data, 1)), (x - center) / scale])
    outer = (u[:, None, None] * phi[:, :, None] * phi[:, None, :]).reshape(n_data, (n + 1) ** 2)
    moments = (u[:, None, None] * phi[:, :, None] * y[:, None, :]).reshape(
        n_data, (n + 1) * y.shape[1])
    return LwrData(center, np.asarray(scale), outer, moments, y.shape[1])


def lwr_at(data: LwrData, weights: sparse.spmatrix, queries: FloatArray,
           ridge: float = KERNEL_RIDGE) -> KernelFit:
    """The local linear fits of :func:`kernel_lwr` at ``queries`` (Q, n) from :func:`lwr_data`.

    Raises
    ------
    ShapeError, NonFiniteError
        Malformed queries or weights of another shape than (Q, N).
    """
    n = data.center.shape[0]
    n_data = data.outer.shape[0]
    xq = check_array("queries", queries, (None, n))
    if weights.shape != (xq.shape[0], n_data):
        raise ShapeError("kernel weights", (xq.shape[0], n_data), weights.shape)
    phi_q = np.hstack([np.ones((xq.shape[0], 1)), (xq - data.center) / data.scale])
    w = sparse.csr_matrix(weights)
    a = np.asarray(w @ data.outer).reshape(-1, n + 1, n + 1)
    rhs = np.asarray(w @ data.moments)
    total = a[:, 0, 0].copy()
    reg = np.diag(np.r_[0.0, np.ones(n)])
    a += (ridge * total + 1e-12)[:, None, None] * reg[None]
    a[:, 0, 0] += np.where(total > 0, 0.0, 1.0)  # empty rows: solvable, value 0
    beta = np.linalg.solve(a, rhs.reshape(-1, n + 1, data.n_targets))
    value = np.einsum("qk,qkm->qm", phi_q, beta)
    return KernelFit(np.where(total[:, None] > 0, value, 0.0), total)


def kernel_lwr(
    weights: sparse.spmatrix,
    inputs: FloatArray,
    targets: FloatArray,
    queries: FloatArray,
    sample_weight: FloatArray | None = None,
    scale: FloatArray | None = None,
    ridge: float = KERNEL_RIDGE,
) -> KernelFit:
    """The local linear fits of the module docstring at all queries.

    ``lwr_at(lwr_data(inputs, targets, sample_weight, scale), weights, queries, ridge)``: for
    many query sets on the same data, keep the :func:`lwr_data` and call :func:`lwr_at`.

    Parameters
    ----------
    weights : sparse matrix, shape (Q, N)
        Kernel ``W_qi``.
    inputs : ndarray, shape (N, n)
        ``x_i``.
    targets : ndarray, shape (N, m)
        ``y_i``.
    queries : ndarray, shape (Q, n)
        ``x_q``.
    sample_weight : ndarray, shape (N,), optional
        ``u_i >= 0`` (default 1).
    scale : ndarray, shape (n,), optional
        ``h`` (default the inputs' standard deviations, 1 where constant).
    ridge : float
        ``rho >= 0``.

    Returns
    -------
    KernelFit
        Where ``S_q = 0`` the value is 0 (callers substitute their own fallback).
    """
    return lwr_at(lwr_data(inputs, targets, sample_weight, scale), weights, queries, ridge)


def kernel_mean(
    weights: sparse.spmatrix,
    values: FloatArray,
    sample_weight: FloatArray,
    prior_value: FloatArray,
    prior_weight: float,
) -> FloatArray:
    """``(alpha_0 p + sum_i W_qi u_i y_i) / (alpha_0 + sum_i W_qi u_i)``, (Q, m).

    The variance of eq. (4.17) with ``y_i`` the squared residuals and ``p = sigma_init^2``;
    where the total weight is 0 the prior ``p``.
    """
    w = sparse.csr_matrix(weights)
    total = prior_weight + np.asarray(w @ sample_weight).reshape(-1)
    num = prior_weight * np.asarray(prior_value)[None, :] + np.asarray(
        w @ (sample_weight[:, None] * values))
    safe = np.where(total > 0, total, 1.0)
    return np.asarray(np.where(total[:, None] > 0, num / safe[:, None],
                               np.broadcast_to(prior_value, num.shape)))


def local_max(weights: sparse.spmatrix, values: FloatArray, threshold: float) -> FloatArray:
    """``max_{i | W_qi > threshold} y_i`` per row (Q,); ``max_i y_i`` where no entry passes."""
    w = sparse.csr_matrix(weights)
    v = np.asarray(values, dtype=np.float64)
    data = np.where(w.data > threshold, v[w.indices], -np.inf)
    out = np.full(w.shape[0], -np.inf)
    nonempty = np.flatnonzero(np.diff(w.indptr) > 0)
    if nonempty.size:
        out[nonempty] = np.maximum.reduceat(data, w.indptr[nonempty])
    return np.asarray(np.where(np.isfinite(out), out, v.max() if v.size else 0.0))
