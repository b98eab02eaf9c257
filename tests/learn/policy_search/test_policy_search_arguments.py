"""PGPE, PI2, the step-based base, the evaluators and the box in detail: updates by hand on small
sample sets, defaults, options that reach the update, every message in full (the survivors of
the mutation run, docs/mutation/learn_policy_search.md)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, OcskillsError, ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search import (
    PGPE,
    BoxSpace,
    RolloutEvaluator,
    StepOutcome,
    task_episode_cost,
)
from ocskills.tasks import make_task, rollout

SPACE = BoxSpace([-1.0, 0.0, 2.0], [1.0, 4.0, 3.0])


def _pgpe_by_hand(u: FloatArray, costs: FloatArray, sigma: FloatArray, baseline: float,
                  a_mu: float, a_sigma: float) -> tuple[FloatArray, FloatArray]:
    """The update of pgpe.py's module docstring, pair by pair (mean clipped to [0, 1])."""
    n = u.shape[0] // 2
    s = costs.max() - costs.min()
    mu = (u[0::2] + u[1::2]).mean(axis=0) / 2.0
    new_mu, new_sigma = mu.copy(), sigma.copy()
    for j in range(n):
        eps = (u[2 * j] - u[2 * j + 1]) / 2.0
        cp, cm = costs[2 * j], costs[2 * j + 1]
        new_mu -= a_mu / n * eps * (cp - cm) / (2.0 * s)
        new_sigma -= a_sigma / n * (eps**2 - sigma**2) / sigma * ((cp + cm) / 2 - baseline) / s
    return np.clip(new_mu, 0.0, 1.0), new_sigma


# -- PGPE ------------------------------------------------------------------------------------
def test_pgpe_two_updates_by_hand_with_the_moving_baseline() -> None:
    # costs chosen so that the mean leaves the cube on two coordinates (clipped to 0 and 1);
    # sigma stays above its floor; round-off 1e-12
    sigma0 = np.array([0.1, 0.2, 0.05])
    search = PGPE(SPACE, mean=[0.9, 0.2, 2.5], exploration_rate=sigma0, n_pairs=2,
                  learning_rate_mean=20.0, learning_rate_std=0.1, baseline_rate=0.3, seed=0)
    params = search.ask()
    u = SPACE.to_unit(params)
    costs = 1.0 + u @ np.array([-10.0, 10.0, 0.3])  # falls along u_0, rises along u_1
    search.tell(params, costs)
    b0 = costs.mean()  # the first batch sets the baseline
    mu1, sigma1 = _pgpe_by_hand(u, costs, sigma0, b0, 20.0, 0.1)
    np.testing.assert_allclose(SPACE.to_unit(search.mean), mu1, rtol=0, atol=1e-12)
    # the kept mean itself is clipped, not only the reported one (it is what a resume loads)
    np.testing.assert_allclose(search.state_dict()["algorithm"]["u"], mu1, rtol=0, atol=1e-12)
    np.testing.assert_allclose(search.exploration, sigma1, rtol=0, atol=1e-12)
    assert mu1[0] == 1.0 and mu1[1] == 0.0 and 0.0 < mu1[2] < 1.0
    b1 = b0 + 0.3 * (costs.mean() - b0)
    state = search.state_dict()
    params = search.ask()
    u = SPACE.to_unit(params)
    costs2 = np.array([0.2, 0.9, 0.4, 0.3])
    restored = PGPE(SPACE, exploration_rate=sigma0, n_pairs=2, learning_rate_mean=20.0,
                    learning_rate_std=0.1, baseline_rate=0.3, seed=5)
    restored.load_state_dict(state)
    for s in (search, restored):
        s.tell(params, costs2)
        mu2, sigma2 = _pgpe_by_hand(u, costs2, sigma1, b1, 20.0, 0.1)
        np.testing.assert_allclose(SPACE.to_unit(s.mean), mu2, rtol=0, atol=1e-12)
        np.testing.assert_allclose(s.exploration, sigma2, rtol=0, atol=1e-12)


def test_pgpe_equal_costs_leave_the_distribution_unchanged() -> None:
    search = PGPE(SPACE, n_pairs=1, seed=1)  # one pair is enough
    params = search.ask()
    assert params.shape == (2, 3)
    search.tell(params, [2.0, 2.0])
    np.testing.assert_array_equal(search.mean, SPACE.center)
    np.testing.assert_array_equal(search.exploration, np.full(3, 0.1))


def test_pgpe_defaults_seed_and_mean() -> None:
    s = PGPE(SPACE)
    assert (s.n_pairs, s.popsize, s.learning_rate_mean, s.learning_rate_std, s.baseline_rate,
            s.min_exploration) == (5, 10, 0.2, 0.1, 0.1, 1e-6)
    np.testing.assert_array_equal(s.exploration, np.full(3, 0.1))
    np.testing.assert_array_equal(PGPE(SPACE, mean=[0.5, 1.0, 2.0]).mean, [0.5, 1.0, 2.0])
    np.testing.assert_array_equal(PGPE(SPACE, seed=3).ask(), PGPE(SPACE, seed=3).ask())
    assert not np.array_equal(PGPE(SPACE, seed=3).ask(), PGPE(SPACE, seed=4).ask())


