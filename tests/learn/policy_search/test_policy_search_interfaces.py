"""The PolicySearch bases and the Evaluator protocols: dispatch, budgets, errors, warnings."""

from __future__ import annotations

import pickle
import warnings

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteCostError, NonFiniteError, ShapeError
from ocskills.learn.policy_search import (
    CMAES,
    PI2,
    AveragedEvaluator,
    BoxSpace,
    Budget,
    CallableEvaluator,
    EpisodeBasedSearch,
    EpisodeEvaluator,
    LearningCurve,
    PolicySearch,
    RolloutEvaluator,
    StepBasedSearch,
    StepEvaluator,
    StepOutcome,
    as_evaluator,
    check_costs,
    optimize,
)

SPACE = BoxSpace.uniform(3, -1.0, 1.0)


def quadratic(params: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
    return np.repeat(np.sum((params - 0.25) ** 2, axis=1)[:, None], k, axis=1)


def step_rollout(step_params: np.ndarray, rng: np.random.Generator) -> StepOutcome:
    return StepOutcome(np.sum((step_params - 0.25) ** 2, axis=1))


def test_evaluators_implement_one_protocol_each() -> None:
    avg = AveragedEvaluator(batch_cost=quadratic)
    roll = RolloutEvaluator(step_rollout)
    assert isinstance(avg, EpisodeEvaluator) and not isinstance(avg, StepEvaluator)
    assert isinstance(roll, StepEvaluator) and not isinstance(roll, EpisodeEvaluator)
    assert as_evaluator(avg) is avg and as_evaluator(roll) is roll
    wrapped = as_evaluator(lambda p: np.zeros(len(p)))
    assert isinstance(wrapped, CallableEvaluator) and isinstance(wrapped, EpisodeEvaluator)
    wrapped.costs(np.zeros((4, 3)))
    assert wrapped.episodes == 4
    with pytest.raises(ConfigError, match="EpisodeEvaluator"):
        as_evaluator(42)


def test_search_kinds() -> None:
    assert issubclass(CMAES, EpisodeBasedSearch) and issubclass(PI2, StepBasedSearch)
    assert issubclass(EpisodeBasedSearch, PolicySearch) and issubclass(StepBasedSearch,
                                                                        PolicySearch)
    # PI2 is step-based only: no episode-wise ask/tell of its own
    assert not hasattr(PI2, "ask") and not hasattr(PI2, "tell")


def test_loop_names_the_mismatch() -> None:
    with pytest.raises(ConfigError, match="CMAES explores episode-wise.*RolloutEvaluator"):
        optimize(CMAES(SPACE, seed=0), RolloutEvaluator(step_rollout), n_iterations=1)
    pi2 = PI2(SPACE, 5, noise="step", seed=0)
    with pytest.raises(ConfigError, match="PI2 explores per time step.*AveragedEvaluator"):
        optimize(pi2, AveragedEvaluator(batch_cost=quadratic), n_iterations=1)
    assert pi2.iteration == 0


def test_episode_evaluator_drives_pi2_with_noise_held_per_episode() -> None:
    # noise held over T = 5 steps with the episode cost at the end is PI2 with T = 1
    held = PI2(SPACE, 5, noise="episode", exploration_rate=0.1, seed=4)
    one = PI2(SPACE, 1, exploration_rate=0.1, seed=4)
    ra = optimize(held, AveragedEvaluator(batch_cost=quadratic), n_iterations=20)
    rb = optimize(one, AveragedEvaluator(batch_cost=quadratic), n_iterations=20)
    # the same draws and costs; the temporal average of equal steps differs by round-off (1e-12)
    np.testing.assert_allclose(ra.mean, rb.mean, atol=1e-12)
    np.testing.assert_allclose(ra.curve.batch_mean, rb.curve.batch_mean, rtol=1e-12)
    assert ra.curve.batch_mean[-1] < 0.5 * ra.curve.batch_mean[0]


@pytest.mark.parametrize(("kwargs", "message"), [
    ({"n_episodes": 0}, "n_episodes must be a positive integer, got 0"),
    ({"n_iterations": 0}, "n_iterations must be a positive integer, got 0"),
    ({"n_iterations": 1.5}, r"n_iterations must be a positive integer, got 1\.5"),
    ({"n_episodes": True}, "n_episodes must be a positive integer, got True"),
    ({}, "give n_iterations and/or n_episodes as the search budget"),
])
def test_bad_budgets_are_config_errors(kwargs: dict, message: str) -> None:
    with pytest.raises(ConfigError, match=message):
        optimize(CMAES(SPACE, seed=0), lambda p: np.zeros(len(p)), **kwargs)
    with pytest.raises(ConfigError, match=message):
        Budget(**kwargs)


def test_budget_stops() -> None:
    s = CMAES(SPACE, seed=0)
    b = Budget(n_iterations=3, n_episodes=100)
    assert b.stop(2, 99, s) is None
    assert b.stop(3, 0, s) == "n_iterations" and b.stop(0, 100, s) == "n_episodes"


def test_non_finite_costs_raise_a_new_error_from_the_original() -> None:
    with pytest.raises(NonFiniteCostError, match=r"costs\[1\] = nan, costs\[2\] = inf") as info:
        check_costs([1.0, np.nan, np.inf], 3)
    err = info.value
    assert isinstance(err, NonFiniteError) and isinstance(err, ValueError)
    assert isinstance(err.__cause__, NonFiniteError)
    assert not isinstance(err.__cause__, NonFiniteCostError)
    assert err.indices == (1, 2)
    again = pickle.loads(pickle.dumps(err))  # crosses process pools intact
    assert str(again) == str(err) and again.values.keys() == {1, 2}
    with pytest.raises(ShapeError, match=r"costs must have shape \(3,\), got shape \(2,\)"):
        check_costs([1.0, 2.0], 3)


def test_cmaes_filters_no_warnings() -> None:
    s = CMAES(SPACE, seed=0)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # pycma emits none in normal use (flat costs included)
        for _ in range(5):
            x = s.ask()
            s.tell(x, np.ones(len(x)))
    real_tell = s._es.tell

    def tell_with_warning(*args: object, **kwargs: object) -> None:
        warnings.warn("a pycma notice", UserWarning, stacklevel=1)
        real_tell(*args, **kwargs)

    s._es.tell = tell_with_warning
    x = s.ask()
    with pytest.warns(UserWarning, match="a pycma notice"):  # a warning reaches the user
        s.tell(x, np.ones(len(x)))


def test_learning_curve_checks_lengths() -> None:
    ok = np.zeros(3)
    LearningCurve(np.arange(3), ok, ok, ok, ok)
    with pytest.raises(ShapeError, match="best_so_far"):
        LearningCurve(np.arange(3), ok, ok, np.zeros(2), ok)
