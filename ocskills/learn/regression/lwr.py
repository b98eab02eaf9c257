r"""Locally weighted regression (LWR) of a vector function and its Jacobian, batched over queries.

LWR (Atkeson, Moore & Schaal 1997, doi:10.1023/A:1006559212014) is the memory-based regressor of
ch. 8.2.3: for every query point ``q`` a linear model is fitted to the data points, each weighted
by a Gaussian kernel around ``q``. Inputs are scaled by a per-dimension bandwidth ``h`` (same
units as the inputs), ``s = z / h``, so the kernel metric is ``D = diag(1 / h^2)``:

.. math:: w_i(q) = \exp\big(-\tfrac12 (z_i - q)^T D (z_i - q)\big)
                 = \exp\big(-\tfrac12 \lVert s_i - s_q \rVert^2\big).

The local model is centered at the query, ``y ~ b + S (s - s_q)``, so the prediction is the
intercept ``y_hat(q) = b`` and the Jacobian w.r.t. the (unscaled) inputs is the slope,
``dy_hat/dz = S diag(1 / h)``. The coefficients solve the regularized weighted least squares

.. math:: \min_{b, S} \sum_i w_i \lVert y_i - b - S (s_i - s_q) \rVert^2
          + \lambda \lVert b - y_g(q) \rVert^2 + \lambda \lVert S - S_g \rVert_F^2,

a ridge regression pulled towards a *prior* linear model ``y_g(z) = c_g + J_g z`` (the global
linear least-squares fit of all data, :func:`global_linear_fit`; ``S_g = J_g diag(h)``). With
``X_i = [1, (s_i - s_q)^T]`` the normal equations are

.. math:: (X^T W X + \lambda I) [b; S^T] = X^T W Y + \lambda [y_g(q); S_g^T].

Consequences (documented behavior): the system matrix is positive definite for any data, so
the fit never fails or returns NaN; directions the local data do not excite take the prior's
slope; a query far from all data (total weight ``<< lambda``) returns the global linear model;
and noise-free data of a *linear* function are reproduced exactly (the data term and the prior
agree).

Approximation for large data sets (up to 1e5 points): each fit uses only the ``k`` nearest
neighbours (a ``scipy.spatial.cKDTree`` on the scaled inputs) that lie inside the kernel cut-off
radius ``r_c = sqrt(-2 ln w_min)``; points with weight below ``w_min`` (default 1e-6, i.e.
``r_c = 5.26`` bandwidths) or beyond the ``k``-th neighbour are ignored. The prediction is
continuous in the query except where a point enters or leaves the neighbour set; the jump there
is of the order of that point's weight relative to the total (``<= w_min`` at the cut-off, the
``k``-th neighbour's weight under the ``k``-nearest truncation).

Weighted fits: with per-sample weights ``u_i >= 0`` (:func:`build_index`'s ``sample_weights``)
each local fit weighs point ``i`` by ``w_i(q) u_i`` and the prior is the ``u``-weighted global
fit; this is the weighted regression ``U = diag(w_i(s) u_i)`` of LAWER's value function,
eq. (4.16). A state-action kernel ``w_i(s) w_i^a(a)`` of eq. (4.15) is the kernel on the joined
input ``z = [s, a]`` with the block-diagonal metric ``diag(D, D_A)``; the thesis writes its
kernels as ``exp(-dz^T D dz)`` (no factor 1/2), :func:`metric_bandwidth` converts such a metric
into the bandwidth used here, ``h = 1 / sqrt(2 diag(D))``.

Defaults: ``w_min = 1e-6``; ``k = max(50, 5 (d + 1))`` (several points per local parameter);
``lambda = 1e-3``, small against the weight of a supported query (one point at the query weighs
1, so the pull towards the prior biases the fit by about ``lambda / sum_i w_i``) and large
against ``w_min`` (the jump at the cut-off stays ~0.1 % of the local-global difference). The
bandwidth has no universal default: a few to ~20 % of each input's range, shrinking with more
data (:func:`suggest_bandwidth` gives a start).
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike
from scipy.spatial import cKDTree

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.shapes import check_array, check_weights
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.regression.kernels import (
    check_bandwidth,
    cutoff_radius,
    kernel_weights,
    metric_bandwidth,
    suggest_bandwidth,
)
from ocskills.learn.regression.linear_model import LinearModel, global_linear_fit

__all__ = [
    "DEFAULT_RIDGE",
    "DEFAULT_WEIGHT_CUTOFF",
    "LinearModel",
    "LwrIndex",
    "LwrPrediction",
    "build_index",
    "check_bandwidth",
    "cutoff_radius",
    "default_neighbours",
    "global_linear_fit",
    "kernel_weights",
    "local_design",
    "local_linear_fit",
    "lwr_predict",
    "lwr_predict_on",
    "metric_bandwidth",
    "neighbour_weights",
    "solve_local_fits",
    "suggest_bandwidth",
    "with_targets",
]

#: Default kernel weight below which a data point is ignored.
DEFAULT_WEIGHT_CUTOFF = 1e-6
#: Default ridge ``lambda`` (in units of kernel weight; one point at the query has weight 1).
DEFAULT_RIDGE = 1e-3


class LwrPrediction(NamedTuple):
    """LWR output at ``Q`` query points.

    Attributes
    ----------
    value : ndarray, shape (Q, m)
        Prediction ``y_hat(q)``.
    jacobian : ndarray, shape (Q, m, d)
        Slope of the local linear model, ``d y_hat / d z`` in output units per input unit.
    weight_sum : ndarray, shape (Q,)
        Total kernel weight of the data used (a measure of data support; 0 = no data nearby).
    """

    value: FloatArray
    jacobian: FloatArray
    weight_sum: FloatArray


def local_linear_fit(
    query: FloatArray,
    neighbours: FloatArray,
    targets: FloatArray,
    weights: FloatArray,
    prior_value: FloatArray,
    prior_slope: FloatArray,
    ridge: float = DEFAULT_RIDGE,
) -> tuple[FloatArray, FloatArray]:
    r"""Solve the ridge-to-prior weighted least squares of the module docstring, batched.

    All inputs are in scaled coordinates ``s = z / h``.

    Parameters
    ----------
    query : ndarray, shape (Q, d)
        Scaled query points ``s_q``.
    neighbours : ndarray, shape (Q, k, d)
        Scaled inputs of the data used for each query.
    targets : ndarray, shape (Q, k, m)
        Their targets ``y_i``.
    weights : ndarray, shape (Q, k)
        Kernel weights ``w_i >= 0`` (0 for padding).
    prior_value : ndarray, shape (Q, m)
        Prior prediction ``y_g(q)`` at each query.
    prior_slope : ndarray, shape (m, d)
        Prior slope ``S_g`` w.r.t. the scaled inputs.
    ridge : float
        ``lambda > 0``.

    Returns
    -------
    value : ndarray, shape (Q, m)
        Intercept ``b`` = prediction at the query.
    slope : ndarray, shape (Q, m, d)
        ``S`` = Jacobian w.r.t. the scaled inputs.
    """
    return solve_local_fits(local_design(query, neighbours), targets, weights, prior_value,
                            prior_slope, ridge)


def local_design(query: FloatArray, neighbours: FloatArray) -> FloatArray:
    """Rows ``X_i = [1, (s_i - s_q)^T]`` of the local fits, (Q, k, d + 1), scaled coordinates.

    They depend on the inputs and queries only: a caller refitting other targets or sample
    weights at the same queries builds them once (:mod:`~ocskills.learn.regression.lwr_smoother`).
    """
    n_q, k, _ = neighbours.shape
    return np.concatenate([np.ones((n_q, k, 1)), neighbours - query[:, None, :]], axis=2)


def solve_local_fits(
    X: FloatArray,
    targets: FloatArray,
    weights: FloatArray,
    prior_value: FloatArray,
    prior_slope: FloatArray,
    ridge: float,
) -> tuple[FloatArray, FloatArray]:
    """:func:`local_linear_fit` on the rows ``X`` (Q, k, d + 1) of :func:`local_design`."""
    if not (np.isfinite(ridge) and ridge > 0):
        raise ConfigError(f"ridge must be a positive finite number, got {ridge}")
    n_q, _, d1 = X.shape
    d = d1 - 1
    XtW = X.transpose(0, 2, 1) * weights[:, None, :]  # (Q, d + 1, k)
    G = XtW @ X + ridge * np.eye(d + 1)
    prior = np.concatenate(
        [prior_value[:, None, :], np.broadcast_to(prior_slope.T, (n_q, d, prior_slope.shape[0]))],
        axis=1,
    )  # (Q, d + 1, m)
    rhs = XtW @ targets + ridge * prior
    try:
        coef = np.asarray(np.linalg.solve(G, rhs), dtype=np.float64)
    except np.linalg.LinAlgError as exc:  # G is positive definite; only overflow gets here
        raise SolverError("LWR normal equations could not be solved") from exc
    return coef[:, 0, :], coef[:, 1:, :].transpose(0, 2, 1)


class LwrIndex(NamedTuple):
    """Data prepared for fast LWR queries (see :func:`build_index`).

    Attributes
    ----------
    tree : cKDTree
        KD-tree on the scaled inputs.
    scaled_inputs : ndarray, shape (N + 1, d)
        ``z_i / h`` with one padding row (index ``N``, weight 0) for missing neighbours.
    targets : ndarray, shape (N + 1, m)
        Targets with one padding row.
    bandwidth : ndarray, shape (d,)
        ``h``, in input units.
    prior : LinearModel
        Global linear fit in the unscaled inputs.
    sample_weights : ndarray, shape (N + 1,) or None
        Per-sample weights ``u_i`` with one padding row (``None``: all 1).
    """

    tree: cKDTree
    scaled_inputs: FloatArray
    targets: FloatArray
    bandwidth: FloatArray
    prior: LinearModel
    sample_weights: FloatArray | None = None

    @property
    def n_samples(self) -> int:
        """Number of data points ``N``."""
        return int(self.scaled_inputs.shape[0] - 1)


def build_index(
    inputs: ArrayLike,
    targets: ArrayLike,
    bandwidth: ArrayLike,
    sample_weights: ArrayLike | None = None,
) -> LwrIndex:
    """Scale the data, build the KD-tree and the global linear prior.

    Parameters
    ----------
    inputs : array_like, shape (N, d)
        Inputs ``z_i`` (for dynamics ``[x_i, u_i]``), ``N >= 1``.
    targets : array_like, shape (N, m)
        Targets ``y_i`` (for dynamics ``x_dot_i``).
    bandwidth : float or array_like, shape (d,)
        Kernel bandwidth ``h`` per input dimension (input units).
    sample_weights : array_like, shape (N,), optional
        Per-sample weights ``u_i >= 0`` (not all 0) of a weighted fit (module docstring).

    Raises
    ------
    ConfigError
        No data, an invalid bandwidth, or negative / all-zero sample weights.
    ShapeError, NonFiniteError
        Malformed or non-finite data.
    """
    z = check_array("inputs", inputs, (None, None))
    y = check_array("targets", targets, (z.shape[0], None))
    if z.shape[0] == 0:
        raise ConfigError("LWR needs at least one data point; add samples first")
    h = check_bandwidth(bandwidth, z.shape[1])
    s = z / h
    pad_s = np.vstack([s, np.zeros((1, s.shape[1]))])
    pad_y = np.vstack([y, np.zeros((1, y.shape[1]))])
    if sample_weights is None:
        return LwrIndex(cKDTree(s), pad_s, pad_y, h, global_linear_fit(z, y))
    u = check_weights("sample_weights", sample_weights, z.shape[0])
    prior = global_linear_fit(z, y, u)
    return LwrIndex(cKDTree(s), pad_s, pad_y, h, prior, np.append(u, 0.0))


def with_targets(
    index: LwrIndex,
    inputs: FloatArray,
    targets: FloatArray,
    sample_weights: ArrayLike | None = None,
) -> LwrIndex:
    """The same inputs and KD-tree with new targets (N, m) and sample weights (N,) or ``None``.

    ``inputs`` (N, d) must be the unscaled inputs the index was built from (for the prior).
    """
    y = check_array("targets", targets, (index.n_samples, None))
    pad_y = np.vstack([y, np.zeros((1, y.shape[1]))])
    if sample_weights is None:
        return index._replace(targets=pad_y, prior=global_linear_fit(inputs, y),
                              sample_weights=None)
    u = check_weights("sample_weights", sample_weights, index.n_samples)
    return index._replace(targets=pad_y, prior=global_linear_fit(inputs, y, u),
                          sample_weights=np.append(u, 0.0))


def default_neighbours(d: int) -> int:
    """Default ``k``: ``max(50, 5 (d + 1))``, several times the ``d + 1`` local parameters."""
    return max(50, 5 * (d + 1))


def neighbour_weights(
    index: LwrIndex,
    scaled_query: FloatArray,
    *,
    k: int | None = None,
    weight_cutoff: float = DEFAULT_WEIGHT_CUTOFF,
    workers: int = 1,
) -> tuple[IntArray, FloatArray]:
    """The ``k`` nearest data points of each query within the kernel cut-off, and their weights.

    Parameters
    ----------
    index : LwrIndex
        From :func:`build_index`.
    scaled_query : ndarray, shape (Q, d)
        Queries in scaled coordinates ``q / h``.
    k : int, optional
        Neighbours per query (default :func:`default_neighbours`; capped at ``N``).
    weight_cutoff : float
        Kernel weight ``w_min`` below which points are left out.
    workers : int
        Threads of the KD-tree search (``scipy``'s ``workers``; the result does not depend on it).

    Returns
    -------
    idx : ndarray of int, shape (Q, k)
        Data indices; missing neighbours point to the padding row ``N``.
    weight : ndarray, shape (Q, k)
        Kernel weights ``exp(-|s_i - s_q|^2 / 2)`` (0 for padding); no sample weights.
    """
    n = index.n_samples
    k_eff = default_neighbours(index.bandwidth.shape[0]) if k is None else int(k)
    if k_eff < 1:
        raise ConfigError(f"number of neighbours k must be >= 1, got {k}")
    k_eff = min(k_eff, n)
    n_q = scaled_query.shape[0]
    dist, idx = index.tree.query(
        scaled_query, k=k_eff, distance_upper_bound=cutoff_radius(weight_cutoff),
        workers=workers,
    )
    dist = np.asarray(dist, dtype=np.float64).reshape(n_q, k_eff)
    idx = np.asarray(idx, dtype=np.int64).reshape(n_q, k_eff)  # missing: idx == n
    return idx, kernel_weights(dist**2)


def lwr_predict(
    index: LwrIndex,
    query: ArrayLike,
    *,
    k: int | None = None,
    weight_cutoff: float = DEFAULT_WEIGHT_CUTOFF,
    ridge: float = DEFAULT_RIDGE,
) -> LwrPrediction:
    """LWR prediction and Jacobian at a batch of query points.

    Parameters
    ----------
    index : LwrIndex
        From :func:`build_index`.
    query : array_like, shape (Q, d)
        Query inputs (unscaled).
    k : int, optional
        Neighbours per fit (default :func:`default_neighbours`; capped at ``N``).
    weight_cutoff : float
        Kernel weight ``w_min`` below which points are ignored.
    ridge : float
        Ridge ``lambda`` towards the global linear prior.

    Returns
    -------
    LwrPrediction
        ``value`` (Q, m), ``jacobian`` (Q, m, d) w.r.t. the unscaled inputs, ``weight_sum`` (Q,).
    """
    h = index.bandwidth
    q = check_array("query", query, (None, h.shape[0]))
    idx, w = neighbour_weights(index, q / h, k=k, weight_cutoff=weight_cutoff)
    return lwr_predict_on(index, q, idx, w, ridge)


def lwr_predict_on(
    index: LwrIndex, query: FloatArray, idx: IntArray, weight: FloatArray, ridge: float
) -> LwrPrediction:
    """:func:`lwr_predict` on given neighbour sets (from :func:`neighbour_weights`).

    The neighbour sets depend only on the inputs, the bandwidth and the queries, so a caller
    that refits new targets or sample weights on the same inputs (fitted Q-iteration) finds them
    once; ``index`` may then be the same index with other ``targets``, ``prior`` and
    ``sample_weights`` (``LwrIndex._replace``).

    Parameters
    ----------
    index : LwrIndex
        Data.
    query : ndarray, shape (Q, d)
        Query inputs (unscaled).
    idx, weight : ndarray, shape (Q, k)
        Neighbour indices and kernel weights (without sample weights).
    ridge : float
        Ridge ``lambda``.
    """
    h = index.bandwidth
    q = query
    sq = q / h
    w = weight if index.sample_weights is None else weight * index.sample_weights[idx]
    prior_slope = index.prior.jacobian * h  # dy/ds = dy/dz diag(h)
    value, slope = local_linear_fit(
        sq, index.scaled_inputs[idx], index.targets[idx], w, index.prior(q), prior_slope, ridge
    )
    jac = slope / h
    if not (np.all(np.isfinite(value)) and np.all(np.isfinite(jac))):
        raise SolverError("LWR produced non-finite predictions; check the data scale and ridge")
    return LwrPrediction(value, jac, w.sum(axis=1))
