"""The tree kernel of eq. (7.5): scikit-learn's own leaves, one tree, the cache, defaults, messages.

Written against the surviving mutants of ``make mutation`` on ``tree_kernel.py`` (README,
Development): the kernel against a brute force from scikit-learn's per-tree ``apply`` (not
through our offsets), the smallest valid ensemble (``M = 1``, ``K = 1``, ``n_min = 2``), the
fitted states' leaves computed once, the thesis' defaults (Sec. 7.5.1.1), messages in full.
"""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.regression.tree_kernel import (
    TREE_BACKENDS,
    Forest,
    SklearnForest,
    TreeKernel,
    fit_tree_kernel,
)

RNG = np.random.default_rng(8)
S = RNG.uniform(-1.0, 1.0, (40, 2))
V = np.sin(3.0 * S[:, 0]) + S[:, 1] ** 2
OTHER = RNG.uniform(-1.0, 1.0, (5, 2))


def shared_leaf_fraction(la: np.ndarray, lb: np.ndarray) -> np.ndarray:
    """``mean_k [leaf_k(a) = leaf_k(b)]`` for per-tree leaf ids (Q_a, M) and (Q_b, M)."""
    return np.mean(la[:, None, :] == lb[None, :, :], axis=2)


def test_sklearn_kernel_against_sklearns_own_leaves() -> None:
    # brute force from each fitted tree's apply (local node ids, no offsets): exact to 1e-12;
    # the global ids of tree t lie in its own column block [offset_t, offset_t + nodes_t)
    kern = fit_tree_kernel(S, V, n_trees=15, n_min=5, seed=2, backend="sklearn")
    forest = kern.forest
    assert isinstance(forest, SklearnForest)
    trees = forest.regressor.estimators_
    local = np.column_stack([t.tree_.apply(S.astype(np.float32)) for t in trees])
    other = np.column_stack([t.tree_.apply(OTHER.astype(np.float32)) for t in trees])
    np.testing.assert_allclose(kern.matrix(S).toarray(), shared_leaf_fraction(local, local),
                               atol=1e-12)
    np.testing.assert_allclose(kern.matrix(OTHER, S).toarray(),
                               shared_leaf_fraction(other, local), atol=1e-12)
    ids = forest.apply(S)
    counts = np.array([t.tree_.node_count for t in trees])
    assert np.all(ids >= kern.offsets) and np.all(ids < kern.offsets + counts)
    np.testing.assert_array_equal(kern.offsets, np.r_[0, np.cumsum(counts)[:-1]])


@pytest.mark.parametrize("backend", TREE_BACKENDS)
def test_one_tree_one_split_candidate(backend: str) -> None:
    # M = 1, K = 1, n_min = 2 are valid: w is 1 for states in one leaf, 0 otherwise (exact)
    kern = fit_tree_kernel(S, V, n_trees=1, k=1, n_min=2, seed=0, backend=backend)
    leaves = kern.forest.apply(S)
    np.testing.assert_array_equal(kern.matrix(S).toarray(), leaves[:, :1] == leaves[:, 0])
    assert kern.n_trees == 1


@pytest.mark.parametrize("backend", TREE_BACKENDS)
def test_fitted_kernel_keeps_its_states_and_width(backend: str) -> None:
    # the kernel holds a copy of the fitted states and their width n, so wrong-width states
    # get our message; the same seed grows the same trees (exact)
    kern = fit_tree_kernel(S, V, n_trees=5, n_min=5, seed=3, backend=backend)
    assert kern.data is not None and kern.data is not S
    np.testing.assert_array_equal(kern.data, S)
    assert kern.n_inputs == 2
    again = fit_tree_kernel(S, V, n_trees=5, n_min=5, seed=3, backend=backend)
    np.testing.assert_array_equal(kern.matrix(OTHER, S).toarray(),
                                  again.matrix(OTHER, S).toarray())
    with pytest.raises(ShapeError, match=r"^states must have shape \(any, 2\), got shape "
                                         r"\(2, 3\)$"):
        kern.matrix(np.zeros((2, 3)))


