"""CMA-ES through pycma: convergence on a bounded quadratic, bounds, seeding, checkpoints."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, NonFiniteError, ShapeError
from ocskills.learn.policy_search import (
    CMAES,
    AveragedEvaluator,
    BoxSpace,
    StepRollout,
    optimize,
)
from ocskills.learn.policy_search.evaluation import BatchEpisodeCost


def quadratic(target: np.ndarray) -> BatchEpisodeCost:
    def batch(params: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
        return np.repeat(np.sum((params - target) ** 2, axis=1)[:, None], k, axis=1)
    return batch


def test_cma_converges_to_known_optimum_within_bounds() -> None:
    # ranges differ by 3 orders of magnitude; one optimum coordinate sits on its upper bound
    space = BoxSpace([-2.0, 0.0, -100.0, 0.1], [3.0, 1.0, 100.0, 4.6])
    target = np.array([1.2, 0.25, 3.0, 4.6])
    scale = 1.0 / space.width  # compare in unit-cube coordinates
    ev = AveragedEvaluator(
        batch_cost=lambda p, r, k: quadratic(target * scale)(p * scale, r, k), space=space
    )
    res = optimize(CMAES(space, exploration_rate=0.2, seed=3), ev, n_episodes=500)
    assert res.episodes <= 500 + 8  # the last iteration may overshoot by < one population
    # within 1e-3 of theta* (in each parameter's own units, relative to its range)
    np.testing.assert_allclose(res.mean * scale, target * scale, atol=1e-3)
    assert res.best_cost < 1e-6
    # the learning curve is monotone in best-so-far and counts episodes
    assert np.all(np.diff(res.curve.best_so_far) <= 0)
    assert np.all(np.diff(res.curve.episodes) == 8)  # popsize 4 + floor(3 ln 4) = 8


def test_ask_never_violates_bounds_even_when_pushed_outside() -> None:
    space = BoxSpace([-1.0, 0.0, 5.0], [1.0, 0.001, 6.0])
    s = CMAES(space, exploration_rate=0.8, seed=0)  # very wide search
    far = np.array([50.0, -50.0, 1e3])  # unconstrained optimum far outside the box
    for _ in range(60):
        x = s.ask()
        assert np.all(x >= space.lower) and np.all(x <= space.upper)
        s.tell(x, np.sum((x - far) ** 2, axis=1))
    # it converges to the nearest corner of the box
    np.testing.assert_allclose(s.mean, [1.0, 0.0, 6.0], atol=1e-3 * space.width.max())


def test_exploration_rate_is_relative_to_each_range() -> None:
    space = BoxSpace([0.0, -1000.0], [1.0, 1000.0])
    s = CMAES(space, exploration_rate=0.05, popsize=400, seed=1)
    u = space.to_unit(s.ask())
    # sigma0 = 0.05 in unit coordinates for both parameters (std estimate of 400 samples: 10 %)
    np.testing.assert_allclose(np.std(u, axis=0), [0.05, 0.05], rtol=0.1)
    np.testing.assert_allclose(np.mean(u, axis=0), [0.5, 0.5], atol=0.01)


def _run(s: CMAES, n: int) -> list[np.ndarray]:
    out = []
    target = np.linspace(0.1, 0.9, s.dim)
    for _ in range(n):
        x = s.ask()
        out.append(x)
        s.tell(x, np.sum((x - target) ** 2, axis=1))
    return out


def test_state_dict_round_trip_continues_identically() -> None:
    space = BoxSpace.uniform(4, 0.0, 1.0)
    a = CMAES(space, exploration_rate=0.1, seed=11)
    _run(a, 3)
    state = pickle.loads(pickle.dumps(a.state_dict()))  # a checkpoint survives pickling
    cont_a = _run(a, 4)
    np.random.seed(123)  # NumPy's global state must not matter
    b = CMAES(space, exploration_rate=0.1, seed=999)
    b.load_state_dict(state)
    cont_b = _run(b, 4)
    for xa, xb in zip(cont_a, cont_b, strict=True):
        np.testing.assert_array_equal(xa, xb)
    assert b.iteration == a.iteration == 7
    assert b.best[1] == a.best[1]


def test_same_seed_same_candidates_different_seed_differs() -> None:
    space = BoxSpace.uniform(3, -1.0, 1.0)
    xa = _run(CMAES(space, seed=5), 2)
    np.random.seed(0)
    xb = _run(CMAES(space, seed=5), 2)
    xc = _run(CMAES(space, seed=6), 2)
    np.testing.assert_array_equal(xa[1], xb[1])
    assert not np.allclose(xa[0], xc[0])


def test_bad_tell_arguments_give_clear_errors() -> None:
    space = BoxSpace.uniform(3, -1.0, 1.0)
    s = CMAES(space, seed=0)
    x = s.ask()
    costs = np.ones(x.shape[0])
    costs[2] = np.nan
    with pytest.raises(NonFiniteError, match=r"costs\[2\] = nan"):
        s.tell(x, costs)
    with pytest.raises(ShapeError, match=r"costs must have shape \(7,\), got shape \(6,\)"):
        s.tell(x, np.ones(x.shape[0] - 1))
    bad = x.copy()
    bad[1, 2] = 1.5
    with pytest.raises(BoundsError, match=r"params\[1\]\[2\] .*= 1.5 lies outside"):
        s.tell(bad, np.ones(x.shape[0]))
    with pytest.raises(ShapeError, match=r"params must have shape \(any, 3\), got shape \(7, 2\)"):
        s.tell(x[:, :2], np.ones(x.shape[0]))
    assert s.iteration == 0  # nothing was told


def test_configuration_errors() -> None:
    space = BoxSpace.uniform(2, 0.0, 1.0)
    with pytest.raises(ConfigError, match=r"exploration_rate must be > 0, got 0\.0"):
        CMAES(space, exploration_rate=0.0)
    with pytest.raises(ConfigError, match="bounds"):
        CMAES(space, options={"bounds": [None, None]})
    with pytest.raises(BoundsError,
                       match=r"mean\[1\] \(theta_1\) = 2 lies outside its range \[0, 1\]"):
        CMAES(space, mean=[0.5, 2.0])
    other = CMAES(BoxSpace.uniform(2, 0.0, 2.0))
    with pytest.raises(ConfigError, match="different search space"):
        other.load_state_dict(CMAES(space).state_dict())


def test_episode_based_search_rejects_step_noise() -> None:
    space = BoxSpace.uniform(2, 0.0, 1.0)
    s = CMAES(space, popsize=4, seed=0)
    x = s.ask()
    clean = [StepRollout(np.array([1.0, float(i)]), np.zeros((2, 2))) for i in range(4)]
    s.tell_rollouts(x, clean)  # noise-free records: only their costs are used
    assert s.best[1] == 1.0
    x = s.ask()
    noisy = [StepRollout(np.ones(2), np.full((2, 2), 0.01)) for _ in range(4)]
    with pytest.raises(ConfigError, match="per-step noise"):
        s.tell_rollouts(x, noisy)


def test_cma_with_averaged_noisy_evaluations() -> None:
    # ch. 8.3.1 setting in miniature: noisy costs, each evaluation averaged over K = 20 episodes
    space = BoxSpace.uniform(4, 0.0, 1.0)
    target = np.array([0.2, 0.4, 0.6, 0.8])

    def batch(p: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
        return 100.0 * np.sum((p - target) ** 2, axis=1)[:, None] + rng.standard_normal(
            (len(p), k))

    ev = AveragedEvaluator(batch_cost=batch, n_rollouts=20, seed=0)
    res = optimize(CMAES(space, exploration_rate=0.1, seed=0), ev, n_episodes=4000)
    # the noise floor limits accuracy: within 0.05 (measured 0.01-0.026 over 5 seeds)
    np.testing.assert_allclose(res.mean, target, atol=0.05)
