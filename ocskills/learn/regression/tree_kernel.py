r"""Adaptive tree-based kernels (Sec. 7.4.1, eq. (7.5)) from an extra-trees ensemble.

An ensemble of ``M`` extremely randomized trees (compiled, :mod:`.extra_trees_kernel`, or
scikit-learn's ``ExtraTreesRegressor``) is fitted to the values ``V(s_i)`` of the data states;
the similarity of two states is the fraction of trees in which they fall into the same leaf,

.. math:: w_{ij} = \frac{1}{M} \sum_{k=1}^{M} \operatorname{isSameLeaf}(T_k, s_i, s_j).

With the one-hot leaf matrix ``F(s)`` (one column per leaf of every tree, ``M`` ones per row),
``W(A, B) = F(A) F(B)^T / M``: symmetric, positive semi-definite (a Gram matrix) and 1 on the
diagonal. ``K`` random splits are evaluated per node, one per candidate attribute (so at most
``min(K, n)`` for ``n`` state variables: ``max_features`` of scikit-learn), and a node with fewer
than ``n_min`` samples is not split (``min_samples_split``, as in
:class:`~ocskills.learn.regression.ExtraTreesRegression`).
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Protocol

import numpy as np
from scipy import sparse
from sklearn.ensemble import ExtraTreesRegressor

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

#: Who grows the trees: our compiled extra-trees (default) or scikit-learn's (the reference).
TREE_BACKENDS = ("compiled", "sklearn")


class Forest(Protocol):
    """A fitted ensemble that maps states to the global index of their leaf in every tree."""

    def apply(self, states: FloatArray) -> np.ndarray:
        """Leaf node indices, shape (Q, M), tree ``t``'s nodes offset by its first column."""
        ...


@dataclass(frozen=True)
class SklearnForest:
    """scikit-learn's fitted ``ExtraTreesRegressor`` as a :class:`Forest`."""

    regressor: ExtraTreesRegressor
    offsets: np.ndarray

    def apply(self, states: FloatArray) -> np.ndarray:
        """Each fitted tree's ``tree_.apply`` (without the ensemble's dispatch), offset."""
        s = np.ascontiguousarray(states, dtype=np.float32)
        return np.column_stack(
            [tree.tree_.apply(s) for tree in self.regressor.estimators_]
        ) + self.offsets[None, :]


@dataclass(frozen=True)
class TreeKernel:
    """A fitted tree kernel (module docstring).

    Attributes
    ----------
    forest : Forest
        The fitted ensemble (``apply`` gives global leaf indices).
    offsets : ndarray of int, shape (M,)
        Column of node 0 of each tree in the one-hot leaf matrix.
    n_columns : int
        Total number of nodes over the trees (columns of :meth:`leaves`).
    n_inputs : int
        State dimension ``n``.
    data : ndarray, shape (N, n), optional
        A copy of the states the trees were fitted on; :meth:`matrix` reuses their leaf
        matrix ``F(data)^T`` (computed once here) whenever ``B`` equals these states.
    """

    forest: Forest
    offsets: np.ndarray
    n_columns: int
    n_inputs: int
    data: FloatArray | None = None
    _data_leaves: tuple[sparse.csr_matrix, sparse.csr_matrix] | None = field(
        default=None, init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        if self.data is not None:
            f = self.leaves(self.data)
            object.__setattr__(self, "_data_leaves", (f, f.T.tocsr()))

    @property
    def n_trees(self) -> int:
        """``M``."""
        return int(self.offsets.shape[0])

    def leaves(self, states: FloatArray) -> sparse.csr_matrix:
        """One-hot leaf matrix ``F`` (Q, n_columns) of states (Q, n): ``M`` ones per row."""
        s = check_array("states", states, (None, self.n_inputs))
        nodes = self.forest.apply(s)
        q = s.shape[0]
        m = self.n_trees
        return sparse.csr_matrix(
            (np.ones(q * m), nodes.reshape(-1), np.arange(0, q * m + 1, m)),
            shape=(q, self.n_columns),
        )

    def _leaves_pair(self, states: FloatArray) -> tuple[sparse.spmatrix, sparse.spmatrix]:
        """``F(states)`` (Q, n_columns) and its transpose, cached for the fitted states."""
        d = self.data
        if self._data_leaves is not None and d is not None and np.shape(states) == d.shape \
                and np.array_equal(states, d):
            return self._data_leaves
        f = self.leaves(states)
        return f, f.T

    def matrix(self, a: FloatArray, b: FloatArray | None = None) -> sparse.csr_matrix:
        """``W(A, B)`` of eq. (7.5), sparse (Q_a, Q_b) (``B = A`` when omitted).

        The entries are counts of shared leaves over ``M`` (sums of ones), so the product is
        exact whichever way it is formed.
        """
        fa, fa_t = self._leaves_pair(a)
        fb_t = fa_t if b is None else self._leaves_pair(b)[1]
        return sparse.csr_matrix((fa @ fb_t) / float(self.n_trees))


def fit_tree_kernel(
    states: FloatArray,
    values: FloatArray,
    n_trees: int = 80,
    k: int = 20,
    n_min: int = 7,
    seed: int = 0,
    backend: str = "compiled",
) -> TreeKernel:
    """Fit the ensemble to ``V(s_i)`` and return its kernel (module docstring).

    Parameters
    ----------
    states : ndarray, shape (N, n)
        Data states ``s_i``.
    values : ndarray, shape (N,)
        ``V(s_i)``.
    n_trees : int
        ``M`` (80 in Sec. 7.5.1.1).
    k : int
        ``K`` random splits per node (20).
    n_min : int
        Smallest node that is split (7; 8 for the 2-link tasks).
    seed : int
        Seed of the tree randomization.
    backend : {"compiled", "sklearn"}
        Our compiled extra-trees (:mod:`.extra_trees_kernel`) or scikit-learn's; they draw
        different random numbers, so the kernels differ for one seed.

    Raises
    ------
    ConfigError
        For ``n_trees < 1``, ``k < 1``, ``n_min < 2``, no data or an unknown backend.
    ShapeError, NonFiniteError
        Malformed states or values.
    """
    s = check_array("states", states, (None, None))
    v = check_array("values", values, (s.shape[0],))
    if s.shape[0] == 0:
        raise ConfigError("a tree kernel needs at least one data state")
    if n_trees < 1 or k < 1 or n_min < 2:
        raise ConfigError(
            f"tree kernel needs M >= 1, K >= 1 and n_min >= 2, got {n_trees=}, {k=}, {n_min=}"
        )
    if backend not in TREE_BACKENDS:
        raise ConfigError(f"unknown tree backend {backend!r}; valid: {', '.join(TREE_BACKENDS)}")
    if backend == "compiled":
        from ocskills.learn.regression.extra_trees_kernel import grow_forest

        grown = grow_forest(s, v, n_trees, min(int(k), s.shape[1]), n_min, seed)
        return TreeKernel(grown, grown.offsets, grown.node_count, s.shape[1], s.copy())
    regressor = ExtraTreesRegressor(
        n_estimators=int(n_trees), max_features=min(int(k), s.shape[1]),
        min_samples_split=int(n_min), random_state=int(seed), n_jobs=1,
    )
    regressor.fit(s, v)
    counts = np.array([t.tree_.node_count for t in regressor.estimators_], dtype=np.int64)
    offsets = np.concatenate([[0], np.cumsum(counts)[:-1]])
    return TreeKernel(SklearnForest(regressor, offsets), offsets, int(counts.sum()), s.shape[1],
                      s.copy())
