r"""Compiled extremely randomized trees for the tree kernel of eq. (7.5) (numba).

Geurts, Ernst and Wehenkel's extra-trees for regression, as scikit-learn's
``ExtraTreesRegressor(max_features=K, min_samples_split=n_min, bootstrap=False)`` grows them: a
node of the sample set ``S`` is a leaf if ``|S| < n_min`` or the outputs in ``S`` are constant;
otherwise up to ``K`` attributes that are not constant in ``S`` are drawn at random without
replacement, each with a cut point drawn uniformly in ``[min_S a, max_S a)``, and the cut with the
largest variance reduction is taken, equivalently the largest

.. math:: \frac{(\sum_{i \in S_l} y_i)^2}{|S_l|} + \frac{(\sum_{i \in S_r} y_i)^2}{|S_r|},

``S_l = {i : s_{i,a} <= c}``; a cut that leaves one side empty is not a candidate, and a node
without a candidate is a leaf. Only the trees' structure is kept (the kernel needs the leaf of
every state, not the leaf values).

Why our own: the tree kernel is refitted ``N_opt / M_opt`` times per FQI iteration and per
template on a few hundred samples, where scikit-learn spends about 1 ms per tree on cloning and
parameter validation, i.e. more than two thirds of MT-Tree's run time (README, "LAWER for motion
templates"); the loops here cost microseconds per tree. scikit-learn stays available as the
reference (``backend="sklearn"`` of :func:`~ocskills.learn.regression.fit_tree_kernel`). The two
draw different random numbers, so their trees differ; the tests check the rules above on both.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocskills.core.numba_cache import njit
from ocskills.core.types import FloatArray

#: Attributes whose range in a node is at most this are constant (scikit-learn's
#: ``FEATURE_THRESHOLD``).
FEATURE_THRESHOLD = 1e-7


@njit(cache=True)
def _best_cut(x: np.ndarray, y: np.ndarray, rows: np.ndarray, k: int) -> tuple[int, float]:
    """Best of up to ``k`` random cuts of the node ``rows``: (attribute, cut) or (-1, 0)."""
    n = x.shape[1]
    m = rows.shape[0]
    best, best_a, best_c = -np.inf, -1, 0.0
    found = 0
    for a in np.random.permutation(n):
        if found >= k:
            break
        lo, hi = np.inf, -np.inf
        for r in rows:
            v = x[r, a]
            lo = min(lo, v)
            hi = max(hi, v)
        if hi <= lo + FEATURE_THRESHOLD:
            continue
        found += 1
        c = lo + np.random.random() * (hi - lo)
        if c >= hi:
            c = lo
        n_l, s_l, s_r = 0, 0.0, 0.0
        for r in rows:
            if x[r, a] <= c:
                n_l += 1
                s_l += y[r]
            else:
                s_r += y[r]
        if n_l == 0 or n_l == m:
            continue
        score = s_l * s_l / n_l + s_r * s_r / (m - n_l)
        if score > best:
            best, best_a, best_c = score, a, c
    return best_a, best_c


@njit(cache=True)
def _grow(x: np.ndarray, y: np.ndarray, k: int, n_min: int, feature: np.ndarray,
          cut: np.ndarray, left: np.ndarray) -> int:
    """Grow one tree into the node arrays (children ``left[i]`` and ``left[i] + 1``)."""
    n_rows = x.shape[0]
    order = np.arange(n_rows)
    stack = np.empty((2 * n_rows + 1, 3), dtype=np.int64)  # node, first row, end row
    stack[0, 0], stack[0, 1], stack[0, 2] = 0, 0, n_rows
    top, count = 1, 1
    while top > 0:
        top -= 1
        node, start, end = stack[top, 0], stack[top, 1], stack[top, 2]
        feature[node], left[node], cut[node] = -1, -1, 0.0
        rows = order[start:end]
        if end - start < n_min:
            continue
        y_lo, y_hi = np.inf, -np.inf
        for r in rows:
            y_lo = min(y_lo, y[r])
            y_hi = max(y_hi, y[r])
        if y_hi <= y_lo:
            continue
        a, c = _best_cut(x, y, rows, k)
        if a < 0:
            continue
        i, j = start, end - 1  # partition order[start:end]: x <= c first
        while i <= j:
            if x[order[i], a] <= c:
                i += 1
            else:
                order[i], order[j] = order[j], order[i]
                j -= 1
        feature[node], cut[node], left[node] = a, c, count
        stack[top, 0], stack[top, 1], stack[top, 2] = count, start, i
        stack[top + 1, 0], stack[top + 1, 1], stack[top + 1, 2] = count + 1, i, end
        top += 2
        count += 2
    return count


@njit(cache=True)
def _grow_forest(x: np.ndarray, y: np.ndarray, n_trees: int, k: int, n_min: int, seed: int
                 ) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """All trees, node arrays concatenated: feature, cut, left (tree-local), node counts."""
    np.random.seed(seed)
    size = 2 * x.shape[0]
    feature = np.empty(n_trees * size, dtype=np.int64)
    cut = np.empty(n_trees * size)
    left = np.empty(n_trees * size, dtype=np.int64)
    counts = np.empty(n_trees, dtype=np.int64)
    at = 0
    for t in range(n_trees):
        counts[t] = _grow(x, y, k, n_min, feature[at:], cut[at:], left[at:])
        at += counts[t]
    return feature[:at], cut[:at], left[:at], counts


@njit(cache=True)
def _apply(x: np.ndarray, feature: np.ndarray, cut: np.ndarray, left: np.ndarray,
           offsets: np.ndarray) -> np.ndarray:
    """Global node index of the leaf of every row in every tree, shape (Q, M)."""
    out = np.empty((x.shape[0], offsets.shape[0]), dtype=np.int64)
    for q in range(x.shape[0]):
        for t in range(offsets.shape[0]):
            base = offsets[t]
            node = 0
            while left[base + node] >= 0:
                a = feature[base + node]
                node = left[base + node] + (0 if x[q, a] <= cut[base + node] else 1)
            out[q, t] = base + node
    return out


@dataclass(frozen=True)
class CompiledForest:
    """The trees of :func:`grow_forest` as flat node arrays.

    Attributes
    ----------
    feature : ndarray of int, shape (n_nodes,)
        Cut attribute of each node (-1 for a leaf).
    cut : ndarray, shape (n_nodes,)
        Cut point (``s_a <= cut`` goes to the left child).
    left : ndarray of int, shape (n_nodes,)
        Tree-local index of the left child (the right one follows it); -1 for a leaf.
    offsets : ndarray of int, shape (M,)
        Index of each tree's root in the flat arrays.
    """

    feature: np.ndarray
    cut: FloatArray
    left: np.ndarray
    offsets: np.ndarray

    @property
    def node_count(self) -> int:
        """Nodes over all trees."""
        return int(self.feature.shape[0])

    def apply(self, states: FloatArray) -> np.ndarray:
        """Global node index of each state's leaf in every tree, shape (Q, M)."""
        x = np.ascontiguousarray(states, dtype=np.float64)
        return _apply(x, self.feature, self.cut, self.left, self.offsets)


def grow_forest(states: FloatArray, values: FloatArray, n_trees: int, k: int, n_min: int,
                seed: int) -> CompiledForest:
    """``n_trees`` extra-trees on ``(states (N, n), values (N,))`` (module docstring).

    Inputs are assumed checked (:func:`~ocskills.learn.regression.fit_tree_kernel` does);
    ``seed`` fixes the trees (numba's generator, one thread).
    """
    x = np.ascontiguousarray(states, dtype=np.float64)
    y = np.ascontiguousarray(values, dtype=np.float64)
    feature, cut, left, counts = _grow_forest(x, y, int(n_trees), int(k), int(n_min),
                                              int(seed) % (2**32))
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]]).astype(np.int64)
    return CompiledForest(feature, cut, left, offsets)
