"""Evaluation over K noisy roll-outs (variance ~ 1/K, seeding, counters) and the search loop."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.learn.policy_search import (
    CMAES,
    PI2,
    AveragedEvaluator,
    BoxSpace,
    IterationInfo,
    optimize,
)

SPACE = BoxSpace.uniform(3, -1.0, 1.0)
NOISE_STD = 2.0


def noisy_episode(theta: np.ndarray, rng: np.random.Generator) -> float:
    """C(tau) = ||theta||^2 + noise, Var C = NOISE_STD^2."""
    return float(theta @ theta + NOISE_STD * rng.standard_normal())


def noisy_batch(params: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
    return np.sum(params**2, axis=1)[:, None] + NOISE_STD * rng.standard_normal((len(params), k))


@pytest.mark.parametrize("batched", [False, True])
def test_averaging_reduces_variance_as_one_over_k(batched: bool) -> None:
    theta = np.array([0.3, -0.2, 0.5])
    m = 400  # independent evaluations per K
    variances = {}
    for k in (1, 4, 16):
        ev = (AveragedEvaluator(batch_cost=noisy_batch, n_rollouts=k, seed=k) if batched
              else AveragedEvaluator(noisy_episode, n_rollouts=k, seed=k))
        costs = ev(np.tile(theta, (m, 1)))
        variances[k] = np.var(costs, ddof=1)
        # unbiased: mean within 5 standard errors of ||theta||^2
        assert abs(costs.mean() - theta @ theta) < 5 * NOISE_STD / np.sqrt(m * k)
        assert ev.episodes == m * k and ev.evaluations == m
    for k, v in variances.items():
        # Var = sigma^2 / K; the estimate from 400 samples has ~7 % relative error: allow 30 %
        assert v == pytest.approx(NOISE_STD**2 / k, rel=0.3)


def test_seeding_is_reproducible_and_batch_independent() -> None:
    a, b = AveragedEvaluator(noisy_episode, n_rollouts=3, seed=7), AveragedEvaluator(
        noisy_episode, n_rollouts=3, seed=7)
    x = np.array([[0.1, 0.2, 0.3], [0.0, 0.0, 0.0]])
    first = a.episode_costs(x)
    np.testing.assert_array_equal(first, b.episode_costs(x))
    # candidate j of call c always sees the same noise, whatever else is in the batch
    c = AveragedEvaluator(noisy_episode, n_rollouts=3, seed=7)
    np.testing.assert_array_equal(c.episode_costs(x[:1]), AveragedEvaluator(
        noisy_episode, n_rollouts=3, seed=7).episode_costs(x)[:1])
    # later calls draw fresh noise; a restored counter reproduces them
    state = a.state_dict()
    nxt = a.episode_costs(x)
    assert not np.allclose(nxt, first)
    d = AveragedEvaluator(noisy_episode, n_rollouts=3, seed=7)
    d.load_state_dict(state)
    np.testing.assert_array_equal(d.episode_costs(x), nxt)
    assert d.episodes == 12
    assert not np.array_equal(AveragedEvaluator(noisy_episode, seed=8)(x),
                              AveragedEvaluator(noisy_episode, seed=7)(x))


def test_evaluator_errors() -> None:
    with pytest.raises(ConfigError, match="exactly one"):
        AveragedEvaluator()
    with pytest.raises(ConfigError, match="exactly one"):
        AveragedEvaluator(noisy_episode, batch_cost=noisy_batch)
    with pytest.raises(ConfigError, match=r"n_rollouts must be a positive integer, got 0"):
        AveragedEvaluator(noisy_episode, n_rollouts=0)
    with pytest.raises(ConfigError, match=r"seed must be a non-negative integer, got -1"):
        AveragedEvaluator(noisy_episode, seed=-1)
    ev = AveragedEvaluator(noisy_episode, space=SPACE)
    with pytest.raises(BoundsError, match=r"params\[0\]\[1\] .*= 3"):
        ev(np.array([[0.0, 3.0, 0.0]]))
    with pytest.raises(ShapeError, match=r"params must have shape \(any, 3\), got shape \(2, 4\)"):
        ev(np.zeros((2, 4)))
    bad = AveragedEvaluator(batch_cost=lambda p, r, k: np.zeros(len(p)), n_rollouts=2)
    with pytest.raises(ShapeError, match="batch_cost"):
        bad(np.zeros((2, 3)))


def test_evaluate_one() -> None:
    ev = AveragedEvaluator(batch_cost=lambda p, r, k: np.sum(p, axis=1)[:, None].repeat(k, 1),
                           n_rollouts=5)
    assert ev.evaluate_one([1.0, 2.0, 3.0]) == 6.0
    assert ev.episodes == 5


# -- loop ------------------------------------------------------------------------------------
def quadratic(params: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
    return np.repeat(np.sum((params - 0.25) ** 2, axis=1)[:, None], k, axis=1)


def test_loop_budgets_and_curve() -> None:
    ev = AveragedEvaluator(batch_cost=quadratic, n_rollouts=20)
    mean_ev = AveragedEvaluator(batch_cost=quadratic)
    s = CMAES(SPACE, popsize=6, seed=0)
    res = optimize(s, ev, n_episodes=1000, mean_evaluate=mean_ev)
    # 6 candidates x 20 roll-outs = 120 episodes per iteration; stop once >= 1000
    np.testing.assert_array_equal(res.curve.episodes, 120 * np.arange(1, 10))
    assert res.stop_reason == "n_episodes" and res.episodes == 1080 == ev.episodes
    assert mean_ev.episodes == 9  # monitoring evaluations are not counted in the curve
    assert np.all(res.curve.batch_best <= res.curve.batch_mean)
    np.testing.assert_allclose(res.curve.best_so_far, np.minimum.accumulate(res.curve.batch_best))
    assert res.curve.mean_cost[-1] < res.curve.mean_cost[0]
    thr = float(res.curve.best_so_far[4])
    reached = res.curve.episodes_to(thr)
    assert reached is not None and reached <= 600
    assert res.curve.episodes_to(-1.0) is None
    assert set(res.curve.as_dict()) == {"episodes", "batch_best", "batch_mean", "best_so_far",
                                        "mean_cost"}


def test_loop_plain_callable_callback_and_resume() -> None:
    seen: list[IterationInfo] = []

    def cb(info: IterationInfo) -> bool:
        seen.append(info)
        return info.iteration < 3

    s = PI2(SPACE, 1, seed=1)
    res = optimize(s, lambda p: np.sum(p**2, axis=1), n_iterations=10, callback=cb,
                   progress=True)
    assert res.stop_reason == "callback" and res.iterations == 3 and len(seen) == 3
    assert res.episodes == 30  # a plain callable counts one episode per candidate
    assert np.isnan(res.curve.mean_cost).all()
    # resuming from the search's state continues the iteration count
    res2 = optimize(s, lambda p: np.sum(p**2, axis=1), n_iterations=2)
    assert s.iteration == 5 and res2.iterations == 2
    with pytest.raises(ConfigError, match="budget"):
        optimize(s, lambda p: np.zeros(len(p)))
    with pytest.raises(ConfigError, match=r"n_iterations must be a positive integer, got -1"):
        optimize(s, lambda p: np.zeros(len(p)), n_iterations=-1)


def test_loop_stops_on_converged_cma() -> None:
    s = CMAES(SPACE, seed=0, options={"tolfun": 1e-3, "tolfunhist": 1e-3})
    res = optimize(s, lambda p: np.zeros(len(p)), n_iterations=500)  # flat: converges at once
    assert res.iterations < 500 and res.stop_reason not in ("n_iterations", "n_episodes")
