"""The search box's and the averaged evaluator's checks and books by hand: messages in full,
read-only bounds, the seed tree of each call and roll-out, the counters (written for the
session-10 mutation run)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError
from ocskills.learn.policy_search import AveragedEvaluator, BoxSpace, RolloutEvaluator


@pytest.mark.parametrize(("lower", "upper", "error", "message"), [
    ([[0.0, 1.0]], [1.0, 2.0], ShapeError,
     r"^bounds must have shape \(any,\), got shape \(1, 2\)$"),
    ([0.0, 1.0], [[1.0, 2.0]], ShapeError,
     r"^bounds must have shape \(any,\), got shape \(1, 2\)$"),
    ([[0.0], [1.0]], [[1.0, 2.0, 3.0]], ShapeError,
     r"^bounds must have shape \(any,\), got shape \(2, 1\)$"),
    ([], [], ShapeError, r"^bounds must have shape \(any,\), got shape \(0,\)$"),
    ([0.0, 1.0], [1.0, 2.0, 3.0], ShapeError,
     r"^upper bound must have shape \(2,\), got shape \(3,\)$"),
    ([0.0, np.inf], [1.0, 2.0], BoundsError,
     r"^search-space bounds must be finite, got \[inf, 2\] at index 1$"),
    ([0.0, 2.0], [1.0, 2.0], BoundsError,
     r"^search-space lower bound 2 must be < upper bound 2 at index 1$"),
])
def test_box_refuses(lower: list, upper: list, error: type, message: str) -> None:
    with pytest.raises(error, match=message):
        BoxSpace(lower, upper)


def test_box_bounds_are_read_only_float_copies() -> None:
    lower, upper = np.array([0, 1]), np.array([1, 3])
    box = BoxSpace(lower, upper)
    assert box.lower.dtype == np.float64 and box.upper.dtype == np.float64
    np.testing.assert_array_equal(box.width, [1.0, 2.0])
    lower[0] = 7  # the box keeps its own copy
    assert box.lower[0] == 0.0
    for bound in (box.lower, box.upper):
        with pytest.raises(ValueError, match="read-only"):
            bound[0] = 5.0


def test_averaged_evaluator_messages() -> None:
    for kwargs in ({}, {"episode_cost": lambda t, r: 0.0, "batch_cost": lambda p, r, k: 0.0}):
        with pytest.raises(ConfigError, match=r"^give exactly one of episode_cost and "
                                              r"batch_cost$"):
            AveragedEvaluator(**kwargs)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^params must have shape \(any, any\), got shape "
                                         r"\(2, 2, 2\)$"):
        AveragedEvaluator(lambda t, r: 0.0).costs(np.zeros((2, 2, 2)))
    ev = AveragedEvaluator(batch_cost=lambda p, r, k: np.zeros((len(p), k + 1)), n_rollouts=2)
    with pytest.raises(ShapeError, match=r"^batch_cost result must have shape \(3, 2\), got "
                                         r"shape \(3, 3\)$"):
        ev.costs(np.zeros((3, 2)))


def test_averaged_evaluator_noise_and_counters_by_hand() -> None:
    # call c, candidate j draws from SeedSequence(seed, spawn_key=(c, j)) (episode_cost) or
    # (c,) (batch_cost); c counts from 0; episodes += n K and evaluations += n (exact)
    def episode(theta: np.ndarray, rng: np.random.Generator) -> float:
        return float(theta[0] + rng.normal())

    ev = AveragedEvaluator(episode, n_rollouts=2, seed=9)
    x = np.array([[1.0, 0.0], [2.0, 0.0], [3.0, 0.0]])
    for call in range(2):
        out = ev.episode_costs(x)
        for j in range(3):
            rng = np.random.default_rng(np.random.SeedSequence(9, spawn_key=(call, j)))
            np.testing.assert_array_equal(out[j], x[j, 0] + rng.normal(size=2))
    assert (ev.episodes, ev.evaluations) == (12, 6)
    assert ev.state_dict() == {"calls": 2, "episodes": 12, "evaluations": 6}

    def batch(params: np.ndarray, rng: np.random.Generator, k: int) -> np.ndarray:
        return np.round(10 * rng.normal(size=(len(params), k))).astype(np.int64)

    ev = AveragedEvaluator(batch_cost=batch, n_rollouts=3, seed=4)
    out = ev.episode_costs([[0.0], [1.0]])  # a list, one row per candidate
    ref = np.round(10 * np.random.default_rng(np.random.SeedSequence(4, spawn_key=(0,)))
                   .normal(size=(2, 3)))
    np.testing.assert_array_equal(out, ref)
    assert out.dtype == np.float64 and (ev.episodes, ev.evaluations) == (6, 2)
    np.testing.assert_array_equal(ev.costs(np.array([0.5])), [np.mean(batch(
        np.zeros((1, 1)), np.random.default_rng(np.random.SeedSequence(4, spawn_key=(1,))), 3))])
    assert (ev.episodes, ev.evaluations) == (9, 3)


def test_box_maps_name_their_argument_and_let_nan_through() -> None:
    box = BoxSpace([0.0, -1.0], [1.0, 1.0])
    for call, name in ((box.to_unit, "theta"), (box.clip, "theta"), (box.contains, "theta"),
                       (box.from_unit, "u")):
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(4, 2\), got shape "
                                             r"\(4, 3\)$"):
            call(np.zeros((4, 3)))
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(2,\), got shape \(\)$"):
            call(3.0)
        with pytest.raises(ShapeError, match=rf"^{name} must have shape \(2,\), got shape \(3,\)$"):
            call(np.zeros(3))
        with pytest.raises(ShapeError, match=rf"^{name} must be numeric, got str 'ab'$"):
            call("ab")
    # NaN is mapped, clipped and never contained (no error: the maps are not validators)
    np.testing.assert_array_equal(box.to_unit([np.nan, 0.0]), [np.nan, 0.5])
    np.testing.assert_array_equal(box.clip([np.nan, 3.0]), [np.nan, 1.0])
    assert box.contains([np.nan, 0.0]) is False
    np.testing.assert_array_equal(box.contains([[0.0, 0.0], [np.nan, 0.0]]), [True, False])


def test_box_check_counts_the_entries_out_of_bounds() -> None:
    box = BoxSpace([0.0, -1.0, 0.0], [1.0, 1.0, 1.0], ["a", "b", "c"])
    with pytest.raises(BoundsError, match=r"^theta\[1\] \(b\) = 5 lies outside its range \[-1, "
                                          r"1\]$"):
        box.check([0.5, 5.0, 0.5])
    with pytest.raises(BoundsError, match=r"^w\[0\] \(a\) = 2 lies outside its range \[0, 1\] "
                                          r"\(2 entries out of bounds\)$"):
        box.check([2.0, 5.0, 0.5], "w")
    with pytest.raises(BoundsError, match=r"^w\[0\] \(a\) = 2 lies outside its range \[0, 1\] "
                                          r"\(3 entries out of bounds\)$"):
        box.check([2.0, 5.0, -0.5], "w")


def test_check_batch_finds_the_row_outside_after_rows_on_the_bounds() -> None:
    # rows exactly on a bound are inside; the first row outside is named in the message
    box = BoxSpace([0.0, 0.0], [1.0, 1.0])
    on = np.array([[0.0, 1.0], [1.0, 0.0]])
    np.testing.assert_array_equal(box.check_batch(on), on)
    for bad in ([2.0, 0.5], [0.5, -1.0]):
        with pytest.raises(BoundsError, match=r"^params\[2\]\[\d\] = -?\d lies outside its "
                                              r"range \[0, 1\]$"):
            box.check_batch(np.vstack([on, bad]))


def test_seed_tree_checks_and_accepts_a_seed_sequence() -> None:
    for seed, message in (("x", r"^seed must be an int, a SeedSequence or None, got 'x'$"),
                          (True, r"^seed must be an int, a SeedSequence or None, got True$"),
                          (-1, r"^seed must be a non-negative integer, got -1$")):
        with pytest.raises(ConfigError, match=message):
            AveragedEvaluator(lambda t, r: 0.0, seed=seed)  # type: ignore[arg-type]

    def episode(theta: np.ndarray, rng: np.random.Generator) -> float:
        return float(rng.normal())

    by_int = AveragedEvaluator(episode, n_rollouts=3, seed=9).costs(np.zeros((2, 1)))
    by_sequence = AveragedEvaluator(episode, n_rollouts=3, seed=np.random.SeedSequence(9))
    np.testing.assert_array_equal(by_sequence.costs(np.zeros((2, 1))), by_int)


def test_rollout_evaluator_by_hand() -> None:
    # roll-out i of call c draws from SeedSequence(seed, spawn_key=(c, i)); a plain tuple is
    # read as a StepOutcome; integer costs and bases come back as float arrays (exact)
    def rollout(step_params: np.ndarray, rng: np.random.Generator) -> tuple:
        q = np.round(10 * rng.normal(size=step_params.shape[0])).astype(np.int64)
        return q, 3, np.ones((step_params.shape[0], 2), dtype=np.int64)

    ev = RolloutEvaluator(rollout, seed=5)  # type: ignore[arg-type]
    params, noise = np.zeros((2, 2)), np.full((2, 4, 2), 0.1)
    for call in range(3):
        out = ev.rollouts(params, noise)
        for i, r in enumerate(out):
            rng = np.random.default_rng(np.random.SeedSequence(5, spawn_key=(call, i)))
            np.testing.assert_array_equal(r.step_costs, np.round(10 * rng.normal(size=4)))
            assert r.step_costs.dtype == np.float64 and r.basis is not None
            assert r.basis.dtype == np.float64 and r.final_cost == 3.0
            np.testing.assert_array_equal(r.noise, noise[i])
    assert ev.state_dict() == {"calls": 3, "episodes": 6}
    with pytest.raises(ShapeError, match=r"^params must have shape \(any, any\), got shape "
                                         r"\(2, 2, 2\)$"):
        ev.rollouts(np.zeros((2, 2, 2)), np.zeros((2, 3, 2)))
    with pytest.raises(ShapeError, match=r"^noise must have shape \(2, any, 2\), got shape "
                                         r"\(2, 3, 3\)$"):
        ev.rollouts(params, np.zeros((2, 3, 3)))
