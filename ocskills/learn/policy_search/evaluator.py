"""The evaluator protocols: what a policy-search loop asks of the thing that runs roll-outs.

An evaluator runs episodes for the parameters a search proposes and counts them (the x-axis of
every learning curve, Figs. 8.4, 8.9, 10.3):

- :class:`EpisodeEvaluator`: ``costs(params (n, dim)) -> (n,)``, one (averaged) episode cost per
  parameter vector, for episode-based exploration (ch. 9.3);
- :class:`StepEvaluator`: ``rollouts(params (n, dim), noise (n, T, dim)) -> [StepRollout]``,
  per-step costs and the executed noise, for step-based exploration (ch. 9.2).

The loop checks which protocol it was given against the kind of search (see
:func:`~ocskills.learn.policy_search.loop.optimize`). A plain callable ``params -> costs`` is
wrapped in :class:`CallableEvaluator` (one episode per candidate); :class:`EpisodeRollouts`
lets an episode evaluator drive a step-based search whose noise is held over each roll-out.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.base import check_costs
from ocskills.learn.policy_search.step_based import StepRollout

__all__ = [
    "CallableEvaluator",
    "CountedCallable",
    "EpisodeEvaluator",
    "EpisodeRollouts",
    "Evaluator",
    "StepEvaluator",
    "as_evaluator",
]


@runtime_checkable
class Evaluator(Protocol):
    """Anything that runs episodes and counts them."""

    @property
    def episodes(self) -> int:
        """Episodes run so far."""
        ...


@runtime_checkable
class EpisodeEvaluator(Evaluator, Protocol):
    """Episode costs per parameter vector (episode-based exploration)."""

    def costs(self, params: FloatArray) -> FloatArray:
        """Cost ``C(tau)`` (or a ``K``-roll-out average) of each row of ``params`` (n, dim)."""
        ...


@runtime_checkable
class StepEvaluator(Evaluator, Protocol):
    """Per-step roll-out records (step-based exploration, eq. (9.3))."""

    def rollouts(self, params: FloatArray, noise: FloatArray) -> list[StepRollout]:
        """Run roll-out ``i`` with ``params[i] + noise[i, t]`` at step ``t``; one record each."""
        ...


class CountedCallable:
    """A wrapped cost function that counts one episode per evaluated row.

    Parameters
    ----------
    fn : callable
        The cost function.
    """

    def __init__(self, fn: Callable[..., Any]) -> None:
        if not callable(fn):
            raise ConfigError(f"an evaluator must be callable, got {type(fn).__name__}")
        self._fn = fn
        self._episodes = 0

    @property
    def episodes(self) -> int:
        """Rows evaluated so far."""
        return self._episodes


class CallableEvaluator(CountedCallable):
    """An :class:`EpisodeEvaluator` over a plain ``costs = fn(params)``; one episode per row.

    Parameters
    ----------
    fn : callable
        ``fn(params (n, dim)) -> costs (n,)``.
    """

    def costs(self, params: FloatArray) -> FloatArray:
        """``fn(params)`` as a float array (validated by the search it is told to)."""
        out = np.asarray(self._fn(params), dtype=np.float64)
        self._episodes += int(np.shape(params)[0])
        return out


def as_evaluator(evaluate: object) -> EpisodeEvaluator | StepEvaluator:
    """``evaluate`` itself if it implements a protocol, else a :class:`CallableEvaluator`.

    Raises
    ------
    ConfigError
        ``evaluate`` is neither an evaluator nor callable.
    """
    if isinstance(evaluate, StepEvaluator | EpisodeEvaluator):
        return evaluate
    if callable(evaluate):
        return CallableEvaluator(evaluate)
    raise ConfigError(
        f"evaluate must be an EpisodeEvaluator, a StepEvaluator or a callable params -> costs, "
        f"got {type(evaluate).__name__}"
    )


class EpisodeRollouts:
    """A :class:`StepEvaluator` over an :class:`EpisodeEvaluator`, for noise held per roll-out.

    Roll-out ``i`` runs the constant parameters ``params[i] + noise[i, 0]`` and reports the
    episode cost as its final cost with zero step costs, so ``S_t = C(tau)`` at every step.

    Parameters
    ----------
    evaluator : EpisodeEvaluator
        Gives one cost per parameter vector.
    search_name : str
        Name of the search, for the error message.
    """

    def __init__(self, evaluator: EpisodeEvaluator, search_name: str) -> None:
        self.evaluator = evaluator
        self.search_name = search_name

    @property
    def episodes(self) -> int:
        """Episodes of the wrapped evaluator."""
        return int(self.evaluator.episodes)

    def rollouts(self, params: FloatArray, noise: FloatArray) -> list[StepRollout]:
        """One record per row, ``noise`` kept; see the class docstring.

        Raises
        ------
        ConfigError
            The noise varies within a roll-out: one cost per parameter vector cannot evaluate
            per-step parameters.
        """
        x = check_array("params", params, (None, None))
        eps = check_array("noise", noise, (x.shape[0], None, x.shape[1]))
        if not np.all(eps == eps[:, :1, :]):
            raise ConfigError(
                f"{self.search_name} explores per time step, but "
                f"{type(self.evaluator).__name__} gives one cost per parameter vector; evaluate "
                "it with a StepEvaluator (e.g. RolloutEvaluator) or hold its noise over the "
                "episode (e.g. PI2(noise='episode'))"
            )
        costs = check_costs(self.evaluator.costs(x + eps[:, 0, :]), x.shape[0])
        n_steps = eps.shape[1]
        return [StepRollout(np.zeros(n_steps), eps[i].copy(), float(costs[i]))
                for i in range(x.shape[0])]
