r"""LWR at fixed queries as a linear map of the targets (the smoother of a fixed design).

With the inputs, the queries, their neighbour sets and the sample weights fixed, the LWR
prediction of :mod:`~ocskills.learn.regression.lwr` is linear in the targets ``y``:

.. math:: \hat y(q) = e_0^T G^{-1} \big(X^T W y + \lambda [y_g(q); S_g^T]\big)
          = c_q^T y_{N(q)} + \lambda a_q^T [y_g(q); S_g^T],
          \qquad a_q = G^{-1} e_0,\; c_q = W X a_q,

with ``G = X^T W X + lambda I`` (symmetric) and the global linear prior ``y_g``, ``S_g`` of ``y``.
:func:`build_smoother` solves for ``a_q`` and ``c_q`` once; :func:`smooth` then costs
``O(Q k)`` plus the prior fit for every new target vector, as in the ``L`` iterations of fitted
Q-iteration, where only the Bellman targets change.

When the sample weights change as well (LAWER's advantage-weighted ``V``, eq. (4.16), refitted
with new weights ``u`` in every iteration), the prediction is no longer linear in the targets,
but the rows ``X`` of the local fits still depend only on the inputs and the queries:
:func:`build_design` keeps them with the neighbour sets, and :func:`refit` solves the normal
equations for new targets and weights, the same arithmetic as
:func:`~ocskills.learn.regression.lwr.lwr_predict_on` (bit for bit) without gathering and
assembling the rows again.
"""

from __future__ import annotations

from typing import NamedTuple

import numpy as np

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.shapes import check_array, check_weights
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.regression.linear_model import LinearModel, global_linear_fit
from ocskills.learn.regression.lwr import LwrIndex, local_design, solve_local_fits


class LwrSmoother(NamedTuple):
    """Precomputed LWR predictions at ``Q`` fixed queries (see :func:`build_smoother`).

    Attributes
    ----------
    idx : ndarray of int, shape (Q, k)
        Neighbour indices (``N`` = padding).
    data_coef : ndarray, shape (Q, k)
        ``c_q``.
    prior_coef : ndarray, shape (Q, d + 1)
        ``lambda a_q``.
    inputs : ndarray, shape (N, d)
        Unscaled data inputs (for the prior fit).
    query : ndarray, shape (Q, d)
        Unscaled queries.
    bandwidth : ndarray, shape (d,)
        ``h``.
    sample_weights : ndarray, shape (N,) or None
        Weights of the prior fit.
    """

    idx: IntArray
    data_coef: FloatArray
    prior_coef: FloatArray
    inputs: FloatArray
    query: FloatArray
    bandwidth: FloatArray
    sample_weights: FloatArray | None


def build_smoother(
    index: LwrIndex,
    inputs: FloatArray,
    query: FloatArray,
    idx: IntArray,
    weight: FloatArray,
    ridge: float,
) -> LwrSmoother:
    """Precompute :func:`smooth` for the queries (Q, d) with neighbour sets ``idx``, ``weight``.

    ``index`` supplies the scaled inputs and the sample weights (if any); ``inputs`` are the
    unscaled inputs it was built from.
    """
    if not (np.isfinite(ridge) and ridge > 0):
        raise ConfigError(f"ridge must be a positive finite number, got {ridge}")
    h = index.bandwidth
    sq = query / h
    w = weight if index.sample_weights is None else weight * index.sample_weights[idx]
    n_q, k = idx.shape
    d = h.shape[0]
    X = local_design(sq, index.scaled_inputs[idx])
    XtW = X.transpose(0, 2, 1) * w[:, None, :]
    G = XtW @ X + ridge * np.eye(d + 1)
    e0 = np.zeros((n_q, d + 1, 1))
    e0[:, 0, 0] = 1.0
    try:
        # G symmetric: e0^T G^-1 = (G^-1 e0)^T
        a = np.asarray(np.linalg.solve(G, e0)[:, :, 0], dtype=np.float64)
    except np.linalg.LinAlgError as exc:
        raise SolverError("LWR normal equations could not be solved") from exc
    data_coef = np.einsum("qj,qjk->qk", a, XtW)
    u = None if index.sample_weights is None else index.sample_weights[:-1]
    return LwrSmoother(idx, data_coef, ridge * a, inputs, query, h, u)


