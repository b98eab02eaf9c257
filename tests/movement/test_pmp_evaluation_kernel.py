"""The compiled evaluation of affine laws against the numpy reference path."""

from __future__ import annotations

from typing import Any

import numpy as np
import pytest

from ocskills.core.exceptions import ShapeError
from ocskills.movement import (
    affine_policy_moments,
    affine_policy_rollout_costs,
    expected_affine_policy_cost,
    simulate_affine_policy,
)
from ocskills.movement.pmp.evaluation import AffineLawEvaluator


def _system(seed: int, T: int = 30, n_x: int = 3, n_u: int = 2) -> dict[str, Any]:
    rng = np.random.default_rng(seed)
    return dict(
        A=np.eye(n_x) + 0.1 * rng.standard_normal((T, n_x, n_x)),
        B=rng.standard_normal((T, n_x, n_u)),
        c=rng.standard_normal((T, n_x)),
        K=np.swapaxes(0.3 * rng.standard_normal((T, n_x, n_u)), 1, 2),  # non-contiguous
        k=rng.standard_normal((T, n_u)),
        x0=rng.standard_normal(n_x),
        state_weights=rng.uniform(0.0, 2.0, (T + 1, n_x)),
        x_ref=rng.standard_normal((T + 1, n_x)),
        control_weights=rng.uniform(0.1, 1.0, (T, n_u)),
    )


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_rollout_costs_match_the_reference(seed: int) -> None:
    """Costs and states to 1e-12 relative (seeds 0-2, 5 noisy roll-outs).

    Each path's states are its own roll-outs bit for bit: ``compiled`` is passed on to
    :func:`simulate_affine_policy` (its two paths differ by up to ~1.6e-12 on these seeds with
    this machine's numpy and numba, so states of the other path would not pass).
    """
    s = _system(seed)
    noise = np.random.default_rng(seed + 10).standard_normal((5, 30, 2))
    costs, X = affine_policy_rollout_costs(noise=noise, **s)
    ref_costs, ref_X = affine_policy_rollout_costs(noise=noise, compiled=False, **s)
    assert costs == pytest.approx(ref_costs, rel=1e-12)
    assert X == pytest.approx(ref_X, rel=1e-12, abs=1e-12)
    law = {key: s[key] for key in ("A", "B", "c", "K", "k", "x0")}
    for compiled, states in ((True, X), (False, ref_X)):
        np.testing.assert_array_equal(
            states, simulate_affine_policy(**law, noise=noise, compiled=compiled)[0])
    W, G, H = s["state_weights"], s["x_ref"], s["control_weights"]
    U = s["k"][None] + np.einsum("tux,ntx->ntu", s["K"], X[:, :-1]) + noise
    by_hand = np.sum(W * (X - G) ** 2, axis=(1, 2)) + np.sum(H * U**2, axis=(1, 2))
    assert costs == pytest.approx(by_hand, rel=1e-12)


@pytest.mark.parametrize("seed", [0, 1, 2])
@pytest.mark.parametrize("std", [0.0, 0.7, (0.5, 2.0)])
def test_expected_cost_matches_the_reference(seed: int, std: float | tuple[float, ...]) -> None:
    """E[C] of the kernel to 1e-12 relative of the numpy moments (seeds 0-2)."""
    s = _system(seed)
    compiled = expected_affine_policy_cost(control_std=std, **s)
    reference = expected_affine_policy_cost(control_std=std, compiled=False, **s)
    assert compiled == pytest.approx(reference, rel=1e-12)


def test_expected_cost_is_the_mean_of_many_rollouts() -> None:
    """Monte-Carlo check of the compiled E[C]: 40000 roll-outs, 4 standard errors (seed 5)."""
    s = _system(5, T=10)
    std = np.array([0.5, 1.5])
    noise = np.random.default_rng(6).standard_normal((40000, 10, 2)) * std
    costs, _ = affine_policy_rollout_costs(noise=noise, **s)
    expected = expected_affine_policy_cost(control_std=std, **s)
    assert abs(costs.mean() - expected) < 4 * costs.std() / np.sqrt(costs.size)
    mu, _ = affine_policy_moments(s["A"], s["B"], s["c"], s["K"], s["k"], s["x0"], std)
    noise_free = expected_affine_policy_cost(**s)
    assert noise_free < expected  # the noise adds tr(W Sigma) and tr(H K Sigma K^T + H sigma^2)
    assert mu.shape == (11, 3)


def test_bad_weights_are_rejected_on_both_paths() -> None:
    s = _system(0)
    s["x_ref"] = s["x_ref"][:-1]
    noise = np.zeros((1, 30, 2))
    for compiled in (True, False):
        with pytest.raises(ShapeError, match="x_ref"):
            affine_policy_rollout_costs(noise=noise, compiled=compiled, **s)
        with pytest.raises(ShapeError, match="x_ref"):
            expected_affine_policy_cost(compiled=compiled, **s)


@pytest.mark.parametrize("seed", [0, 3])
def test_prepared_evaluator_is_the_same_computation(seed: int) -> None:
    """AffineLawEvaluator gives the compiled functions' results bit for bit (seeds 0, 3)."""
    s = _system(seed)
    law = {key: s.pop(key) for key in ("K", "k")}
    ev = AffineLawEvaluator(**s)
    noise = np.random.default_rng(seed).standard_normal((4, 30, 2))
    costs, X = ev.rollout_costs(noise=noise, **law)
    ref_costs, ref_X = affine_policy_rollout_costs(noise=noise, **law, **s)
    assert np.array_equal(costs, ref_costs) and np.array_equal(X, ref_X)
    assert np.array_equal(ev.rollouts(noise=noise, **law)[1],
                          simulate_affine_policy(s["A"], s["B"], s["c"], law["K"], law["k"],
                                                 s["x0"], noise)[1])
    assert ev.expected_cost(control_std=0.4, **law) == expected_affine_policy_cost(
        control_std=0.4, **law, **s)
    with pytest.raises(ShapeError, match="K"):
        ev.expected_cost(law["K"][:, :1], law["k"])
    with pytest.raises(ShapeError, match="noise"):
        ev.rollouts(law["K"], law["k"], noise[:, 1:])
