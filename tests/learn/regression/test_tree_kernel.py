"""The adaptive tree-based kernel of eq. (7.5): definition, Gram properties, adaptation to V."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.regression.tree_kernel import TREE_BACKENDS, TreeKernel, fit_tree_kernel

backends = pytest.mark.parametrize("backend", TREE_BACKENDS)


def fitted(seed: int = 0, n: int = 60, backend: str = "compiled"
           ) -> tuple[np.ndarray, TreeKernel]:
    rng = np.random.default_rng(seed)
    s = rng.uniform(-1.0, 1.0, (n, 2))
    v = np.sin(3.0 * s[:, 0]) + s[:, 1] ** 2
    return s, fit_tree_kernel(s, v, n_trees=20, k=20, n_min=7, seed=seed, backend=backend)


@backends
def test_kernel_is_the_fraction_of_shared_leaves(backend: str) -> None:
    # brute force over pairs from forest.apply (the definition of eq. (7.5)); exact to 1e-12
    s, kern = fitted(backend=backend)
    leaves = kern.forest.apply(s)
    brute = np.mean(leaves[:, None, :] == leaves[None, :, :], axis=2)
    np.testing.assert_allclose(kern.matrix(s).toarray(), brute, atol=1e-12)
    other = np.random.default_rng(5).uniform(-1.0, 1.0, (7, 2))
    cross = np.mean(kern.forest.apply(other)[:, None, :] == leaves[None, :, :], axis=2)
    np.testing.assert_allclose(kern.matrix(other, s).toarray(), cross, atol=1e-12)


@backends
def test_cached_data_leaves_give_the_uncached_kernel_exactly(backend: str) -> None:
    # W(A, data) from the leaves cached at the fit equals W built from scratch (a kernel of the
    # same forest without data), bit for bit (counts of ones / M); states that differ from the
    # data in one entry, or the caller's array mutated after the fit, must not use the cache
    s, kern = fitted(backend=backend)
    plain = TreeKernel(kern.forest, kern.offsets, kern.n_columns, kern.n_inputs)
    other = np.random.default_rng(5).uniform(-1.0, 1.0, (7, 2))
    near = s.copy()
    near[3, 1] += 0.5
    for a, b in [(s, None), (other, s), (s, s), (s, other), (near, s), (s, near), (near, None)]:
        np.testing.assert_array_equal(kern.matrix(a, b).toarray(), plain.matrix(a, b).toarray())
    leaves = kern.forest.apply(near)
    brute = np.mean(leaves[:, None, :] == kern.forest.apply(s)[None, :, :], axis=2)
    np.testing.assert_allclose(kern.matrix(near, s).toarray(), brute, atol=1e-12)
    s[:] = 0.0  # the kernel keeps its own copy of the fitted states
    np.testing.assert_array_equal(kern.matrix(other, kern.data).toarray(),
                                  plain.matrix(other, kern.data).toarray())
    assert kern.data is not None and not np.array_equal(kern.data, s)


@backends
@pytest.mark.parametrize("seed", [0, 1, 2])
def test_symmetric_psd_unit_diagonal(seed: int, backend: str) -> None:
    # W = F F^T / M: symmetric to round-off, eigenvalues >= -1e-10, diagonal exactly 1,
    # entries multiples of 1/M in [0, 1]
    s, kern = fitted(seed, backend=backend)
    w = kern.matrix(s).toarray()
    np.testing.assert_allclose(w, w.T, atol=1e-14)
    assert np.linalg.eigvalsh(w).min() > -1e-10
    np.testing.assert_array_equal(np.diag(w), np.ones(s.shape[0]))
    assert w.min() >= 0.0 and w.max() <= 1.0
    np.testing.assert_allclose(w * 20, np.round(w * 20), atol=1e-12)


@backends
def test_kernel_follows_the_value_function(backend: str) -> None:
    # Nodes are split only while V is not constant on them (exact, no tolerance):
    # a constant V leaves the root unsplit, w = 1 everywhere; V a step at x = 0 splits until
    # every leaf lies on one side, so w = 0 across the step (and > 0 on each side).
    rng = np.random.default_rng(3)
    s = rng.uniform(-1.0, 1.0, (40, 2))
    flat = fit_tree_kernel(s, np.full(40, 2.0), n_trees=30, n_min=2, seed=1,
                           backend=backend).matrix(s)
    np.testing.assert_array_equal(flat.toarray(), 1.0)
    side = s[:, 0] > 0
    w = fit_tree_kernel(s, side.astype(float), n_trees=30, n_min=2, seed=1,
                        backend=backend).matrix(s).toarray()
    same = side[:, None] == side[None, :]
    np.testing.assert_array_equal(w[~same], 0.0)
    assert w[same].mean() > 0.1


@pytest.mark.parametrize("n_min", [2, 5, 9])
def test_compiled_leaves_follow_the_splitting_rule(n_min: int) -> None:
    # Exact rules of extra-trees (no tolerance): with continuous V no node of >= n_min samples
    # stays a leaf (its outputs are not constant and a cut exists), and no cut leaves a child
    # without training samples, so every leaf holds 1 .. n_min - 1 training states; the same
    # seed grows the same trees
    rng = np.random.default_rng(7)
    s = rng.uniform(-1.0, 1.0, (150, 3))
    v = np.sin(3.0 * s[:, 0]) + s[:, 1] * s[:, 2]
    kern = fit_tree_kernel(s, v, n_trees=10, n_min=n_min, seed=4)
    forest = kern.forest
    leaf_nodes = np.flatnonzero(forest.left < 0)  # type: ignore[attr-defined]
    ends = np.append(kern.offsets[1:], kern.n_columns)
    for t in range(kern.n_trees):
        counts = np.bincount(forest.apply(s)[:, t], minlength=kern.n_columns)
        mine = leaf_nodes[(leaf_nodes >= kern.offsets[t]) & (leaf_nodes < ends[t])]
        assert mine.size > 1 and np.all(counts[mine] >= 1) and np.all(counts[mine] < n_min)
    again = fit_tree_kernel(s, v, n_trees=10, n_min=n_min, seed=4)
    np.testing.assert_array_equal(again.forest.apply(s), forest.apply(s))


def test_compiled_and_sklearn_trees_have_one_distribution() -> None:
    # Both grow extra-trees by the same rule (K >= n: one random cut per non-constant
    # attribute, the best variance reduction), from different random numbers: the kernels
    # averaged over 2000 trees agree within Monte-Carlo error (each entry a mean of 2000
    # Bernoulli draws: standard error <= 0.011 per backend; bound 0.06 over the 435 pairs).
    # V depends on x0 only, so a cut chosen without the score (x1 half the time) gives a
    # kernel far wider along x0 and fails this.
    rng = np.random.default_rng(11)
    s = rng.uniform(-1.0, 1.0, (30, 2))
    v = np.sin(4.0 * s[:, 0])
    w = [fit_tree_kernel(s, v, n_trees=2000, k=20, n_min=4, seed=3, backend=b)
         .matrix(s).toarray() for b in TREE_BACKENDS]
    assert np.abs(w[0] - w[1]).max() < 0.06


def test_bad_input() -> None:
    s = np.zeros((3, 2))
    with pytest.raises(ConfigError, match="n_min >= 2"):
        fit_tree_kernel(s, np.zeros(3), n_min=1)
    with pytest.raises(ConfigError, match="at least one data state"):
        fit_tree_kernel(np.zeros((0, 2)), np.zeros(0))
    with pytest.raises(ConfigError, match="unknown tree backend 'gpu'; valid: compiled, sklearn"):
        fit_tree_kernel(s, np.zeros(3), backend="gpu")
    with pytest.raises(ShapeError, match="values"):
        fit_tree_kernel(s, np.zeros(4))
    _, kern = fitted()
    with pytest.raises(ShapeError, match="states"):
        kern.matrix(np.zeros((2, 3)))
