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

from typing import Any, NamedTuple

import numpy as np
from scipy.spatial import cKDTree

from ocskills.core.exceptions import ConfigError, ShapeError, SolverError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray, IntArray

#: Default kernel weight below which a data point is ignored.
DEFAULT_WEIGHT_CUTOFF = 1e-6
#: Default ridge ``lambda`` (in units of kernel weight; one point at the query has weight 1).
DEFAULT_RIDGE = 1e-3


class LinearModel(NamedTuple):
    """Affine model ``y = offset + jacobian @ z``.

    Attributes
    ----------
    offset : ndarray, shape (m,)
    jacobian : ndarray, shape (m, d)
    """

    offset: FloatArray
    jacobian: FloatArray

    def __call__(self, z: FloatArray) -> FloatArray:
        """Evaluate at ``z`` of shape (Q, d); returns (Q, m)."""
        return self.offset + z @ self.jacobian.T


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


def check_bandwidth(bandwidth: Any, d: int) -> FloatArray:
    """Return the bandwidth as a positive finite vector of shape (d,).

    Raises
    ------
    ConfigError
        If an entry is not positive or not finite.
    ShapeError
        If it is neither a scalar nor of shape (d,).
    """
    h = np.asarray(bandwidth, dtype=np.float64)
    if h.ndim == 0:
        h = np.full(d, float(h))
    if h.shape != (d,):
        raise ShapeError("bandwidth", (d,), h.shape)
    if not np.all(np.isfinite(h) & (h > 0)):
        raise ConfigError(f"bandwidth entries must be positive and finite, got {h.tolist()}")
    return h


def metric_bandwidth(metric: Any, d: int | None = None) -> FloatArray:
    r"""Bandwidth ``h`` of the kernel ``exp(-dz^T D dz)`` written with a metric ``D``.

    ``exp(-dz^T D dz) = exp(-1/2 |dz / h|^2)`` for ``h = 1 / sqrt(2 D_ii)`` (the thesis'
    kernels, ch. 4.4, have no factor 1/2).

    Parameters
    ----------
    metric : array_like, shape (d,) or (d, d)
        Diagonal of ``D`` or ``D`` itself (diagonal, positive definite) [1 / input unit^2].
    d : int, optional
        Expected input dimension.

    Returns
    -------
    ndarray, shape (d,)
        Bandwidth in input units.

    Raises
    ------
    ConfigError
        ``D`` is not diagonal, or not positive definite (an entry <= 0 or not finite).
    ShapeError
        ``D`` has the wrong shape.
    """
    D = np.asarray(metric, dtype=np.float64)
    if D.ndim == 2:
        if D.shape[0] != D.shape[1]:
            raise ShapeError("metric D", (D.shape[0], D.shape[0]), D.shape)
        if np.any(D != np.diag(np.diag(D))):
            raise ConfigError("kernel metric D must be diagonal; pass its diagonal or diag(...)")
        D = np.diag(D).copy()
    if D.ndim != 1 or (d is not None and D.shape != (d,)):
        raise ShapeError("metric D", (d,), D.shape)
    if not np.all(np.isfinite(D) & (D > 0)):
        raise ConfigError(
            f"kernel metric D must be positive definite (all diagonal entries > 0 and finite), "
            f"got diagonal {D.tolist()}"
        )
    return np.asarray(1.0 / np.sqrt(2.0 * D))


def cutoff_radius(weight_cutoff: float) -> float:
    """Scaled radius ``r_c = sqrt(-2 ln w_min)``; beyond it kernel weights are below ``w_min``."""
    if not (0.0 < weight_cutoff < 1.0):
        raise ConfigError(f"weight_cutoff must lie in (0, 1), got {weight_cutoff}")
    return float(np.sqrt(-2.0 * np.log(weight_cutoff)))


def suggest_bandwidth(inputs: Any, fraction: float = 0.2) -> FloatArray:
    """A starting bandwidth: ``fraction`` times the per-dimension standard deviation of the data.

    Parameters
    ----------
    inputs : array_like, shape (N, d)
    fraction : float
        Fraction of the standard deviation; dimensions without spread get bandwidth 1.

    Returns
    -------
    ndarray, shape (d,)
    """
    z = check_array("inputs", inputs, (None, None))
    if z.shape[0] == 0 or not fraction > 0:
        raise ConfigError("suggest_bandwidth needs at least one sample and fraction > 0")
    std = z.std(axis=0)
    return np.where(std > 0, fraction * std, 1.0)


