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

from collections.abc import Callable, Iterator
from contextlib import contextmanager
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.policy_search.base import PolicySearch, SearchBase
from ocskills.learn.policy_search.episode_based import EpisodeBasedSearch
from ocskills.learn.policy_search.evaluator import (
    EpisodeEvaluator,
    EpisodeRollouts,
    StepEvaluator,
    as_evaluator,
)
from ocskills.learn.policy_search.step_based import StepBasedSearch

__all__ = ["Budget", "IterationInfo", "LearningCurve", "SearchResult", "optimize"]


@dataclass(frozen=True)
class Budget:
    """When a search loop stops: after ``n_iterations`` updates and/or ``n_episodes`` episodes.

    Attributes
    ----------
    n_iterations : int, optional
        Maximum number of iterations (positive).
    n_episodes : int, optional
        Episode budget (positive); no iteration starts once it is reached (the last may
        overshoot by less than one iteration). At least one of the two is required.

    Raises
    ------
    ConfigError
        Neither budget given, or one that is not a positive integer (a zero budget would return
        a result without any candidate, ``best_cost = inf``).
    """

    n_iterations: int | None = None
    n_episodes: int | None = None

    def __post_init__(self) -> None:
        if self.n_iterations is None and self.n_episodes is None:
            raise ConfigError("give n_iterations and/or n_episodes as the search budget")
        for name in ("n_iterations", "n_episodes"):
            v = getattr(self, name)
            if v is None:
                continue
            try:
                whole = not isinstance(v, bool) and int(v) == v and v >= 1
            except (TypeError, ValueError, OverflowError):
                whole = False
            if not whole:
                raise ConfigError(f"{name} must be a positive integer, got {v!r}")
            object.__setattr__(self, name, int(v))

    def stop(self, iterations: int, episodes: int, search: SearchBase) -> str | None:
        """Why no further iteration starts, or ``None``.

        ``"n_iterations"``, ``"n_episodes"`` or the search's own criterion.
        """
        if self.n_iterations is not None and iterations >= self.n_iterations:
            return "n_iterations"
        if self.n_episodes is not None and episodes >= self.n_episodes:
            return "n_episodes"
        return search.stop_reason


@contextmanager
def progress_bar(enabled: bool, total: int | None, name: str) -> Iterator[Any]:
    """A tqdm bar on stderr while the loop runs (``None`` when disabled)."""
    if not enabled:
        yield None
        return
    from tqdm import tqdm

    bar = tqdm(total=total, desc=name, unit="it", leave=False)
    try:
        yield bar
    finally:
        bar.close()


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


@dataclass(frozen=True)
class LearningCurve:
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

    def __post_init__(self) -> None:
        n = np.shape(self.episodes)
        if len(n) != 1:
            raise ShapeError("episodes", (None,), n)
        for name in ("batch_best", "batch_mean", "best_so_far", "mean_cost"):
            if np.shape(getattr(self, name)) != n:
                raise ShapeError(name, n, np.shape(getattr(self, name)))

    def episodes_to(self, threshold: float, which: str = "best_so_far") -> int | None:
        """Episodes used when the curve ``which`` first reached ``cost <= threshold``.

        Returns ``None`` if it never did (e.g. ``episodes_to_threshold_pmp`` of ch. 8.3.1).
        """
        if which not in ("batch_best", "batch_mean", "best_so_far", "mean_cost"):
            raise ConfigError(f"unknown learning curve {which!r}")
        values = getattr(self, which)
        hit = np.flatnonzero(values <= threshold)
        return None if hit.size == 0 else int(self.episodes[hit[0]])

    def as_dict(self) -> dict[str, list[float]]:
        """Plain lists, for JSON results (NaN kept as ``nan``)."""
        return {
            "episodes": [int(e) for e in self.episodes],
            "batch_best": self.batch_best.tolist(),
            "batch_mean": self.batch_mean.tolist(),
            "best_so_far": self.best_so_far.tolist(),
            "mean_cost": self.mean_cost.tolist(),
        }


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
    search: PolicySearch, evaluate: Any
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
    used = 0
    rows: list[tuple[int, float, float, float, float]] = []
    stop: str | None = None
    with progress_bar(progress, n_iterations, type(search).__name__) as bar:
        while (stop := budget.stop(len(rows), used, search)) is None:
            params, costs = iteration()
            used = int(evaluator.episodes) - start
            mean_cost = (
                float(np.asarray(mean_evaluate(search.mean[None, :])).reshape(-1)[0])
                if mean_evaluate is not None else float("nan")
            )
            best_cost = search.best[1]
            rows.append((used, float(costs.min()), float(costs.mean()), best_cost, mean_cost))
            if bar is not None:
                bar.update(1)
                bar.set_postfix(best=f"{best_cost:.4g}", episodes=used)
            if callback is not None:
                info = IterationInfo(len(rows), used, params, costs, best_cost, mean_cost, search)
                if callback(info) is False:
                    stop = "callback"
                    break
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
        iterations=len(rows),
        episodes=used,
        stop_reason=str(stop),
    )