def test_sklearn_reference_gets_m_k_n_min_and_seed() -> None:
    # the reference ensemble is ExtraTreesRegressor(n_estimators=M, max_features=min(K, n),
    # min_samples_split=n_min, random_state=seed)
    for k, features in ((1, 1), (5, 2)):
        forest = fit_tree_kernel(S, V, n_trees=3, k=k, n_min=6, seed=4, backend="sklearn").forest
        assert isinstance(forest, SklearnForest)
        params = forest.regressor.get_params()
        assert (params["n_estimators"], params["max_features"], params["min_samples_split"],
                params["random_state"]) == (3, features, 6, 4)


class CountingForest:
    """A :class:`Forest` that records the states it is applied to."""

    def __init__(self, forest: Forest) -> None:
        self.forest = forest
        self.calls: list[tuple[int, ...]] = []

    def apply(self, states: FloatArray) -> np.ndarray:
        """The wrapped forest's leaves; the call is recorded."""
        self.calls.append(np.shape(states))
        return self.forest.apply(states)


def test_the_fitted_states_leaves_are_computed_once() -> None:
    # with data, F(data) is computed at construction only: W(data) and W(A, data) reuse it,
    # W(A) of other states computes F(A) once; the kernel is the uncached one (exact)
    fitted = fit_tree_kernel(S, V, n_trees=10, n_min=5, seed=1)
    forest = CountingForest(fitted.forest)
    kern = TreeKernel(forest, fitted.offsets, fitted.n_columns, fitted.n_inputs, S.copy())
    plain = TreeKernel(fitted.forest, fitted.offsets, fitted.n_columns, fitted.n_inputs)
    assert forest.calls == [(40, 2)]
    np.testing.assert_array_equal(kern.matrix(S).toarray(), plain.matrix(S).toarray())
    assert forest.calls == [(40, 2)]
    np.testing.assert_array_equal(kern.matrix(OTHER, S).toarray(),
                                  plain.matrix(OTHER, S).toarray())
    assert forest.calls == [(40, 2), (5, 2)]
    np.testing.assert_array_equal(kern.matrix(OTHER).toarray(), plain.matrix(OTHER).toarray())
    assert forest.calls == [(40, 2), (5, 2), (5, 2)]


def test_defaults_are_the_thesis_settings() -> None:
    # M = 80, K = 20, n_min = 7, seed 0 (Sec. 7.5.1.1): the same kernel as the explicit call,
    # bit for bit; on 21 state variables K = 20 < n matters (a K of 21 would try every one)
    s = np.random.default_rng(9).uniform(-1.0, 1.0, (30, 21))
    v = np.sin(2.0 * s[:, 0]) + s[:, 20]
    kern = fit_tree_kernel(s, v)
    explicit = fit_tree_kernel(s, v, 80, 20, 7, 0)
    assert kern.n_trees == 80
    np.testing.assert_array_equal(kern.matrix(s).toarray(), explicit.matrix(s).toarray())
    assert np.any(kern.matrix(s).toarray() != fit_tree_kernel(s, v, 80, 21, 7, 0)
                  .matrix(s).toarray())


def test_messages() -> None:
    s = np.zeros((3, 2))
    with pytest.raises(ShapeError, match=r"^states must have shape \(any, any\), got shape "
                                         r"\(3,\)$"):
        fit_tree_kernel(np.zeros(3), np.zeros(3))
    with pytest.raises(ShapeError, match=r"^values must have shape \(3,\), got shape \(4,\)$"):
        fit_tree_kernel(s, np.zeros(4))
    with pytest.raises(ConfigError, match=r"^a tree kernel needs at least one data state$"):
        fit_tree_kernel(np.zeros((0, 2)), np.zeros(0))
    for bad in ({"n_trees": 0}, {"k": 0}, {"n_min": 1}):
        with pytest.raises(ConfigError, match=r"^tree kernel needs M >= 1, K >= 1 and "
                                              r"n_min >= 2, got n_trees="):
            fit_tree_kernel(s, np.zeros(3), **bad)  # type: ignore[arg-type]
    kern = fit_tree_kernel(S, V, n_trees=2)
    with pytest.raises(ShapeError, match=r"^states must have shape \(any, 2\), got shape "
                                         r"\(2, 3\)$"):
        kern.matrix(np.zeros((2, 3)))
