r"""Kernel statistics of advantage-weighted regression (ch. 4.3.2, 4.4), vectorized.

All sums run over the ``k`` nearest data states of each query within the kernel cut-off
(:func:`~ocskills.learn.regression.lwr.neighbour_weights`; pass them as ``near`` when the same
queries recur, as in every FQI iteration), with the state kernel
``w_i(s) = exp(-(s_i - s)^T D (s_i - s))``:

- :func:`kernel_mean` - ``(alpha_0 p + sum_i w_i(s) u_i y_i) / (alpha_0 + sum_i w_i(s) u_i)``, the
  form of the local mean of eq. (4.14) (``u = 1``, ``alpha_0 = 0``) and of the policy variance of
  eq. (4.17) (prior ``p = sigma_init^2`` with weight ``alpha_0``);
- :func:`advantage_statistics` - ``m_A(s_i)`` and ``sigma_A(s_i)`` of eq. (4.14);
- :func:`advantage_weights` - ``u_i = exp(tau (A(i) - m_A(s_i)) / sigma_A(s_i))``, eq. (4.13)
  and Algorithm 1;
- :func:`value_bound` - ``max_{i | w_i(s) > 0.001} Q_{k+1}(i)``, the bound of LAWER's ``V``.

Variance reading of eq. (4.14): ``center="own"`` subtracts each neighbour's own local mean,
``sum_j w_ij (A(j) - m_A(s_j))^2 / sum_j w_ij`` (as printed); ``center="query"`` the mean at the
query, ``m_A(s_i)`` (the weighted variance around the local mean).
"""

from __future__ import annotations

import numpy as np

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.regression.lwr import LwrIndex, build_index, neighbour_weights

#: Neighbour indices (Q, k) and kernel weights (Q, k) of a set of queries.
Neighbours = tuple[IntArray, FloatArray]
#: Readings of the variance of eq. (4.14).
VARIANCE_CENTERS = ("own", "query")


def state_index(states: FloatArray, bandwidth: FloatArray) -> LwrIndex:
    """KD-tree index of the data states (N, n_s) for the kernel sums (no targets)."""
    return build_index(states, np.zeros((states.shape[0], 1)), bandwidth)


def kernel_mean(
    index: LwrIndex,
    query: FloatArray,
    values: FloatArray,
    weights: FloatArray | None = None,
    *,
    prior_value: float | FloatArray = 0.0,
    prior_weight: float = 0.0,
    neighbours: int | None = None,
    near: Neighbours | None = None,
) -> FloatArray:
    """Kernel-weighted mean of ``values`` at the queries (module docstring).

    Parameters
    ----------
    index : LwrIndex
        :func:`state_index` of the data states.
    query : ndarray, shape (Q, n_s)
        Query states.
    values : ndarray, shape (N, m)
        ``y_i``.
    weights : ndarray, shape (N,), optional
        ``u_i`` (default 1).
    prior_value : float or ndarray, shape (m,)
        ``p``.
    prior_weight : float
        ``alpha_0 >= 0``.
    neighbours : int, optional
        ``k``.
    near : (idx, w), optional
        Precomputed neighbour sets of the queries.

    Returns
    -------
    ndarray, shape (Q, m)
        The mean; where the total weight is 0, ``p`` (or 0 without a prior).
    """
    idx, w = near or neighbour_weights(index, query / index.bandwidth, k=neighbours)
    if weights is not None:
        w = w * np.append(weights, 0.0)[idx]
    pad = np.vstack([values, np.zeros((1, values.shape[1]))])
    total = prior_weight + w.sum(axis=1)
    num = prior_weight * np.asarray(prior_value) + np.einsum("qk,qkm->qm", w, pad[idx])
    safe = np.where(total > 0, total, 1.0)
    return np.asarray(np.where(total[:, None] > 0, num / safe[:, None], num))


def advantage_statistics(
    index: LwrIndex,
    advantages: FloatArray,
    center: str = "own",
    neighbours: int | None = None,
    near: Neighbours | None = None,
) -> tuple[FloatArray, FloatArray]:
    """``m_A(s_i)`` and ``sigma_A(s_i)`` at the data states, eq. (4.14).

    Parameters
    ----------
    index : LwrIndex
        :func:`state_index` of the data states ``s_i`` (N).
    advantages : ndarray, shape (N,)
        ``A(i) = Q_{k+1}(s_i, a_i) - V_k(s_i)``.
    center : {"own", "query"}
        Reading of the variance (module docstring).
    neighbours : int, optional
        ``k``.
    near : (idx, w), optional
        Precomputed neighbour sets of the data states.

    Returns
    -------
    mean, std : ndarray, shape (N,)
    """
    if center not in VARIANCE_CENTERS:
        raise UnknownNameError("variance center", center, VARIANCE_CENTERS)
    states = index.scaled_inputs[:-1] * index.bandwidth
    a = advantages[:, None]
    near = near or neighbour_weights(index, states / index.bandwidth, k=neighbours)
    mean = kernel_mean(index, states, a, near=near)[:, 0]
    if center == "own":
        var = kernel_mean(index, states, (a[:, 0] - mean)[:, None] ** 2, near=near)
        return mean, np.sqrt(var[:, 0])
    second = kernel_mean(index, states, a**2, near=near)[:, 0]
    return mean, np.sqrt(np.maximum(second - mean**2, 0.0))


def advantage_weights(
    advantages: FloatArray, mean: FloatArray, std: FloatArray, tau: float
) -> FloatArray:
    r"""``u_i = exp(tau \bar A_i)``, ``\bar A_i = (A_i - m_A) / sigma_A`` (eq. (4.13)), (N,).

    Where ``sigma_A = 0`` (all local advantages equal) ``\bar A = 0``.
    """
    if not (np.isfinite(tau) and tau >= 0):
        raise ConfigError(f"tau must be a finite number >= 0, got {tau}")
    safe = np.where(std > 0, std, 1.0)
    normalized = np.where(std > 0, (advantages - mean) / safe, 0.0)
    return np.asarray(np.exp(tau * normalized))


def value_bound(
    index: LwrIndex,
    query: FloatArray,
    q_values: FloatArray,
    threshold: float = 1e-3,
    neighbours: int | None = None,
    near: Neighbours | None = None,
) -> FloatArray:
    """``max_{i | w_i(s) > threshold} Q(i)`` at the queries (Q,); ``max_i Q(i)`` without any.

    ``near`` may be neighbour sets of a lower cut-off: the ``k`` nearest points inside the
    smaller radius of ``threshold`` are the same.
    """
    idx, w = near or neighbour_weights(index, query / index.bandwidth, k=neighbours,
                                       weight_cutoff=threshold)
    pad = np.append(q_values, -np.inf)
    local = np.where(w > threshold, pad[idx], -np.inf).max(axis=1)
    return np.asarray(np.where(np.isfinite(local), local, np.max(q_values)))