def test_pgpe_pairs_are_symmetric_about_the_mean() -> None:
    params = PGPE(SPACE, mean=[0.0, 2.0, 2.5], exploration_rate=0.05, n_pairs=3, seed=2).ask()
    u = SPACE.to_unit(params)
    np.testing.assert_allclose((u[0::2] + u[1::2]) / 2.0, np.tile([0.5, 0.5, 0.5], (3, 1)),
                               rtol=0, atol=1e-15)


# -- the box ---------------------------------------------------------------------------------
def test_box_concatenate_names_equality_and_hash() -> None:
    named = BoxSpace([0.0], [1.0], names=["a"])
    plain = BoxSpace([0.0, 1.0], [2.0, 3.0])
    assert BoxSpace.concatenate([plain]).names is None
    assert BoxSpace.concatenate([named, plain]).names is None
    assert BoxSpace.concatenate([plain, named]).names is None
    both = BoxSpace.concatenate([named, BoxSpace([5.0], [6.0], names=["b"])])
    assert both.names == ("a", "b") and both.label(1) == "theta[1] (b)"
    assert plain.label(0) == "theta[0]"
    with pytest.raises(ShapeError, match=r"^spaces must have shape \(any,\), got shape \(0,\)$"):
        BoxSpace.concatenate([])
    same = BoxSpace([0.0, 1.0], [2.0, 3.0])
    assert plain == same and hash(plain) == hash(same)
    assert plain != BoxSpace([0.0, 1.0], [2.0, 4.0]) and plain != BoxSpace([0.0, 0.5], [2.0, 3.0])
    assert plain != BoxSpace([0.0, 1.0], [2.0, 3.0], names=["x", "y"])
    assert plain.__eq__("box") is NotImplemented
    assert repr(plain) == "BoxSpace(dim=2, lower=[0.0, 1.0], upper=[2.0, 3.0])"


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n_pairs": 0}, r"^n_pairs must be a positive integer, got 0$"),
    ({"baseline_rate": 0.0}, r"^baseline_rate must lie in \(0, 1\], got 0\.0$"),
    ({"learning_rate_mean": 0.0}, r"^learning_rate_mean must be finite and > 0, got 0\.0$"),
    ({"learning_rate_std": -1.0}, r"^learning_rate_std must be finite and > 0, got -1\.0$"),
    ({"min_exploration": 0.0}, r"^min_exploration must be finite and > 0, got 0\.0$"),
])
def test_pgpe_bad_options(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        PGPE(SPACE, **kwargs)


def test_pgpe_baseline_rate_one_is_the_last_batch_mean() -> None:
    search = PGPE(SPACE, n_pairs=1, baseline_rate=1.0, seed=0)
    assert search.baseline_rate == 1.0
    for costs in ([1.0, 3.0], [5.0, 9.0]):
        search.tell(search.ask(), costs)
        assert search.state_dict()["algorithm"]["baseline"] == np.mean(costs)


def test_box_uniform_of_one_coordinate_and_of_none() -> None:
    one = BoxSpace.uniform(1, -2.0, 3.0, prefix="k")
    assert one.dim == 1 and one.names == ("k_0",)
    np.testing.assert_array_equal(one.width, [5.0])
    with pytest.raises(ShapeError, match=r"^dim must have shape \(any,\), got shape \(0,\)$"):
        BoxSpace.uniform(0, 0.0, 1.0)


# -- evaluators ------------------------------------------------------------------------------
def test_task_episode_cost_is_the_rollout_cost() -> None:
    # the via-point task (ch. 8.3.1), open-loop: 5 accelerations held for 10 steps each
    task = make_task("viapoint-1d")

    def controls(theta: FloatArray) -> FloatArray:
        return np.repeat(theta, task.horizon // 5)[:, None]

    theta = np.array([3.0, -1.0, 0.5, 2.0, -4.0])
    clean = task_episode_cost(task, controls, noise=False)(theta, np.random.default_rng(1))
    assert clean == rollout(task, controls(theta), np.random.default_rng(9), noise=False).cost
    noisy = task_episode_cost(task, controls)(theta, np.random.default_rng(1))
    assert noisy == rollout(task, controls(theta), np.random.default_rng(1), "symbolic",
                            noise=True).cost
    assert noisy != clean and isinstance(noisy, float)
    with pytest.raises(OcskillsError, match="^task 'viapoint-1d' has no context; pass "
                                            "context=None$"):
        task_episode_cost(task, controls, context=[0.3])(theta, np.random.default_rng(1))
    with pytest.raises(OcskillsError, match="backend"):
        task_episode_cost(task, controls, backend="nowhere")(theta, np.random.default_rng(1))


def test_rollout_evaluator_state_round_trip_repeats_the_noise() -> None:
    def fn(step_params: FloatArray, rng: np.random.Generator) -> StepOutcome:
        return StepOutcome(step_params[:, 0] + rng.standard_normal(step_params.shape[0]))

    a = RolloutEvaluator(fn, seed=4)
    params, noise = np.zeros((2, 3)), np.zeros((2, 5, 3))
    a(params, noise)
    state = a.state_dict()
    assert state == {"calls": 1, "episodes": 2}
    nxt = a(params, noise)
    b = RolloutEvaluator(fn, seed=4)
    b.load_state_dict(state)
    again = b(params, noise)
    assert b.episodes == 4
    for x, y in zip(nxt, again, strict=True):
        np.testing.assert_array_equal(x.step_costs, y.step_costs)
