"""Kernel statistics of AWR (eq. (4.14), ch. 4.4.1) against brute-force sums over all data."""

from __future__ import annotations

import warnings

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.learn.value.advantages import (
    advantage_statistics,
    advantage_weights,
    kernel_mean,
    state_index,
    value_bound,
)

H = np.array([0.5, 0.8])  # kernel bandwidths: w_i(s) = exp(-|(s_i - s) / h|^2 / 2)


def _data(seed: int = 0, n: int = 30) -> tuple[np.ndarray, np.ndarray]:
    """States in [-1, 1]^2 and O(1) values (seeded)."""
    rng = np.random.default_rng(seed)
    return rng.uniform(-1.0, 1.0, (n, 2)), rng.standard_normal(n)


def _kernel(a: np.ndarray, b: np.ndarray, k: int | None = None,
            cutoff: float = 1e-6) -> np.ndarray:
    """Brute-force weights (len(a), len(b)): the ``k`` nearest of ``b`` above ``cutoff``."""
    d2 = np.sum(((a[:, None, :] - b[None, :, :]) / H) ** 2, axis=2)
    w = np.exp(-d2 / 2.0)
    w[w < cutoff] = 0.0
    if k is not None:
        far = np.argsort(d2, axis=1, kind="stable")[:, k:]
        np.put_along_axis(w, far, 0.0, axis=1)
    return w


def test_kernel_mean_with_weights_prior_and_neighbours_is_the_brute_force_sum() -> None:
    """(alpha_0 p + sum_i w_i u_i y_i) / (alpha_0 + sum_i w_i u_i), seed 0, round-off 1e-12."""
    s, _ = _data()
    rng = np.random.default_rng(1)
    y = rng.standard_normal((30, 2))
    u = rng.uniform(0.2, 2.0, 30)
    query = rng.uniform(-1.0, 1.0, (6, 2))
    index = state_index(s, H)
    for k in (None, 4):
        w = _kernel(query, s, k) * u
        p = np.array([0.3, -2.0])
        got = kernel_mean(index, query, y, u, prior_value=p, prior_weight=0.7, neighbours=k)
        ref = (0.7 * p + w @ y) / (0.7 + w.sum(axis=1))[:, None]
        np.testing.assert_allclose(got, ref, rtol=0, atol=1e-12)
        # the default prior value is 0
        got0 = kernel_mean(index, query, y, u, prior_weight=0.7, neighbours=k)
        np.testing.assert_allclose(got0, (w @ y) / (0.7 + w.sum(axis=1))[:, None],
                                   rtol=0, atol=1e-12)


def test_kernel_mean_normalizes_small_totals_and_returns_0_without_data() -> None:
    """A query 2 bandwidths away has total weight ~0.1 < 1: still the weighted mean; one
    beyond the cut-off has no data: 0 (no prior), computed without a 0/0."""
    s = np.array([[0.0, 0.0], [0.1, 0.0]])
    y = np.array([[1.0], [3.0]])
    index = state_index(s, H)
    query = np.array([[1.0, 0.0], [100.0, 0.0]])
    w = _kernel(query, s)
    assert 0.0 < w[0].sum() < 1.0 and w[1].sum() == 0.0
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        got = kernel_mean(index, query, y)
    np.testing.assert_allclose(got[0], (w[0] @ y) / w[0].sum(), rtol=1e-13)
    assert got[1, 0] == 0.0


def _statistics(s: np.ndarray, adv: np.ndarray, k: int | None) -> dict[str, np.ndarray]:
    """Brute-force m_A and both readings of sigma_A of eq. (4.14) at the data states."""
    w = _kernel(s, s, k)
    mean = w @ adv / w.sum(axis=1)
    own = np.sqrt(w @ (adv - mean) ** 2 / w.sum(axis=1))
    query = np.sqrt(np.maximum(w @ adv**2 / w.sum(axis=1) - mean**2, 0.0))
    return {"mean": mean, "own": own, "query": query}


