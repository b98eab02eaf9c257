"""The compiled kernel statistics of AWR against the numpy reference (eq. (4.14), ch. 4.4.1)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.learn.regression.lwr import neighbour_weights
from ocskills.learn.regression.lwr_kernel import gather_dot, numba_threads
from ocskills.learn.value import Lawer, Transitions
from ocskills.learn.value.advantage_kernel import advantage_statistics_on, value_bound_on
from ocskills.learn.value.advantages import advantage_statistics, state_index, value_bound


def _data(n: int = 400, seed: int = 5) -> tuple[np.ndarray, np.ndarray]:
    """States on two clusters and advantages of O(1) with a trend (seeded)."""
    rng = np.random.default_rng(seed)
    s = np.vstack([rng.normal(0.0, 0.3, (n // 2, 2)), rng.normal(2.0, 0.3, (n - n // 2, 2))])
    return s, np.sin(3.0 * s[:, 0]) + 0.5 * rng.standard_normal(n)


@pytest.mark.parametrize("center", ["own", "query"])
def test_advantage_statistics_match_the_numpy_sums(center: str) -> None:
    """Mean and std of eq. (4.14) to round-off (the sums in another order), both readings."""
    s, adv = _data()
    index = state_index(s, np.array([0.4, 0.4]))
    near = neighbour_weights(index, s / index.bandwidth, k=30)
    ref = advantage_statistics(index, adv, center, near=near)
    got = advantage_statistics_on(*near, adv, center == "own")
    for a, b in zip(got, ref, strict=True):
        np.testing.assert_allclose(a, b, rtol=0, atol=1e-13)  # O(1) values
    # the readings differ here, so the flag is used
    other = advantage_statistics_on(*near, adv, center != "own")
    assert np.max(np.abs(other[1] - ref[1])) > 1e-3


def test_value_bound_equals_the_numpy_maximum_exactly() -> None:
    """A maximum has no round-off; queries far from the data fall back to max_i Q(i)."""
    s, q = _data()
    index = state_index(s, np.array([0.4, 0.4]))
    queries = np.vstack([s[::7], [[10.0, 10.0]]])  # the last one has no neighbour
    near = neighbour_weights(index, queries / index.bandwidth, k=30)
    ref = value_bound(index, queries, q, near=near)
    got = value_bound_on(*near, q, 1e-3)
    np.testing.assert_array_equal(got, ref)
    assert got[-1] == np.max(q)
    # a higher threshold leaves fewer samples: the bound cannot rise and does fall somewhere
    strict = value_bound_on(*near, q, 0.5)
    assert np.all(strict[:-1] <= got[:-1]) and np.any(strict[:-1] < got[:-1])


def test_gather_dot_and_thread_counts() -> None:
    """sum_j c_qj y_idx equals numpy's sum to round-off, on one thread as on two (seed 2)."""
    rng = np.random.default_rng(2)
    idx = rng.integers(0, 101, (500, 20))
    coef, y = rng.standard_normal((500, 20)), np.append(rng.standard_normal(100), 0.0)
    ref = np.sum(coef * y[idx], axis=1)
    with numba_threads(1):
        one = gather_dot(idx, coef, y)
    with numba_threads(2):
        two = gather_dot(idx, coef, y)
    np.testing.assert_allclose(one, ref, rtol=0, atol=1e-13)
    np.testing.assert_array_equal(one, two)  # each query's sum is the same on any thread
    with pytest.raises(ConfigError, match="threads must be a positive integer, got 0"):
        with numba_threads(0):
            pass


def test_lawer_threads_do_not_change_the_fit() -> None:
    """Two threads (searches and kernels) give the bits of one; bad counts are refused."""
    s, adv = _data(300)
    rng = np.random.default_rng(0)
    data = Transitions.flat(s[:-1], rng.uniform(-1, 1, (299, 1)), adv[:-1], s[1:],
                            np.zeros(299, dtype=bool))
    fits = []
    for threads in (1, 2):
        lawer = Lawer(2, [-1.0], [1.0], D=[3.0, 3.0], D_A=[2.0], tau=2.0, iterations=5,
                      seed=0, threads=threads)
        lawer.add(data)
        fits.append(lawer.fit().next_values)
    np.testing.assert_array_equal(fits[0], fits[1])
    with pytest.raises(ConfigError, match="threads must be a positive integer, got 0"):
        Lawer(2, [-1.0], [1.0], D=[3.0, 3.0], D_A=[2.0], threads=0)
