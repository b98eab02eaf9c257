"""The one policy-search loop: ask, evaluate, tell, record the learning curve.

Every method of :mod:`ocskills.learn.policy_search` runs through :func:`optimize` (template
method, as in Stable-Baselines3): an algorithm only supplies its update. An iteration is

* episode-based: ``params = search.ask()``; ``costs = evaluate(params)``;
  ``search.tell(params, costs)``;
* step-based (``search`` a :class:`StepBasedSearch`): ``params, noise = search.ask_steps()``;
  ``rollouts = evaluate.rollouts(params, noise)``; ``search.tell_rollouts(params, rollouts)``.

Which one runs is decided by the kind of search; the evaluator must match it (an
:class:`EpisodeEvaluator` for an :class:`EpisodeBasedSearch`, a :class:`StepEvaluator` for a
:class:`StepBasedSearch`, or an episode evaluator through :class:`EpisodeRollouts` when the
step-based search holds its noise over each roll-out), else :class:`ConfigError`.

The learning curve records, after each iteration, the episodes used so far (the x-axis of
Figs. 8.4, 8.9), the best and the mean cost of the iteration's candidates, the best cost so
far, and optionally the cost of the search mean evaluated by a separate ``mean_evaluate``
whose episodes are *not* counted (monitoring only).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, fields
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.policy_search.base import PolicySearch
from ocskills.learn.policy_search.budget import Budget, run_iterations
from ocskills.learn.policy_search.episode_based import EpisodeBasedSearch
from ocskills.learn.policy_search.evaluator import (
    EpisodeEvaluator,
    EpisodeRollouts,
    StepEvaluator,
    as_evaluator,
)
from ocskills.learn.policy_search.step_based import StepBasedSearch

__all__ = ["CurveRecord", "IterationInfo", "LearningCurve", "SearchResult", "optimize"]


@dataclass(frozen=True)
class IterationInfo:
    """What the callback sees after each iteration.

    Attributes
    ----------
    iteration : int
        Completed iterations (1 after the first).
    episodes : int
        Episodes used for learning so far.
    params : ndarray, shape (n, dim)
        This iteration's (nominal) candidates.
    costs : ndarray, shape (n,)
        Their costs.
    best_cost : float
        Lowest cost told so far.
    mean_cost : float
        Cost of the search mean (NaN without ``mean_evaluate``).
    search : PolicySearch
        The search itself (read its ``mean``, ``best``, ``state_dict()``).
    """

    iteration: int
    episodes: int
    params: FloatArray
    costs: FloatArray
    best_cost: float
    mean_cost: float
    search: PolicySearch


class CurveRecord:
    """Shared behaviour of the learning-curve dataclasses: one value per iteration.

    The first field is ``episodes`` (int, shape (n_iter,)); every other field has its shape.
    """

    def __post_init__(self) -> None:
        names = [f.name for f in fields(self)]  # type: ignore[arg-type]
        n = np.shape(getattr(self, names[0]))
        if len(n) != 1:
            raise ShapeError(names[0], (None,), n)
        for name in names[1:]:
            if np.shape(getattr(self, name)) != n:
                raise ShapeError(name, n, np.shape(getattr(self, name)))

    def as_dict(self) -> dict[str, list[float]]:
        """Plain lists, for JSON results (NaN kept as ``nan``; episodes as int)."""
        names = [f.name for f in fields(self)]  # type: ignore[arg-type]
        out: dict[str, list[float]] = {names[0]: [int(e) for e in getattr(self, names[0])]}
        out.update({name: np.asarray(getattr(self, name)).tolist() for name in names[1:]})
        return out


@dataclass(frozen=True)
class LearningCurve(CurveRecord):
    """Per-iteration learning curve.

    Attributes
    ----------
    episodes : ndarray of int, shape (n_iter,)
        Episodes used after each iteration.
    batch_best, batch_mean : ndarray, shape (n_iter,)
        Lowest and average cost of the iteration's candidates.
    best_so_far : ndarray, shape (n_iter,)
        Lowest candidate cost up to each iteration.
    mean_cost : ndarray, shape (n_iter,)
        Cost of the search mean (NaN where it was not evaluated).
    """

    episodes: IntArray
    batch_best: FloatArray
    batch_mean: FloatArray
    best_so_far: FloatArray
    mean_cost: FloatArray


    def episodes_to(self, threshold: float, which: str = "best_so_far") -> int | None:
        """Episodes used when the curve ``which`` first reached ``cost <= threshold``.

        Returns ``None`` if it never did (e.g. ``episodes_to_threshold_pmp`` of ch. 8.3.1).
        """
        if which not in ("batch_best", "batch_mean", "best_so_far", "mean_cost"):
            raise ConfigError(f"unknown learning curve {which!r}")
        values = getattr(self, which)
        hit = np.flatnonzero(values <= threshold)
        return None if hit.size == 0 else int(self.episodes[hit[0]])



@dataclass(frozen=True)
class SearchResult:
    """Outcome of :func:`optimize`.

    Attributes
    ----------
    mean : ndarray, shape (dim,)
        Final mean of the search distribution (the learned policy parameters).
    best_params : ndarray, shape (dim,)
        Lowest-cost candidate (a noisy estimate with noisy evaluations).
    best_cost : float
        Its cost.
    curve : LearningCurve
        Learning curve.
    iterations, episodes : int
        Iterations run and episodes used.
    stop_reason : str
        Why the loop ended (``"n_iterations"``, ``"n_episodes"``, ``"callback"`` or the
        search's own criterion).
    """

    mean: FloatArray
    best_params: FloatArray
    best_cost: float
    curve: LearningCurve
    iterations: int
    episodes: int
    stop_reason: str


def _iteration_of(
    search: PolicySearch, evaluate: object
) -> tuple[EpisodeEvaluator | StepEvaluator, Callable[[], tuple[FloatArray, FloatArray]]]:
    """The evaluator (counting episodes) and one ask-evaluate-tell step for this pair.

    Raises
    ------
    ConfigError
        The evaluator does not fit the kind of search, or ``search`` is not a single-situation
        search.
    """
    evaluator = as_evaluator(evaluate)
    name = type(search).__name__
    if isinstance(search, StepBasedSearch):
        step_ev: StepEvaluator = (
            evaluator if isinstance(evaluator, StepEvaluator)
            else EpisodeRollouts(evaluator, name)
        )

        def step_iteration() -> tuple[FloatArray, FloatArray]:
            params, noise = search.ask_steps()
            rollouts = step_ev.rollouts(params, noise)
            search.tell_rollouts(params, rollouts)
            return params, np.array([r.cost for r in rollouts], dtype=np.float64)

        return step_ev, step_iteration
    if isinstance(search, EpisodeBasedSearch):
        if not isinstance(evaluator, EpisodeEvaluator):
            raise ConfigError(
                f"{name} explores episode-wise; evaluate it with costs per candidate (an "
                f"EpisodeEvaluator such as AveragedEvaluator), not with the StepEvaluator "
                f"{type(evaluator).__name__}"
            )
        episode_ev = evaluator

        def episode_iteration() -> tuple[FloatArray, FloatArray]:
            params = search.ask()
            costs = np.asarray(episode_ev.costs(params), dtype=np.float64)
            search.tell(params, costs)
            return params, costs

        return episode_ev, episode_iteration
    raise ConfigError(
        f"optimize runs an EpisodeBasedSearch or a StepBasedSearch, got {name}; a contextual "
        "search runs with optimize_contextual"
    )


def optimize(
    search: PolicySearch,
    evaluate: EpisodeEvaluator | StepEvaluator | Callable[[FloatArray], Any],
    *,
    n_iterations: int | None = None,
    n_episodes: int | None = None,
    mean_evaluate: Callable[[FloatArray], Any] | None = None,
    callback: Callable[[IterationInfo], bool | None] | None = None,
    progress: bool = False,
) -> SearchResult:
    """Run ``search`` until a budget is spent.

    Parameters
    ----------
    search : PolicySearch
        An episode-based (CMAES, ...) or step-based (PI2, ...) search, fresh or restored from a
        ``state_dict``.
    evaluate : EpisodeEvaluator, StepEvaluator or callable
        Episode-based search: an :class:`EpisodeEvaluator` (e.g. :class:`AveragedEvaluator`) or
        a plain ``evaluate(params (n, dim)) -> costs (n,)`` (one episode per candidate).
        Step-based search: a :class:`StepEvaluator` (e.g. :class:`RolloutEvaluator`), or an
        episode evaluator if the search holds its noise over each roll-out.
    n_iterations, n_episodes : int, optional
        The :class:`Budget` (at least one, each positive).
    mean_evaluate : callable, optional
        ``mean_evaluate(params (1, dim)) -> (1,)``: cost of the search mean after each
        iteration, for the learning curve (its episodes are not counted).
    callback : callable, optional
        ``callback(info) -> bool | None``; returning ``False`` stops the loop.
    progress : bool
        Show a tqdm bar on stderr.

    Returns
    -------
    SearchResult

    Raises
    ------
    ConfigError
        A bad budget, or an evaluator that does not fit the kind of search (e.g. a
        :class:`RolloutEvaluator` for CMA-ES, or per-step noise with one cost per candidate).
    """
    budget = Budget(n_iterations, n_episodes)
    evaluator, iteration = _iteration_of(search, evaluate)
    start = int(evaluator.episodes)
    rows: list[tuple[int, float, float, float, float]] = []

    def one_iteration() -> tuple[int, bool, str]:
        params, costs = iteration()
        used = int(evaluator.episodes) - start
        mean_cost = (
            float(np.asarray(mean_evaluate(search.mean[None, :])).reshape(-1)[0])
            if mean_evaluate is not None else float("nan")
        )
        best_cost = search.best[1]
        rows.append((used, float(costs.min()), float(costs.mean()), best_cost, mean_cost))
        go_on = callback is None or callback(
            IterationInfo(len(rows), used, params, costs, best_cost, mean_cost, search)
        ) is not False
        return used, go_on, f"best={best_cost:.4g}"

    n_iter, stop = run_iterations(budget, search, one_iteration, progress=progress)
    arr = np.array(rows, dtype=np.float64).reshape(-1, 5)
    curve = LearningCurve(
        episodes=arr[:, 0].astype(np.int64),
        batch_best=arr[:, 1].copy(),
        batch_mean=arr[:, 2].copy(),
        best_so_far=arr[:, 3].copy(),
        mean_cost=arr[:, 4].copy(),
    )
    best_params, best_cost = search.best
    return SearchResult(
        mean=search.mean,
        best_params=search.mean if best_params is None else best_params,
        best_cost=best_cost,
        curve=curve,
        iterations=n_iter,
        episodes=int(curve.episodes[-1]) if n_iter else 0,
        stop_reason=stop,
    )
