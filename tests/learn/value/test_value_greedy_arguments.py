"""Greedy operators: arguments, boundaries, ties, the lower bound and the random draws of CE."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.value import CrossEntropyMax, FiniteMax


class Quadratic:
    """``Q([s, a]) = -|a - s|^2`` (maximum 0 at ``a = s``)."""

    def predict(self, z: np.ndarray) -> np.ndarray:
        n_s = z.shape[1] // 2
        return -np.sum((z[:, n_s:] - z[:, :n_s]) ** 2, axis=1)


class Constant:
    """``Q = 0`` everywhere: every sampled action ties."""

    def predict(self, z: np.ndarray) -> np.ndarray:
        return np.zeros(z.shape[0])


def test_finite_max_checks_its_actions() -> None:
    with pytest.raises(ShapeError,
                       match=r"^actions must have shape \(any, any\), got shape \(3,\)$"):
        FiniteMax(np.zeros(3))
    with pytest.raises(ConfigError, match=r"^FiniteMax needs at least one action$"):
        FiniteMax(np.zeros((0, 2)))
    one = FiniteMax([[0.5]])  # type: ignore[arg-type]
    assert isinstance(one.actions, np.ndarray) and one.actions.dtype == np.float64
    assert one.n_a == 1


def test_ce_checks_its_settings_at_the_boundaries() -> None:
    lo, hi = np.array([-1.0]), np.array([1.0])
    with pytest.raises(ConfigError, match=r"^CrossEntropyMax needs finite action bounds$"):
        CrossEntropyMax(lo, np.array([np.inf]))
    msg = r"^CE needs iterations >= 1 and elite_fraction in \(0, 1\]$"
    for frac in (0.0, 1.0 + 1e-12, 1.5):
        with pytest.raises(ConfigError, match=msg):
            CrossEntropyMax(lo, hi, elite_fraction=frac)
    with pytest.raises(ConfigError, match=msg):
        CrossEntropyMax(lo, hi, iterations=0)
    with pytest.raises(ConfigError, match=r"^CE needs n_samples >= 1, got 0$"):
        CrossEntropyMax(lo, hi, n_samples=0)
    # the closed ends are valid: elite_fraction 1 (all samples), one sample, one iteration
    ce = CrossEntropyMax(lo, hi, n_samples=1, elite_fraction=1.0, iterations=1)
    assert (ce.n_samples, ce.n_elite, ce.iterations) == (1, 1, 1)
    # list bounds are stored as float arrays
    listed = CrossEntropyMax([-1.0, -2.0], [1.0, 2.0])  # type: ignore[arg-type]
    assert isinstance(listed.lower, np.ndarray) and isinstance(listed.upper, np.ndarray)
    np.testing.assert_array_equal(listed.lower, [-1.0, -2.0])
    np.testing.assert_array_equal(listed.upper, [1.0, 2.0])
    assert listed.n_a == 2 and listed.n_samples == 25


def test_ce_respects_the_lower_bound() -> None:
    """Optimum below the box: the Gaussian's samples are clipped at ``lower`` (seed 1)."""
    states = np.full((50, 1), -5.0)
    ce = CrossEntropyMax(np.array([-1.0]), np.array([1.0]))
    res = ce.maximize(Quadratic(), states, np.random.default_rng(1))
    assert np.all(res.actions >= -1.0) and np.all(res.actions <= 1.0)
    assert np.median(res.actions) < -0.8


def test_ce_keeps_the_first_of_tied_maxima_and_draws_exactly_its_samples() -> None:
    """Constant Q: the first uniform sample is kept (ties do not replace it); the generator
    then stands after ``N n_CE n_a`` uniforms and ``k_CE - 1`` sets of normals (seed 3)."""
    n, m, n_a = 4, 6, 2
    lo, hi = np.array([-1.0, 0.0]), np.array([1.0, 3.0])
    ce = CrossEntropyMax(lo, hi, n_samples=m, iterations=3)
    rng = np.random.default_rng(3)
    res = ce.maximize(Constant(), np.zeros((n, 1)), rng)
    ref = np.random.default_rng(3)
    first = ref.uniform(lo, hi, (n, m, n_a))
    np.testing.assert_array_equal(res.actions, first[:, 0])
    np.testing.assert_array_equal(res.values, np.zeros(n))
    for _ in range(ce.iterations - 1):
        ref.standard_normal((n, m, n_a))
    assert rng.random() == ref.random()  # the same position in the stream
