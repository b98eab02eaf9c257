"""The linear-quadratic toy of ch. 9: episode cost, known optimum, expected cost under noise."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.tasks import lq_toy


def test_the_optimum_is_w_star_with_cost_zero() -> None:
    assert lq_toy.expected_cost(lq_toy.W_STAR) == lq_toy.OPTIMAL_COST == 0.0
    assert lq_toy.expected_cost(lq_toy.W0) == pytest.approx(0.05, rel=1e-12)
    # any other point costs more (seed 0, 100 random points of the box)
    w = np.random.default_rng(0).uniform(0.0, 1.0, (100, 3))
    assert np.all(lq_toy.expected_cost(w) > 0.0)


def test_step_costs_of_noisy_parameters_average_to_j_plus_the_noise_term() -> None:
    """E[sum_t q_t] = J(w) + tr(A diag(sigma^2)) / 2 for w_t = w + eps_t; 20 000 roll-outs
    (seed 1) within 5 standard errors."""
    rng = np.random.default_rng(1)
    sigma = np.array([0.05, 0.1, 0.02])
    eps = rng.standard_normal((20_000, lq_toy.T, 3)) * sigma
    c = lq_toy.step_costs(lq_toy.W0 + eps).sum(axis=1)
    assert np.sum(lq_toy.toy_rollout(lq_toy.W0 + eps[0], rng).step_costs) == pytest.approx(c[0])
    expected = 0.05 + 0.5 * np.sum(np.diag(lq_toy.A) * sigma**2)
    assert abs(c.mean() - expected) < 5 * c.std(ddof=1) / np.sqrt(c.size)


def test_toy_rollout_has_no_final_cost_and_no_basis() -> None:
    out = lq_toy.toy_rollout(np.tile(lq_toy.W_STAR, (lq_toy.T, 1)), np.random.default_rng(0))
    assert out.final_cost == 0.0 and out.basis is None
    np.testing.assert_array_equal(out.step_costs, np.zeros(lq_toy.T))
