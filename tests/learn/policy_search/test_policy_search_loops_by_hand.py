"""The two policy-search loops (``optimize``, ``optimize_contextual``) against a record kept by
hand: every curve row, the callback's view, the budget's stop, the messages in full (written
for the survivors of the session-10 mutation run)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.policy_search import (
    CEM,
    CMAES,
    RWR,
    BoxSpace,
    IterationInfo,
    LearningCurve,
    optimize,
    optimize_contextual,
)
from ocskills.learn.policy_search.contextual import ContextualIterationInfo

SPACE = BoxSpace.uniform(2, -5.0, 5.0)
TESTS = np.array([[0.1, 0.2], [-0.3, 0.4], [0.5, -0.5]])


def toy_cost(contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
    return np.sum((params - contexts) ** 2, axis=1)


class _Counted:
    """A contextual evaluator that has counted 100 episodes before the run, two per pair."""

    def __init__(self) -> None:
        self.episodes = 100

    def context_costs(self, contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
        self.episodes += 2 * len(params)
        return toy_cost(contexts, params)


def test_optimize_contextual_records_every_iteration() -> None:
    # RWR (popsize 5, seed 0) for three iterations, contexts from seed 7; each curve row
    # against what the sampler, the test cost and the callback saw (exact: the same floats)
    drawn: list[np.ndarray] = []
    means: list[np.ndarray] = []
    infos: list[ContextualIterationInfo] = []

    def draw(rng: np.random.Generator, n: int) -> list[list[float]]:
        drawn.append(rng.uniform(-1.0, 1.0, (n, 2)))
        return drawn[-1].tolist()  # any array-like

    def test_cost(contexts: np.ndarray, params: np.ndarray) -> list[float]:
        np.testing.assert_array_equal(contexts, TESTS)
        means.append(params.copy())
        return toy_cost(contexts, params).tolist()

    rwr = RWR(SPACE, 2, popsize=5, seed=0)
    ev = _Counted()
    res = optimize_contextual(rwr, ev, draw, n_iterations=3, seed=7, test_contexts=TESTS,
                              test_cost=test_cost, callback=infos.append)
    assert (res.iterations, res.episodes, res.stop_reason) == (3, 30, "n_iterations")
    np.testing.assert_array_equal(res.curve.episodes, [10, 20, 30])
    assert res.curve.episodes.dtype == np.int64 and ev.episodes == 130
    ref = np.random.default_rng(7)
    for i, info in enumerate(infos):
        np.testing.assert_array_equal(drawn[i], ref.uniform(-1.0, 1.0, (5, 2)))
        np.testing.assert_array_equal(info.contexts, drawn[i])
        np.testing.assert_array_equal(info.costs, toy_cost(info.contexts, info.params))
        assert (info.iteration, info.episodes, info.search) == (i + 1, 10 * (i + 1), rwr)
        assert res.curve.batch_mean[i] == info.costs.mean()
        assert res.curve.test_cost[i] == info.test_cost == np.mean(toy_cost(TESTS, means[i]))
    np.testing.assert_array_equal(means[-1], rwr.mean(TESTS))
    assert not np.array_equal(means[0], means[-1])
    np.testing.assert_array_equal(res.policy.mean(TESTS), rwr.mean(TESTS))
    assert res.curve.as_dict()["episodes"] == [10, 20, 30]


def test_optimize_contextual_stops_on_the_callback_and_the_episodes() -> None:
    rwr = RWR(SPACE, 2, popsize=5, seed=0)
    calls: list[int] = []

    def stop_second(info: ContextualIterationInfo) -> bool | None:
        calls.append(info.iteration)
        return False if info.iteration == 2 else None

    res = optimize_contextual(rwr, toy_cost, lambda rng, n: rng.uniform(-1, 1, (n, 2)),
                              n_iterations=5, callback=stop_second)
    assert (res.iterations, res.episodes, res.stop_reason, calls) == (2, 10, "callback", [1, 2])
    assert np.all(np.isnan(res.curve.test_cost)) and res.curve.test_cost.shape == (2,)
    # a callback returning 0 (falsy, but not False) goes on
    res = optimize_contextual(RWR(SPACE, 2, popsize=5, seed=0), toy_cost,
                              lambda rng, n: rng.uniform(-1, 1, (n, 2)), n_episodes=12,
                              callback=lambda info: 0)  # type: ignore[arg-type,return-value]
    assert (res.iterations, res.episodes, res.stop_reason) == (3, 15, "n_episodes")


def test_optimize_contextual_messages() -> None:
    rwr = RWR(SPACE, 2, popsize=5, seed=0)

    def draw(rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(-1, 1, (n, 2))

    with pytest.raises(ConfigError, match=r"^optimize_contextual runs a ContextualPolicySearch, "
                                          r"got CMAES; a single-situation search runs with "
                                          r"optimize$"):
        optimize_contextual(CMAES(SPACE), toy_cost, draw, n_iterations=1)  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"^give test_contexts and test_cost together \(or "
                                          r"neither\)$"):
        optimize_contextual(rwr, toy_cost, draw, n_iterations=1, test_cost=toy_cost)
    with pytest.raises(ConfigError, match=re.escape(
            "evaluate must be a ContextualEvaluator or a callable (contexts, params) -> costs, "
            "got int") + "$"):
        optimize_contextual(rwr, 3, draw, n_iterations=1)  # type: ignore[arg-type]
    with pytest.raises(ShapeError, match=r"^contexts must have shape \(any, 2\), got shape "
                                         r"\(1, 3\)$"):
        optimize_contextual(rwr, toy_cost, draw, n_iterations=1, test_contexts=np.zeros((1, 3)),
                            test_cost=toy_cost)
    assert rwr.iteration == 0


def test_optimize_contextual_progress_and_float_costs(capsys: pytest.CaptureFixture[str]
                                                      ) -> None:
    # integer costs come back as float64 in the callback; the bar only when asked, with the
    # last test cost in its postfix (4.4g of the test mean)
    infos: list[ContextualIterationInfo] = []

    def int_cost(contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
        return np.round(toy_cost(contexts, params)).astype(np.int64)

    def draw(rng: np.random.Generator, n: int) -> np.ndarray:
        return rng.uniform(-1, 1, (n, 2))

    res = optimize_contextual(RWR(SPACE, 2, popsize=5, seed=0), int_cost, draw, n_iterations=2,
                              seed=1, callback=infos.append)
    assert capsys.readouterr().err == ""
    assert all(info.costs.dtype == np.float64 for info in infos)
    assert res.curve.batch_mean[1] == infos[1].costs.mean()
    res = optimize_contextual(RWR(SPACE, 2, popsize=5, seed=0), toy_cost, draw, n_iterations=2,
                              seed=1, test_contexts=TESTS, test_cost=toy_cost, progress=True)
    err = capsys.readouterr().err
    assert "RWR" in err and "2/2" in err and f"test={res.curve.test_cost[-1]:.4g}" in err


# -- optimize (the episode- and step-based loop) -------------------------------------------------
class _CountedEpisodes:
    """An episode evaluator that has counted 50 episodes before the run, one per candidate."""

    def __init__(self) -> None:
        self.episodes = 50

    def costs(self, params: np.ndarray) -> np.ndarray:
        self.episodes += len(params)
        return np.round(np.sum((params - 1.0) ** 2, axis=1), 6)


def test_optimize_records_every_iteration() -> None:
    # CEM (popsize 10, two elites, seed 2) for four iterations; each curve row against what
    # the callback and mean_evaluate saw (exact: the same floats)
    infos: list[IterationInfo] = []
    means: list[np.ndarray] = []

    def mean_cost(mean: np.ndarray) -> np.ndarray:
        means.append(mean.copy())
        return np.array([[np.sum(mean**2)]])  # shape (1, 1): its one value is read

    ev = _CountedEpisodes()
    cem = CEM(SPACE, popsize=10, seed=2)
    res = optimize(cem, ev, n_iterations=4, mean_evaluate=mean_cost, callback=infos.append)
    assert (res.iterations, res.episodes, res.stop_reason, ev.episodes) == (4, 40, "n_iterations",
                                                                          90)
    np.testing.assert_array_equal(res.curve.episodes, [10, 20, 30, 40])
    assert res.curve.episodes.dtype == np.int64
    best = np.inf
    for i, info in enumerate(infos):
        assert (info.iteration, info.episodes, info.search) == (i + 1, 10 * (i + 1), cem)
        assert means[i].shape == (1, 2)
        np.testing.assert_array_equal(info.costs, ev.costs(info.params))
        best = min(best, info.costs.min())
        row = [res.curve.batch_best[i], res.curve.batch_mean[i], res.curve.best_so_far[i],
               res.curve.mean_cost[i]]
        assert row == [info.costs.min(), info.costs.mean(), best, np.sum(means[i] ** 2)]
        assert (info.best_cost, info.mean_cost) == (best, np.sum(means[i] ** 2))
    np.testing.assert_array_equal(res.mean, cem.mean)
    np.testing.assert_array_equal(res.best_params, cem.best[0])
    assert not np.array_equal(res.best_params, res.mean)  # the mean of two elites is no sample
    assert res.best_cost == best == cem.best[1]
    np.testing.assert_array_equal(ev.costs(res.best_params[None]), [best])


def test_optimize_without_mean_evaluate_stops_on_the_callback(
        capsys: pytest.CaptureFixture[str]) -> None:
    class IntCosts(_CountedEpisodes):
        def costs(self, params: np.ndarray) -> np.ndarray:
            return np.round(super().costs(params)).astype(np.int64)

    infos: list[IterationInfo] = []

    def two(info: IterationInfo) -> bool:
        infos.append(info)
        return info.iteration < 2

    res = optimize(CEM(SPACE, popsize=6, seed=2), IntCosts(), n_iterations=5, callback=two)
    assert (res.iterations, res.episodes, res.stop_reason) == (2, 12, "callback")
    assert all(info.costs.dtype == np.float64 for info in infos)  # integer costs as floats
    assert np.all(np.isnan(res.curve.mean_cost)) and res.curve.mean_cost.shape == (2,)
    assert capsys.readouterr().err == ""
    res = optimize(CEM(SPACE, popsize=6, seed=2), _CountedEpisodes(), n_iterations=2,
                   progress=True)
    err = capsys.readouterr().err
    assert "CEM" in err and "2/2" in err and f"best={res.best_cost:.4g}" in err


def test_optimize_messages() -> None:
    with pytest.raises(ConfigError, match=r"^optimize runs an EpisodeBasedSearch or a "
                                          r"StepBasedSearch, got RWR; a contextual search runs "
                                          r"with optimize_contextual$"):
        optimize(RWR(SPACE, 2, popsize=5), _CountedEpisodes(),  # type: ignore[arg-type]
                 n_iterations=1)
    with pytest.raises(ConfigError, match=r"^evaluate must be an EpisodeEvaluator, a "
                                          r"StepEvaluator or a callable params -> costs, got "
                                          r"str$"):
        optimize(CEM(SPACE), "cost", n_iterations=1)  # type: ignore[arg-type]


def test_learning_curve_shapes_in_full() -> None:
    fields: dict = {"episodes": np.arange(3), "batch_best": np.zeros(3), "batch_mean": np.zeros(3),
              "best_so_far": np.zeros(3), "mean_cost": np.zeros(3)}
    for name, bad, message in (
            ("episodes", np.zeros((2, 1), dtype=int),
             r"^episodes must have shape \(any,\), got shape \(2, 1\)$"),
            ("batch_best", np.zeros(2), r"^batch_best must have shape \(3,\), got shape \(2,\)$"),
            ("mean_cost", np.zeros(4), r"^mean_cost must have shape \(3,\), got shape \(4,\)$")):
        with pytest.raises(ShapeError, match=message):
            LearningCurve(**{**fields, name: bad})


def test_best_candidate_keeps_the_first_of_equal_costs_and_counts_rows() -> None:
    # CEM with popsize 5 in 2 dimensions (rows != columns): 5 candidates per update; equal
    # costs in the second update do not replace the first update's best (strictly lower only)
    cem = CEM(SPACE, popsize=5, seed=3)
    first = cem.ask()
    cem.tell(first, [2.0, 1.0, 3.0, 1.0, 4.0])
    np.testing.assert_array_equal(cem.best[0], first[1])
    second = cem.ask()
    cem.tell(second, [1.0, 1.0, 1.0, 1.0, 1.0])
    np.testing.assert_array_equal(cem.best[0], first[1])
    assert (cem.best[1], cem.iteration, cem.n_candidates) == (1.0, 2, 10)
    third = cem.ask()
    cem.tell(third, [5.0, 0.5, 5.0, 5.0, 5.0])
    np.testing.assert_array_equal(cem.best[0], third[1])
    assert cem.best[1] == 0.5 and type(cem.best[1]) is float
    fresh = CEM(SPACE, popsize=5)
    assert fresh.best[0] is None and fresh.best[1] == np.inf
    with pytest.raises(ConfigError, match=r"^space must be a BoxSpace, got str$"):
        CEM("box")  # type: ignore[arg-type]


class _ConvergedCEM(CEM):
    """A CEM that reports convergence before its first iteration."""

    @property
    def stop_reason(self) -> str | None:
        return "converged"


class _ConvergedRWR(RWR):
    """An RWR that reports convergence before its first iteration."""

    @property
    def stop_reason(self) -> str | None:
        return "converged"


def test_a_search_converged_from_the_start_runs_no_iteration() -> None:
    # no candidate told: the result is the search mean with cost inf, no episode, empty curves
    cem = _ConvergedCEM(SPACE, mean=[1.0, -2.0], popsize=5)
    res = optimize(cem, _CountedEpisodes(), n_iterations=3)
    assert (res.iterations, res.episodes, res.stop_reason) == (0, 0, "converged")
    np.testing.assert_array_equal(res.best_params, [1.0, -2.0])
    assert res.best_cost == np.inf and res.curve.episodes.shape == (0,)
    res_c = optimize_contextual(_ConvergedRWR(SPACE, 2, popsize=5), _Counted(),
                                lambda rng, n: rng.uniform(-1, 1, (n, 2)), n_iterations=3)
    assert (res_c.iterations, res_c.episodes, res_c.stop_reason) == (0, 0, "converged")
    assert res_c.curve.test_cost.shape == (0,)


def test_optimize_contextual_holds_an_evaluators_integer_costs_as_floats() -> None:
    class IntCounted(_Counted):
        def context_costs(self, contexts: np.ndarray, params: np.ndarray) -> np.ndarray:
            return np.round(super().context_costs(contexts, params)).astype(np.int64)

    infos: list[ContextualIterationInfo] = []
    optimize_contextual(RWR(SPACE, 2, popsize=5, seed=0), IntCounted(),
                        lambda rng, n: rng.uniform(-1, 1, (n, 2)), n_iterations=2,
                        callback=infos.append)
    assert [info.costs.dtype for info in infos] == [np.float64, np.float64]
