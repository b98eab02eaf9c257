"""The two policy-search loops (``optimize``, ``optimize_contextual``) against a record kept by
hand: every curve row, the callback's view, the budget's stop, the messages in full (written
for the survivors of the session-10 mutation run)."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.learn.policy_search import CMAES, RWR, BoxSpace, optimize_contextual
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
