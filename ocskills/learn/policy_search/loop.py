"""The one policy-search loop: ask, evaluate, tell, record the learning curve.

Every method of :mod:`ocskills.learn.policy_search` runs through :func:`optimize` (template
method, as in Stable-Baselines3): an algorithm only supplies its update. An iteration is

* episode-based: ``params = search.ask()``; ``costs = evaluate(params)``;
  ``search.tell(params, costs)``;
* step-based (``evaluate`` is a :class:`RolloutEvaluator` and ``search`` a
  :class:`StepBasedSearch`): ``params, noise = search.ask_steps()``;
  ``rollouts = evaluate(params, noise)``; ``search.tell_rollouts(params, rollouts)``.

The learning curve records, after each iteration, the episodes used so far (the x-axis of
Figs. 8.4, 8.9), the best and the mean cost of the iteration's candidates, the best cost so
far, and optionally the cost of the search mean evaluated by a separate ``mean_evaluate``
whose episodes are *not* counted (monitoring only).
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.policy_search.interface import EpisodicSearch, StepBasedSearch

__all__ = ["IterationInfo", "LearningCurve", "SearchResult", "optimize"]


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
    search : EpisodicSearch
        The search itself (read its ``mean``, ``best``, ``state_dict()``).
    """

    iteration: int
    episodes: int
    params: FloatArray
    costs: FloatArray
    best_cost: float
    mean_cost: float
    search: EpisodicSearch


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


def _episodes(evaluate: Any) -> int:
    return int(evaluate.episodes)


def optimize(
    search: EpisodicSearch,
    evaluate: Callable[..., Any],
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
    search : EpisodicSearch
        Any search (CMAES, PI2, ...), fresh or restored from a ``state_dict``.
    evaluate : callable
        Episode-based: ``evaluate(params (n, dim)) -> costs (n,)`` (e.g. an
        :class:`AveragedEvaluator`); step-based: a :class:`RolloutEvaluator`. Its ``episodes``
        attribute, if present, is the episode count; else each candidate counts one episode.
    n_iterations : int, optional
        Maximum number of iterations.
    n_episodes : int, optional
        Episode budget; no iteration starts once it is reached (the last may overshoot by
        less than one iteration). At least one of the two budgets is required.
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
    """
    if n_iterations is None and n_episodes is None:
        raise ConfigError("give n_iterations and/or n_episodes as the search budget")
    for name, v in (("n_iterations", n_iterations), ("n_episodes", n_episodes)):
        if v is not None and (int(v) != v or v < 0):
            raise ConfigError(f"{name} must be a non-negative integer, got {v!r}")
    step_based = bool(getattr(evaluate, "step_based", False))
    if step_based and not isinstance(search, StepBasedSearch):
        raise ConfigError(
            f"{type(search).__name__} explores episode-wise; evaluate it with costs per "
            "candidate (e.g. AveragedEvaluator), not with a RolloutEvaluator"
        )
    step_search = search if step_based and isinstance(search, StepBasedSearch) else None
    counted = hasattr(evaluate, "episodes")
    start = _episodes(evaluate) if counted else 0
    used = 0
    rows: list[tuple[int, float, float, float, float]] = []
    stop = "n_iterations"
    bar = None
    if progress:
        from tqdm import tqdm

        bar = tqdm(total=n_iterations, desc=type(search).__name__, unit="it", leave=False)
    try:
        it = 0
        while True:
            if n_iterations is not None and it >= n_iterations:
                stop = "n_iterations"
                break
            if n_episodes is not None and used >= n_episodes:
                stop = "n_episodes"
                break
            if search.stop_reason is not None:
                stop = search.stop_reason
                break
            if step_search is not None:
                params, noise = step_search.ask_steps()
                rollouts = evaluate(params, noise)
                step_search.tell_rollouts(params, rollouts)
                costs = np.array([r.cost for r in rollouts], dtype=np.float64)
            else:
                params = search.ask()
                costs = np.asarray(evaluate(params), dtype=np.float64)
                search.tell(params, costs)
            it += 1
            used = _episodes(evaluate) - start if counted else used + params.shape[0]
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
                info = IterationInfo(it, used, params, costs, best_cost, mean_cost, search)
                if callback(info) is False:
                    stop = "callback"
                    break
    finally:
        if bar is not None:
            bar.close()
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
        stop_reason=stop,
    )