def smooth(
    smoother: LwrSmoother,
    targets: FloatArray,
    compiled: bool = False,
    prior: LinearModel | None = None,
) -> FloatArray:
    """LWR predictions (Q,) at the smoother's queries for scalar targets (N,).

    ``compiled=True`` sums ``c_q^T y_{N(q)}`` with the kernel of
    :mod:`~ocskills.learn.regression.lwr_kernel` (round-off from the numpy sum). ``prior`` is the
    global linear fit of these targets (with the smoother's sample weights) if the caller has it
    already; otherwise it is fitted here.
    """
    y = check_array("targets", targets, (smoother.inputs.shape[0],))
    if prior is None:
        prior = global_linear_fit(smoother.inputs, y[:, None], smoother.sample_weights)
    y_g = prior(smoother.query)[:, 0]
    s_g = prior.jacobian[0] * smoother.bandwidth
    y_pad = np.append(y, 0.0)
    if compiled:  # numba is imported on first use: it takes seconds to load
        from ocskills.learn.regression.lwr_kernel import gather_dot

        data = gather_dot(smoother.idx, smoother.data_coef, y_pad)
    else:
        data = np.sum(smoother.data_coef * y_pad[smoother.idx], axis=1)
    return np.asarray(data + smoother.prior_coef[:, 0] * y_g + smoother.prior_coef[:, 1:] @ s_g)


class LwrDesign(NamedTuple):
    """Rows of the local fits at ``Q`` fixed queries (see :func:`build_design`).

    Attributes
    ----------
    idx : ndarray of int, shape (Q, k)
        Neighbour indices (``N`` = padding).
    kernel : ndarray, shape (Q, k)
        Kernel weights ``w_i(q)`` without sample weights (0 for padding).
    rows : ndarray, shape (Q, k, d + 1)
        ``X_i = [1, (s_i - s_q)^T]`` in scaled coordinates.
    inputs : ndarray, shape (N, d)
        Unscaled data inputs (for the prior fit).
    query : ndarray, shape (Q, d)
        Unscaled queries.
    bandwidth : ndarray, shape (d,)
        ``h``.
    """

    idx: IntArray
    kernel: FloatArray
    rows: FloatArray
    inputs: FloatArray
    query: FloatArray
    bandwidth: FloatArray


def build_design(
    index: LwrIndex, inputs: FloatArray, query: FloatArray, idx: IntArray, weight: FloatArray
) -> LwrDesign:
    """The rows of the local fits at ``query`` (Q, d) for neighbour sets ``idx``, ``weight``.

    ``index`` supplies the scaled inputs; ``inputs`` (N, d) are the unscaled inputs it was built
    from.
    """
    h = index.bandwidth
    rows = local_design(query / h, index.scaled_inputs[idx])
    return LwrDesign(idx, weight, rows, inputs, query, h)


def refit(
    design: LwrDesign,
    targets: FloatArray,
    sample_weights: FloatArray,
    ridge: float,
    compiled: bool = True,
    prior: LinearModel | None = None,
) -> FloatArray:
    """Weighted LWR predictions (Q,) at the design's queries for targets (N,), weights (N,).

    Each query's fit weighs point ``i`` by ``w_i(q) u_i`` and pulls towards the ``u``-weighted
    global linear fit (module docstring of :mod:`~ocskills.learn.regression.lwr`).
    ``compiled=True`` solves the fits with the kernel of
    :mod:`~ocskills.learn.regression.lwr_kernel` (round-off from the numpy arithmetic);
    ``False`` with :func:`~ocskills.learn.regression.lwr.solve_local_fits`, bit for bit
    :func:`~ocskills.learn.regression.lwr.lwr_predict_on`. ``prior`` is the ``u``-weighted global
    linear fit of these targets if the caller has it already (e.g. from
    :func:`~ocskills.learn.regression.lwr.with_targets`); otherwise it is fitted here.

    Raises
    ------
    ConfigError
        Negative sample weights or a zero sum, or a ridge that is not positive.
    SolverError
        Non-finite predictions.
    """
    n = design.inputs.shape[0]
    y = check_array("targets", targets, (n,))
    u = check_weights("sample_weights", sample_weights, n)
    if not (np.isfinite(ridge) and ridge > 0):
        raise ConfigError(f"ridge must be a positive finite number, got {ridge}")
    if prior is None:
        prior = global_linear_fit(design.inputs, y[:, None], u)
    u_pad, y_pad = np.append(u, 0.0), np.append(y, 0.0)
    prior_slope = prior.jacobian * design.bandwidth
    if compiled:  # numba is imported on first use: it takes seconds to load
        from ocskills.learn.regression.lwr_kernel import weighted_local_fits

        value, slope = weighted_local_fits(
            design.idx, design.kernel, design.rows, u_pad, y_pad, prior(design.query)[:, 0],
            prior_slope[0], ridge,
        )
        return _finite(value, slope)
    value2, slope2 = solve_local_fits(
        design.rows, y_pad[design.idx][:, :, None], design.kernel * u_pad[design.idx],
        prior(design.query), prior_slope, ridge,
    )
    return _finite(value2[:, 0], slope2)


def _finite(value: FloatArray, slope: FloatArray) -> FloatArray:
    """``value``, after checking it and ``slope`` for non-finite entries."""
    if not (np.all(np.isfinite(value)) and np.all(np.isfinite(slope))):
        raise SolverError("LWR produced non-finite predictions; check the data scale and ridge")
    return value
