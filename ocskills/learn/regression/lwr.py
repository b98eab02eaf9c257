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
from ocskills.core.types import FloatArray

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


def global_linear_fit(inputs: FloatArray, targets: FloatArray) -> LinearModel:
    """Least-squares affine fit ``y = c + J z`` of all data (the LWR prior and fallback).

    Solved through the ``d x d`` normal equations of the centered and standardised inputs, with
    the minimum-norm (pseudo-inverse) solution where the data are rank deficient: a single
    sample, or an input that never varies, gets slope 0 in that direction.

    Parameters
    ----------
    inputs : ndarray, shape (N, d)
    targets : ndarray, shape (N, m)
    """
    if inputs.shape[0] == 0:
        raise ConfigError("global_linear_fit needs at least one sample")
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
    """

    tree: cKDTree
    scaled_inputs: FloatArray
    targets: FloatArray
    bandwidth: FloatArray
    prior: LinearModel

    @property
    def n_samples(self) -> int:
        """Number of data points ``N``."""
        return int(self.scaled_inputs.shape[0] - 1)


def build_index(inputs: Any, targets: Any, bandwidth: Any) -> LwrIndex:
    """Scale the data, build the KD-tree and the global linear prior.

    Parameters
    ----------
    inputs : array_like, shape (N, d)
        Inputs ``z_i`` (for dynamics ``[x_i, u_i]``), ``N >= 1``.
    targets : array_like, shape (N, m)
        Targets ``y_i`` (for dynamics ``x_dot_i``).
    bandwidth : float or array_like, shape (d,)
        Kernel bandwidth ``h`` per input dimension (input units).

    Raises
    ------
    ConfigError
        No data, or an invalid bandwidth.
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
    return LwrIndex(cKDTree(s), pad_s, pad_y, h, global_linear_fit(z, y))


def default_neighbours(d: int) -> int:
    """Default ``k``: ``max(50, 5 (d + 1))``, several times the ``d + 1`` local parameters."""
    return max(50, 5 * (d + 1))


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
    n = index.n_samples
    k_eff = default_neighbours(h.shape[0]) if k is None else int(k)
    if k_eff < 1:
        raise ConfigError(f"number of neighbours k must be >= 1, got {k}")
    k_eff = min(k_eff, n)
    sq = q / h
    dist, idx = index.tree.query(sq, k=k_eff, distance_upper_bound=cutoff_radius(weight_cutoff))
    dist = np.asarray(dist, dtype=np.float64).reshape(q.shape[0], k_eff)
    idx = np.asarray(idx).reshape(q.shape[0], k_eff)  # missing neighbours have idx == n
    w = kernel_weights(dist**2)
    prior_slope = index.prior.jacobian * h  # dy/ds = dy/dz diag(h)
    value, slope = local_linear_fit(
        sq, index.scaled_inputs[idx], index.targets[idx], w, index.prior(q), prior_slope, ridge
    )
    jac = slope / h
    if not (np.all(np.isfinite(value)) and np.all(np.isfinite(jac))):
        raise SolverError("LWR produced non-finite predictions; check the data scale and ridge")
    return LwrPrediction(value, jac, w.sum(axis=1))
