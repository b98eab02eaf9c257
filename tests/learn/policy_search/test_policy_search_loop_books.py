"""The books of a search and of the loop: a checkpoint's best candidate restored exactly, the
learning curve's dictionary and threshold query by hand, every message in full. Written for the
survivors of the mutation run of ``base.py``, ``loop.py``, ``budget.py``, ``evaluator.py``
(docs/mutation/learn_policy_search.md). Exact comparisons: the values are copied, not computed."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.policy_search import CEM, PGPE, BoxSpace, Budget
from ocskills.learn.policy_search.evaluator import CallableEvaluator, EpisodeRollouts
from ocskills.learn.policy_search.loop import LearningCurve

SPACE = BoxSpace([-1.0, 0.0], [1.0, 3.0])


def _told_cem(seed: int = 3) -> CEM:
    """A CEM (seed ``seed``) after one update on ``sum(params)``."""
    search = CEM(SPACE, popsize=4, seed=seed)
    params = search.ask()
    search.tell(params, params.sum(axis=1))
    return search


def test_a_state_of_another_class_is_refused_naming_both_classes() -> None:
    state = PGPE(SPACE, seed=0).state_dict()
    with pytest.raises(ConfigError, match=r"^state of 'PGPE' cannot be loaded into CEM$"):
        CEM(SPACE, popsize=4, seed=0).load_state_dict(state)


def test_a_restored_search_keeps_its_best_candidate_exactly() -> None:
    """Seed 3: the best of one told batch comes back as the same float64 vector and cost."""
    told = _told_cem()
    params, cost = told.best
    assert params is not None
    fresh = CEM(SPACE, popsize=4, seed=9)
    fresh.load_state_dict(told.state_dict())
    got, got_cost = fresh.best
    assert got is not None and got.dtype == np.float64
    np.testing.assert_array_equal(got, params)
    assert got_cost == cost


def test_a_restored_untold_search_has_no_best_candidate() -> None:
    fresh = _told_cem()
    fresh.load_state_dict(CEM(SPACE, popsize=4, seed=1).state_dict())
    got, cost = fresh.best
    assert got is None
    assert cost == float("inf")


def _curve() -> LearningCurve:
    """Four iterations; every curve reaches 1.0 at a different, non-first iteration."""
    return LearningCurve(
        episodes=np.array([4, 8, 12, 16]),
        batch_best=np.array([2.5, 0.5, 0.25, 0.75]),
        batch_mean=np.array([3.5, 2.0, 1.0, 0.5]),
        best_so_far=np.array([2.5, 0.5, 0.25, 0.25]),
        mean_cost=np.array([np.nan, 3.0, 1.5, 1.0]),
    )


def test_the_curve_as_a_dictionary_by_hand() -> None:
    got = _curve().as_dict()
    assert got["episodes"] == [4, 8, 12, 16]
    assert all(type(e) is int for e in got["episodes"])
    assert got["batch_best"] == [2.5, 0.5, 0.25, 0.75]
    assert got["batch_mean"] == [3.5, 2.0, 1.0, 0.5]
    assert got["best_so_far"] == [2.5, 0.5, 0.25, 0.25]
    assert np.isnan(got["mean_cost"][0]) and got["mean_cost"][1:] == [3.0, 1.5, 1.0]


@pytest.mark.parametrize(
    ("which", "threshold", "episodes"),
    [("batch_best", 1.0, 8), ("batch_mean", 1.0, 12), ("best_so_far", 0.3, 12),
     ("mean_cost", 1.0, 16), ("batch_best", 0.6, 8), ("batch_best", 0.1, None)],
)
def test_episodes_to_a_threshold_is_the_first_iteration_reaching_it(
    which: str, threshold: float, episodes: int | None
) -> None:
    """The first of several iterations at or below the threshold (``<=``), or ``None``."""
    assert _curve().episodes_to(threshold, which) == episodes


def test_episodes_to_an_unknown_curve_is_refused() -> None:
    with pytest.raises(ConfigError, match=r"^unknown learning curve 'batch'$"):
        _curve().episodes_to(1.0, "batch")


def test_episode_rollouts_name_the_argument_of_a_wrong_shape() -> None:
    rollouts = EpisodeRollouts(CallableEvaluator(lambda p: p.sum(axis=1)), "PI2")
    with pytest.raises(
        ShapeError, match=r"^params must have shape \(any, any\), got shape \(3,\)$"
    ):
        rollouts.rollouts(np.zeros(3), np.zeros((3, 2, 1)))
    with pytest.raises(
        ShapeError, match=r"^noise must have shape \(2, any, 2\), got shape \(2, 3\)$"
    ):
        rollouts.rollouts(np.zeros((2, 2)), np.zeros((2, 3)))
    with pytest.raises(
        ShapeError, match=r"^noise must have shape \(2, any, 2\), got shape \(3, 4, 2\)$"
    ):
        rollouts.rollouts(np.zeros((2, 2)), np.zeros((3, 4, 2)))
    with pytest.raises(
        ShapeError, match=r"^noise must have shape \(2, any, 2\), got shape \(2, 4, 3\)$"
    ):
        rollouts.rollouts(np.zeros((2, 2)), np.zeros((2, 4, 3)))


def test_episode_rollouts_refuse_per_step_noise_and_a_wrong_cost_count() -> None:
    noise = np.zeros((2, 3, 2))
    noise[1, 2, 0] = 1.0  # varies within roll-out 1
    rollouts = EpisodeRollouts(CallableEvaluator(lambda p: p.sum(axis=1)), "PI2")
    with pytest.raises(ConfigError, match=(
        r"^PI2 explores per time step, but CallableEvaluator gives one cost per parameter "
        r"vector; evaluate it with a StepEvaluator \(e\.g\. RolloutEvaluator\) or hold its "
        r"noise over the episode \(e\.g\. PI2\(noise='episode'\)\)$"
    )):
        rollouts.rollouts(np.zeros((2, 2)), noise)
    three = EpisodeRollouts(CallableEvaluator(lambda p: np.zeros(3)), "PI2")
    with pytest.raises(ShapeError, match=r"^costs must have shape \(2,\), got shape \(3,\)$"):
        three.rollouts(np.zeros((2, 2)), np.zeros((2, 3, 2)))


def test_a_callable_evaluator_returns_float_costs_and_counts_rows() -> None:
    evaluator = CallableEvaluator(lambda p: [1, 2])
    got = evaluator.costs(np.zeros((2, 3)))
    assert got.dtype == np.float64
    np.testing.assert_array_equal(got, [1.0, 2.0])
    assert evaluator.episodes == 2


def test_a_callable_evaluator_refuses_a_non_callable() -> None:
    with pytest.raises(ConfigError, match=r"^an evaluator must be callable, got int$"):
        CallableEvaluator(3)  # type: ignore[arg-type]


def test_a_state_of_another_box_is_refused() -> None:
    state = CEM(BoxSpace([-1.0, 0.0], [1.0, 2.0]), popsize=4, seed=0).state_dict()
    with pytest.raises(
        ConfigError, match=r"^state was saved for a different search space \(bounds differ\)$"
    ):
        CEM(SPACE, popsize=4, seed=0).load_state_dict(state)


@pytest.mark.parametrize("bad", ["x", [1], float("inf"), float("nan"), None])
def test_a_budget_that_int_cannot_read_is_refused_as_config(bad: object) -> None:
    """``int()`` raises ValueError, TypeError or OverflowError; the budget raises ours."""
    if bad is None:  # both budgets missing
        with pytest.raises(
            ConfigError, match=r"^give n_iterations and/or n_episodes as the search budget$"
        ):
            Budget()
        return
    with pytest.raises(
        ConfigError, match=rf"^n_episodes must be a positive integer, got {re.escape(repr(bad))}$"
    ):
        Budget(n_iterations=2, n_episodes=bad)  # type: ignore[arg-type]


def test_a_budget_holds_whole_floats_as_ints() -> None:
    budget = Budget(n_iterations=3.0, n_episodes=np.int64(5))  # type: ignore[arg-type]
    assert (budget.n_iterations, budget.n_episodes) == (3, 5)
    assert type(budget.n_iterations) is int and type(budget.n_episodes) is int
