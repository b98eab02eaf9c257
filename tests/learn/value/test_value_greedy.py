"""Greedy operators: Cross-Entropy maximization vectorized over states, the thesis' n_CE / e_CE."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError
from ocskills.learn.value import CrossEntropyMax, FiniteMax


class Quadratic:
    """``Q([s, a]) = -|a - s|^2`` (maximum 0 at ``a = s``); counts its calls."""

    def __init__(self) -> None:
        self.calls: list[int] = []

    def predict(self, z: np.ndarray) -> np.ndarray:
        self.calls.append(z.shape[0])
        n_s = (z.shape[1]) // 2
        return -np.sum((z[:, n_s:] - z[:, :n_s]) ** 2, axis=1)


@pytest.mark.parametrize(("n_a", "n_ce", "e_ce"), [(1, 10, 3), (2, 25, 8), (3, 64, 19)])
def test_thesis_sample_counts(n_a: int, n_ce: int, e_ce: int) -> None:
    ce = CrossEntropyMax(-np.ones(n_a), np.ones(n_a))
    assert (ce.n_samples, ce.n_elite, ce.iterations) == (n_ce, e_ce, 3)


def test_ce_finds_the_maximum_for_all_states_in_three_queries() -> None:
    rng = np.random.default_rng(0)
    states = rng.uniform(-1, 1, (200, 2))
    q = Quadratic()
    ce = CrossEntropyMax(np.array([-2.0, -2.0]), np.array([2.0, 2.0]), n_samples=64)
    res = ce.maximize(q, states, rng)
    assert q.calls == [200 * 64] * 3  # one batched query per CE iteration
    # seed 0: three rounds of 64 samples shrink the Gaussian around the optimum
    err = np.linalg.norm(res.actions - states, axis=1)
    assert np.median(err) < 0.05 and err.max() < 0.3
    np.testing.assert_allclose(res.values, -(err**2), rtol=1e-12)  # value of the returned action
    # CE improves on its first (uniform) sample set: more iterations, better maxima
    one = CrossEntropyMax(np.array([-2.0, -2.0]), np.array([2.0, 2.0]), n_samples=64, iterations=1)
    worse = one.maximize(Quadratic(), states, np.random.default_rng(0))
    assert np.mean(res.values) > np.mean(worse.values)


def test_ce_respects_the_bounds() -> None:
    states = np.full((50, 1), 5.0)  # optimum outside the box [-1, 1]
    ce = CrossEntropyMax(np.array([-1.0]), np.array([1.0]))
    res = ce.maximize(Quadratic(), states, np.random.default_rng(1))
    assert np.all(res.actions <= 1.0) and np.all(res.actions >= -1.0)
    assert np.median(res.actions) > 0.8  # seed 1: the elites gather at the bound nearest 5


def test_finite_max_is_exact() -> None:
    acts = np.linspace(-1, 1, 21)[:, None]
    states = np.array([[0.3], [-0.7]])
    res = FiniteMax(acts).maximize(Quadratic(), states, np.random.default_rng(0))
    np.testing.assert_allclose(res.actions, states, atol=1e-15)


def test_ce_configuration_errors() -> None:
    with pytest.raises(ConfigError, match="n_CE"):
        CrossEntropyMax(-np.ones(4), np.ones(4))
    with pytest.raises(ConfigError, match="finite"):
        CrossEntropyMax(np.array([-np.inf]), np.array([1.0]))
    with pytest.raises(BoundsError,
                       match=r"action: lower bound 1 > upper bound -1 at index 0; each lower"):
        CrossEntropyMax(np.array([1.0]), np.array([-1.0]))
    with pytest.raises(ConfigError,
                       match=r"CE needs iterations >= 1 and elite_fraction in \(0, 1\]"):
        CrossEntropyMax(np.array([-1.0]), np.array([1.0]), iterations=0)
