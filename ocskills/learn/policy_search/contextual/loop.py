"""The contextual policy-search loop: draw contexts, ask, evaluate, tell, record the curve.

An iteration of :func:`optimize_contextual` is

``contexts = sample_contexts(rng, search.popsize)`` (the task's context distribution);
``params = search.ask(contexts)``; ``costs = evaluate.context_costs(contexts, params)``;
``search.tell(contexts, params, costs)``.

The learning curve records the episodes used, the mean cost of the iteration's (exploring)
episodes and, with ``test_contexts``, the mean cost of the policy's mean parameters on those
fixed contexts (ch. 10.5: "every 50 episodes we evaluated the policy at 20 randomly chosen
states, fixed for every evaluation"); test episodes are not counted.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.policy_search.budget import Budget, run_iterations
from ocskills.learn.policy_search.contextual.interface import (
    CallableContextualEvaluator,
    ContextualEvaluator,
    ContextualPolicySearch,
)
from ocskills.learn.policy_search.contextual.policy import ConditionalPolicy
from ocskills.learn.policy_search.loop import CurveRecord

__all__ = [
    "ContextualCurve",
    "ContextualIterationInfo",
    "ContextualResult",
    "optimize_contextual",
]

#: ``sample_contexts(rng, n) -> (n, context_dim)``, e.g. ``CannonTask.sample_context``.
ContextSampler = Callable[[np.random.Generator, int], Any]
#: ``cost(contexts (n, context_dim), params (n, dim)) -> (n,)``.
ContextualCost = Callable[[FloatArray, FloatArray], Any]


@dataclass(frozen=True)
class ContextualIterationInfo:
    """What the callback sees after each iteration.

    Attributes
    ----------
    iteration, episodes : int
        Completed iterations and episodes used for learning so far.
    contexts : ndarray, shape (n, context_dim)
    params : ndarray, shape (n, dim)
    costs : ndarray, shape (n,)
        This iteration's episodes.
    test_cost : float
        Mean cost of the policy mean on the test contexts (NaN without them).
    search : ContextualPolicySearch
        The search itself (read its ``policy``, ``mean(contexts)``, ``state_dict()``).
    """

    iteration: int
    episodes: int
    contexts: FloatArray
    params: FloatArray
    costs: FloatArray
    test_cost: float
    search: ContextualPolicySearch


@dataclass(frozen=True)
class ContextualCurve(CurveRecord):
    """Per-iteration learning curve of a contextual search.

    Attributes
    ----------
    episodes : ndarray of int, shape (n_iter,)
        Episodes used after each iteration.
    batch_mean : ndarray, shape (n_iter,)
        Mean cost of the iteration's episodes (each in its own context).
    test_cost : ndarray, shape (n_iter,)
        Mean cost of the policy mean on the fixed test contexts (NaN without them).
    """

    episodes: IntArray
    batch_mean: FloatArray
    test_cost: FloatArray



@dataclass(frozen=True)
class ContextualResult:
    """Outcome of :func:`optimize_contextual`.

    Attributes
    ----------
    policy : ConditionalPolicy
        The learned ``pi(w | s)``.
    curve : ContextualCurve
        Learning curve.
    iterations, episodes : int
        Iterations run and episodes used.
    stop_reason : str
        ``"n_iterations"``, ``"n_episodes"``, ``"callback"`` or the search's own criterion.
    """

    policy: ConditionalPolicy
    curve: ContextualCurve
    iterations: int
    episodes: int
    stop_reason: str


def _as_contextual_evaluator(evaluate: object) -> ContextualEvaluator:
    if isinstance(evaluate, ContextualEvaluator):
        return evaluate
    if callable(evaluate):
        return CallableContextualEvaluator(evaluate)
    raise ConfigError(
        "evaluate must be a ContextualEvaluator or a callable (contexts, params) -> costs, "
        f"got {type(evaluate).__name__}"
    )


def optimize_contextual(
    search: ContextualPolicySearch,
    evaluate: ContextualEvaluator | ContextualCost,
    sample_contexts: ContextSampler,
    *,
    n_iterations: int | None = None,
    n_episodes: int | None = None,
    seed: SeedLike = None,
    test_contexts: ArrayLike | None = None,
    test_cost: ContextualCost | None = None,
    callback: Callable[[ContextualIterationInfo], bool | None] | None = None,
    progress: bool = False,
) -> ContextualResult:
    """Run a contextual search until a budget is spent.

    Parameters
    ----------
    search : ContextualPolicySearch
        E.g. :class:`~ocskills.learn.policy_search.contextual.rwr.RWR`.
    evaluate : ContextualEvaluator or callable
        ``evaluate(contexts, params) -> costs`` (one episode per row), e.g. ``task.cost``.
    sample_contexts : callable
        ``sample_contexts(rng, n) -> (n, context_dim)``, the task's context distribution
        (e.g. ``task.sample_context``); ``search.popsize`` contexts per iteration.
    n_iterations, n_episodes : int, optional
        The :class:`~ocskills.learn.policy_search.budget.Budget`.
    seed : int, Generator, SeedSequence or None
        Source of the contexts.
    test_contexts : array_like, shape (m, context_dim), optional
        Fixed contexts on which the policy mean is evaluated after each iteration.
    test_cost : callable, optional
        ``test_cost(contexts, params) -> (m,)`` for the test (required with
        ``test_contexts``; its episodes are not counted).
    callback : callable, optional
        ``callback(info) -> bool | None``; returning ``False`` stops the loop.
    progress : bool
        Show a tqdm bar on stderr.

    Returns
    -------
    ContextualResult

    Raises
    ------
    ConfigError
        A bad budget, ``search`` not contextual, or only one of ``test_contexts`` and
        ``test_cost``.
    """
    if not isinstance(search, ContextualPolicySearch):
        raise ConfigError(
            f"optimize_contextual runs a ContextualPolicySearch, got {type(search).__name__}; "
            "a single-situation search runs with optimize"
        )
    budget = Budget(n_iterations, n_episodes)
    if (test_contexts is None) != (test_cost is None):
        raise ConfigError("give test_contexts and test_cost together (or neither)")
    tests = None if test_contexts is None else search.check_contexts(test_contexts)
    evaluator = _as_contextual_evaluator(evaluate)
    rng = make_rng(seed)
    start = int(evaluator.episodes)
    rows: list[tuple[int, float, float]] = []

    def one_iteration() -> tuple[int, bool, str]:
        contexts = search.check_contexts(sample_contexts(rng, search.popsize))
        params = search.ask(contexts)
        costs = np.asarray(evaluator.context_costs(contexts, params), dtype=np.float64)
        search.tell(contexts, params, costs)
        used = int(evaluator.episodes) - start
        test = float("nan")
        if tests is not None and test_cost is not None:
            test = float(np.mean(np.asarray(test_cost(tests, search.mean(tests)),
                                            dtype=np.float64)))
        rows.append((used, float(costs.mean()), test))
        go_on = callback is None or callback(
            ContextualIterationInfo(len(rows), used, contexts, params, costs, test, search)
        ) is not False
        return used, go_on, f"test={test:.4g}"

    n_iter, stop = run_iterations(budget, search, one_iteration, progress=progress)
    arr = np.array(rows, dtype=np.float64).reshape(-1, 3)
    curve = ContextualCurve(episodes=arr[:, 0].astype(np.int64), batch_mean=arr[:, 1].copy(),
                            test_cost=arr[:, 2].copy())
    return ContextualResult(policy=search.policy, curve=curve, iterations=n_iter,
                            episodes=int(curve.episodes[-1]) if n_iter else 0,
                            stop_reason=stop)