@pytest.mark.parametrize("k", [None, 3])
def test_advantage_statistics_are_the_brute_force_sums_of_both_readings(k: int | None) -> None:
    """Random states (seed 0): the readings differ, each matches its sum to 1e-12."""
    s, adv = _data()
    adv = 0.01 * adv  # small advantages: sigma_A of order 0.01, far below 1
    index = state_index(s, H)
    ref = _statistics(s, adv, k)
    assert np.max(np.abs(ref["own"] - ref["query"])) > 1e-4
    for center in ("own", "query"):
        mean, std = advantage_statistics(index, adv, center, neighbours=k)
        np.testing.assert_allclose(mean, ref["mean"], rtol=0, atol=1e-12)
        np.testing.assert_allclose(std, ref[center], rtol=0, atol=1e-12)
    default = advantage_statistics(index, adv, neighbours=k)  # default reading: "own"
    np.testing.assert_allclose(default[1], ref["own"], rtol=0, atol=1e-12)


def test_unknown_variance_center_message_in_full() -> None:
    s, adv = _data()
    with pytest.raises(UnknownNameError,
                       match=r"^unknown variance center 'median'; valid variance center "
                             r"names: own, query$"):
        advantage_statistics(state_index(s, H), adv, "median")


def test_value_bound_is_the_brute_force_local_maximum() -> None:
    """max_{i | w_i(s) > 1e-3} Q(i) (the default threshold) per query, with k = 2 nearest;
    a query without data above the threshold falls back to max_i Q(i) (seed 2)."""
    s, q = _data(2)
    index = state_index(s, H)
    rng = np.random.default_rng(3)
    query = np.vstack([rng.uniform(-1.0, 1.0, (8, 2)), [[30.0, 0.0]]])
    for k in (None, 2):
        w = _kernel(query, s, k, cutoff=1e-3)
        local = np.where(w > 1e-3, q[None, :], -np.inf).max(axis=1)
        ref = np.where(np.isfinite(local), local, q.max())
        np.testing.assert_array_equal(value_bound(index, query, q, neighbours=k), ref)
    assert ref[-1] == q.max()
    assert len(np.unique(ref)) > 3  # per-query maxima, not one global number
    # a threshold between the weights changes the bound: 0.5 keeps fewer samples
    strict = value_bound(index, query[:-1], q, 0.5)
    w = _kernel(query[:-1], s)
    local = np.where(w > 0.5, q[None, :], -np.inf).max(axis=1)
    np.testing.assert_array_equal(strict, np.where(np.isfinite(local), local, q.max()))


def test_value_bound_needs_a_weight_strictly_above_the_threshold() -> None:
    """Given neighbour sets: a sample at exactly the threshold does not count (w > 0.001);
    padding (weight 0) never counts."""
    s, _ = _data()
    index = state_index(s, H)
    q = np.array([10.0, 1.0, 5.0])
    near = (np.array([[0, 1, 3], [2, 3, 3]]), np.array([[1e-3, 0.5, 0.0], [0.2, 0.0, 0.0]]))
    got = value_bound(index, np.zeros((2, 2)), q, near=near)
    np.testing.assert_array_equal(got, [1.0, 5.0])


def test_advantage_weights_at_zero_spread() -> None:
    """u = exp(tau (A - m) / sigma); where sigma = 0 the normalized advantage is 0 (u = 1),
    whatever A - m is, and without a 0/0 (tau = 1, exact for these values)."""
    adv, mean, std = np.array([1.0, 2.0, 3.0]), np.array([0.0, 0.0, 1.0]), np.array([0.0, 1.0, 2.0])
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        u = advantage_weights(adv, mean, std, 1.0)
    np.testing.assert_allclose(u, [1.0, np.exp(2.0), np.exp(1.0)], rtol=1e-15)
    with pytest.raises(ConfigError, match=r"^tau must be a finite number >= 0, got -1\.0$"):
        advantage_weights(adv, mean, std, -1.0)
