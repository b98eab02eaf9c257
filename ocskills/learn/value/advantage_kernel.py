r"""Compiled kernel statistics of advantage-weighted regression (numba).

The same sums as :mod:`~ocskills.learn.value.advantages` over precomputed neighbour sets
(indices ``idx`` (Q, k) into padded data, kernel weights ``w`` (Q, k), 0 for padding), in one
pass per query and in parallel over the queries (``numba.prange``; the number of threads is set
by the caller, :func:`~ocskills.learn.regression.lwr_kernel.numba_threads`):

- :func:`advantage_statistics_on` - ``m_A(s_i) = sum_j w_ij A(j) / sum_j w_ij`` and ``sigma_A`` of
  eq. (4.14), both readings of the variance;
- :func:`value_bound_on` - ``max_{j | w_j(s) > threshold} Q(j)``, the bound of LAWER's ``V``
  (ch. 4.4.1).

Each query's sum runs over its neighbours in order, so the results differ from the numpy
arithmetic (pairwise sums, ``einsum``) by round-off only (tested), and do not depend on the
number of threads.
"""

from __future__ import annotations

import numpy as np
from numba import prange

from ocskills.core.numba_cache import njit
from ocskills.core.types import FloatArray, IntArray


@njit(cache=True, nogil=True, parallel=True)
def _local_means(
    idx: IntArray, w: FloatArray, values: FloatArray
) -> FloatArray:  # pragma: no cover - compiled; tested via the wrappers
    """``sum_j w_qj v_j / sum_j w_qj`` per query, 0 without weight (``values`` padded)."""
    n_q, k = idx.shape
    out = np.empty(n_q)
    for q in prange(n_q):  # pylint: disable=not-an-iterable
        num = 0.0
        den = 0.0
        for j in range(k):
            wj = w[q, j]
            num += wj * values[idx[q, j]]
            den += wj
        out[q] = num / den if den > 0.0 else 0.0
    return out


@njit(cache=True, nogil=True)
def _statistics(
    idx: IntArray, w: FloatArray, advantages: FloatArray, own: bool
) -> tuple[FloatArray, FloatArray]:  # pragma: no cover - compiled; tested via the wrapper
    n = advantages.shape[0] - 1
    mean = _local_means(idx, w, advantages)
    if own:
        sq = np.zeros(n + 1)
        for i in range(n):
            sq[i] = (advantages[i] - mean[i]) ** 2
        return mean, np.sqrt(_local_means(idx, w, sq))
    second = _local_means(idx, w, advantages * advantages)
    return mean, np.sqrt(np.maximum(second - mean * mean, 0.0))


def advantage_statistics_on(
    idx: IntArray, weight: FloatArray, advantages: FloatArray, own: bool
) -> tuple[FloatArray, FloatArray]:
    """``m_A(s_i)`` and ``sigma_A(s_i)`` of eq. (4.14) at the data states, (N,) each.

    Parameters
    ----------
    idx, weight : ndarray, shape (N, k)
        Neighbour sets of the data states (indices ``N`` = padding, weight 0).
    advantages : ndarray, shape (N,)
        ``A(i)``.
    own : bool
        ``True``: the variance around each neighbour's own mean (``center="own"``); ``False``:
        around the query's mean (``center="query"``).
    """
    pad = np.append(np.asarray(advantages, dtype=np.float64), 0.0)
    return _statistics(
        np.ascontiguousarray(idx, dtype=np.int64),
        np.ascontiguousarray(weight, dtype=np.float64), pad, bool(own),
    )


@njit(cache=True, nogil=True, parallel=True)
def _bound(
    idx: IntArray, w: FloatArray, values: FloatArray, threshold: float
) -> FloatArray:  # pragma: no cover - compiled; tested via the wrapper
    n_q, k = idx.shape
    out = np.empty(n_q)
    for q in prange(n_q):  # pylint: disable=not-an-iterable
        best = -np.inf
        for j in range(k):
            if w[q, j] > threshold:
                v = values[idx[q, j]]
                if v > best:
                    best = v
        out[q] = best
    return out


def value_bound_on(
    idx: IntArray, weight: FloatArray, q_values: FloatArray, threshold: float
) -> FloatArray:
    """``max_{j | w_j(s) > threshold} Q(j)`` per query (Q,); ``max_j Q(j)`` where none is."""
    q = np.asarray(q_values, dtype=np.float64)
    local = _bound(
        np.ascontiguousarray(idx, dtype=np.int64),
        np.ascontiguousarray(weight, dtype=np.float64), np.append(q, -np.inf), float(threshold),
    )
    return np.asarray(np.where(np.isfinite(local), local, np.max(q)))