def global_linear_fit(
    inputs: FloatArray, targets: FloatArray, weights: FloatArray | None = None
) -> LinearModel:
    """Least-squares affine fit ``y = c + J z`` of all data (the LWR prior and fallback).

    Solved through the ``d x d`` normal equations of the centered and standardised inputs, with
    the minimum-norm (pseudo-inverse) solution where the data are rank deficient: a single
    sample, or an input that never varies, gets slope 0 in that direction.

    Parameters
    ----------
    inputs : ndarray, shape (N, d)
    targets : ndarray, shape (N, m)
    weights : ndarray, shape (N,), optional
        Per-sample weights ``u_i >= 0`` with a positive sum (weighted least squares).
    """
    if inputs.shape[0] == 0:
        raise ConfigError("global_linear_fit needs at least one sample")
    if weights is not None:
        p = weights / np.sum(weights)
        mean_zw, mean_yw = p @ inputs, p @ targets
        scale_w = np.sqrt(p @ (inputs - mean_zw) ** 2)
        scale_w = np.where(scale_w > 0, scale_w, 1.0)
        zw = (inputs - mean_zw) / scale_w
        coef_w, *_ = np.linalg.lstsq(
            zw.T @ (p[:, None] * zw), zw.T @ (p[:, None] * (targets - mean_yw)), rcond=1e-12
        )
        jac_w = (coef_w / scale_w[:, None]).T
        return LinearModel(offset=mean_yw - jac_w @ mean_zw, jacobian=jac_w)
    mean_z, mean_y = inputs.mean(axis=0), targets.mean(axis=0)
    scale = inputs.std(axis=0)
    scale = np.where(scale > 0, scale, 1.0)
    zs = (inputs - mean_z) / scale
    coef, *_ = np.linalg.lstsq(zs.T @ zs, zs.T @ (targets - mean_y), rcond=1e-12)
    jac = (coef / scale[:, None]).T
    return LinearModel(offset=mean_y - jac @ mean_z, jacobian=jac)


def kernel_weights(sq_dist: FloatArray) -> FloatArray:
    r"""Gaussian kernel ``w = exp(-d^2 / 2)`` of squared scaled distances (inf -> 0)."""
    return np.exp(-0.5 * sq_dist)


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
    if not (np.isfinite(ridge) and ridge > 0):
        raise ConfigError(f"ridge must be a positive finite number, got {ridge}")
    n_q, k, d = neighbours.shape
    X = np.concatenate([np.ones((n_q, k, 1)), neighbours - query[:, None, :]], axis=2)
    XtW = X.transpose(0, 2, 1) * weights[:, None, :]  # (Q, d + 1, k)
    G = XtW @ X + ridge * np.eye(d + 1)
    prior = np.concatenate(
        [prior_value[:, None, :], np.broadcast_to(prior_slope.T, (n_q, d, prior_slope.shape[0]))],
        axis=1,
    )  # (Q, d + 1, m)
    rhs = XtW @ targets + ridge * prior
    try:
        coef = np.linalg.solve(G, rhs)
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
    inputs: Any, targets: Any, bandwidth: Any, sample_weights: Any = None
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
    u = check_array("sample_weights", sample_weights, (z.shape[0],))
    if np.any(u < 0) or not np.sum(u) > 0:
        raise ConfigError("sample_weights must be >= 0 with a positive sum")
    prior = global_linear_fit(z, y, u)
    return LwrIndex(cKDTree(s), pad_s, pad_y, h, prior, np.append(u, 0.0))


def default_neighbours(d: int) -> int:
    """Default ``k``: ``max(50, 5 (d + 1))``, several times the ``d + 1`` local parameters."""
    return max(50, 5 * (d + 1))


def neighbour_weights(
    index: LwrIndex,
    scaled_query: FloatArray,
    *,
    k: int | None = None,
    weight_cutoff: float = DEFAULT_WEIGHT_CUTOFF,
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
        scaled_query, k=k_eff, distance_upper_bound=cutoff_radius(weight_cutoff)
    )
    dist = np.asarray(dist, dtype=np.float64).reshape(n_q, k_eff)
    idx = np.asarray(idx, dtype=np.int64).reshape(n_q, k_eff)  # missing: idx == n
    return idx, kernel_weights(dist**2)


def lwr_predict(
    index: LwrIndex,
    query: Any,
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
    sq = q / h
    idx, w = neighbour_weights(index, sq, k=k, weight_cutoff=weight_cutoff)
    if index.sample_weights is not None:
        w = w * index.sample_weights[idx]
    prior_slope = index.prior.jacobian * h  # dy/ds = dy/dz diag(h)
    value, slope = local_linear_fit(
        sq, index.scaled_inputs[idx], index.targets[idx], w, index.prior(q), prior_slope, ridge
    )
    jac = slope / h
    if not (np.all(np.isfinite(value)) and np.all(np.isfinite(jac))):
        raise SolverError("LWR produced non-finite predictions; check the data scale and ridge")
    return LwrPrediction(value, jac, w.sum(axis=1))
