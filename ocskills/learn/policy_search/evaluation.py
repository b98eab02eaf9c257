r"""Evaluating parameter vectors by noisy roll-outs, with an episode counter.

Episode-based search estimates the expected cost of eq. (9.1) by Monte Carlo,

.. math::

    \hat J_K(\theta) = \frac{1}{K} \sum_{k=1}^{K} C(\tau_k), \qquad
    \tau_k \sim p(\tau; \theta), \qquad
    \operatorname{Var} \hat J_K = \frac{\operatorname{Var} C(\tau)}{K},

e.g. ``K = 20`` for the noisy via-point task of ch. 8.3.1. Learning curves are plotted against
the number of *episodes* used, ``K`` per evaluation, which both evaluators count.

Random numbers are reproducible and independent of batching order: call ``c`` of an evaluator
with root seed ``s`` draws from ``SeedSequence(s, spawn_key=(c,))`` (batched cost function) or,
per candidate ``j``, from ``SeedSequence(s, spawn_key=(c, j))``.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import TYPE_CHECKING, Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.protocols import Policy
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.step_based import StepRollout

if TYPE_CHECKING:
    from ocskills.tasks.base import EpisodicTask

#: ``episode_cost(theta, rng) -> C(tau)`` for one noisy episode with parameters ``theta``.
EpisodeCost = Callable[[FloatArray, np.random.Generator], float]
#: ``batch_cost(params, rng, K) -> costs`` of shape (n, K) for parameters of shape (n, dim).
BatchEpisodeCost = Callable[[FloatArray, np.random.Generator, int], Any]

__all__ = [
    "AveragedEvaluator",
    "task_episode_cost",
    "BatchEpisodeCost",
    "EpisodeCost",
    "RolloutEvaluator",
    "StepOutcome",
]


def task_episode_cost(
    task: EpisodicTask,
    make_policy: Callable[[FloatArray], Policy | FloatArray],
    *,
    backend: str = "symbolic",
    noise: bool = True,
    context: ArrayLike | None = None,
) -> EpisodeCost:
    """An :data:`EpisodeCost` that runs one episode of a task with ``tasks.rollout``.

    Parameters
    ----------
    task : EpisodicTask
        E.g. ``make_task("viapoint-1d")``.
    make_policy : callable
        ``make_policy(theta)`` -> a :class:`~ocskills.core.protocols.Policy` or an open-loop
        control array (T, n_u) (e.g. a DMP with tracking controller, a PMP's feedback law).
    backend : {"symbolic", "mujoco"}
        Where the episode runs.
    noise : bool
        Add the task's control noise.
    context : array_like, optional
        Fixed context; drawn from the task per episode if ``None``.

    Returns
    -------
    callable
        ``episode_cost(theta, rng) -> C(tau)``, the task's extrinsic cost of the episode.
    """
    from ocskills.tasks import rollout

    def episode_cost(theta: FloatArray, rng: np.random.Generator) -> float:
        return float(rollout(task, make_policy(theta), rng, backend, context=context,
                             noise=noise).cost)

    return episode_cost


class _SeedTree:
    """Root of reproducible per-call / per-roll-out seed sequences."""

    def __init__(self, seed: int | np.random.SeedSequence | None) -> None:
        if isinstance(seed, bool) or not (
            seed is None or isinstance(seed, int | np.integer | np.random.SeedSequence)
        ):
            raise ConfigError(f"seed must be an int, a SeedSequence or None, got {seed!r}")
        if isinstance(seed, int | np.integer) and seed < 0:
            raise ConfigError(f"seed must be a non-negative integer, got {seed}")
        ss = seed if isinstance(seed, np.random.SeedSequence) else np.random.SeedSequence(seed)
        self.entropy = ss.entropy
        self.prefix = tuple(ss.spawn_key)

    def rng(self, *key: int) -> np.random.Generator:
        """Generator of ``SeedSequence(entropy, spawn_key=prefix + key)``."""
        return np.random.default_rng(
            np.random.SeedSequence(self.entropy, spawn_key=self.prefix + key)
        )


class AveragedEvaluator:
    """Average the cost of ``K`` noisy episodes per candidate, ``hat J_K(theta)``.

    An :class:`~ocskills.learn.policy_search.evaluator.EpisodeEvaluator`; calling it is
    :meth:`costs`.

    Parameters
    ----------
    episode_cost : callable, optional
        ``episode_cost(theta, rng) -> float``: cost of one episode, ``theta`` shape (dim,).
    batch_cost : callable, optional
        ``batch_cost(params, rng, K) -> array (n, K)``: vectorised alternative over candidates
        and roll-outs (give exactly one of the two).
    n_rollouts : int
        Episodes ``K`` averaged per candidate (1 for a noise-free task, 20 in ch. 8.3.1).
    seed : int, SeedSequence or None
        Root seed of the evaluation noise.
    space : BoxSpace, optional
        If given, candidates are validated against it (shape, NaN, bounds).

    Attributes
    ----------
    episodes : int
        Episodes used so far (``K`` per evaluated candidate).
    evaluations : int
        Candidates evaluated so far.
    """

    def __init__(
        self,
        episode_cost: EpisodeCost | None = None,
        *,
        batch_cost: BatchEpisodeCost | None = None,
        n_rollouts: int = 1,
        seed: int | np.random.SeedSequence | None = None,
        space: BoxSpace | None = None,
    ) -> None:
        if (episode_cost is None) == (batch_cost is None):
            raise ConfigError("give exactly one of episode_cost and batch_cost")
        if int(n_rollouts) != n_rollouts or n_rollouts < 1:
            raise ConfigError(f"n_rollouts must be a positive integer, got {n_rollouts!r}")
        self._episode_cost = episode_cost
        self._batch_cost = batch_cost
        self.n_rollouts = int(n_rollouts)
        self.space = space
        self._seeds = _SeedTree(seed)
        self._calls = 0
        self.episodes = 0
        self.evaluations = 0

    def _check_params(self, params: ArrayLike) -> FloatArray:
        if self.space is not None:
            return self.space.check_batch(np.atleast_2d(np.asarray(params, dtype=float)))
        return check_array("params", np.atleast_2d(np.asarray(params, dtype=float)), (None, None))

    def episode_costs(self, params: ArrayLike) -> FloatArray:
        """Costs of the individual episodes, shape (n, K), for ``params`` of shape (n, dim)."""
        x = self._check_params(params)
        n, k = x.shape[0], self.n_rollouts
        call = self._calls
        self._calls += 1
        if self._batch_cost is not None:
            rng = self._seeds.rng(call)
            out = np.asarray(self._batch_cost(x, rng, k), dtype=np.float64)
            if out.shape != (n, k):
                raise ShapeError("batch_cost result", (n, k), out.shape)
        else:
            if self._episode_cost is None:  # pragma: no cover - excluded by __init__
                raise ConfigError("no cost function")
            out = np.empty((n, k))
            for j in range(n):
                rng = self._seeds.rng(call, j)
                for r in range(k):
                    out[j, r] = float(self._episode_cost(x[j], rng))
        self.episodes += n * k
        self.evaluations += n
        return out

    def costs(self, params: ArrayLike) -> FloatArray:
        """Averaged costs ``hat J_K``, shape (n,), for ``params`` of shape (n, dim)."""
        return np.mean(self.episode_costs(params), axis=1)

    __call__ = costs

    def evaluate_one(self, theta: ArrayLike) -> float:
        """``hat J_K(theta)`` of one parameter vector, shape (dim,)."""
        return float(self(np.asarray(theta, dtype=float)[None, :])[0])

    def state_dict(self) -> dict[str, int]:
        """Counters and the call index (the noise of later calls depends on it)."""
        return {"calls": self._calls, "episodes": self.episodes, "evaluations": self.evaluations}

    def load_state_dict(self, state: dict[str, int]) -> None:
        """Restore :meth:`state_dict`; later calls then draw the same noise as before."""
        self._calls = int(state["calls"])
        self.episodes = int(state["episodes"])
        self.evaluations = int(state["evaluations"])


class StepOutcome(NamedTuple):
    """What a step-based roll-out function returns.

    Attributes
    ----------
    step_costs : array_like, shape (T,)
        Immediate costs ``q_t``.
    final_cost : float
        Terminal cost ``phi_T``.
    basis : array_like, shape (T, dim), optional
        Basis activations ``g_t`` of each parameter (``None`` if the policy has none).
    """

    step_costs: ArrayLike
    final_cost: float = 0.0
    basis: ArrayLike | None = None


#: ``rollout_fn(step_params, rng) -> StepOutcome``; ``step_params`` shape (T, dim) holds the
#: parameters used at each step, ``theta + eps_t``.
StepRolloutFn = Callable[[FloatArray, np.random.Generator], StepOutcome]


class RolloutEvaluator:
    """Run per-step perturbed roll-outs for step-based methods (PI2, PoWER, ...).

    A :class:`~ocskills.learn.policy_search.evaluator.StepEvaluator`; calling it is
    :meth:`rollouts`.

    Parameters
    ----------
    rollout_fn : callable
        ``rollout_fn(step_params, rng) -> StepOutcome`` with ``step_params`` of shape (T, dim).
    seed : int, SeedSequence or None
        Root seed of the system noise; roll-out ``j`` of call ``c`` draws from
        ``SeedSequence(seed, spawn_key=(c, j))``.

    Attributes
    ----------
    episodes : int
        Roll-outs executed so far.
    """

    def __init__(
        self, rollout_fn: StepRolloutFn, *, seed: int | np.random.SeedSequence | None = None
    ) -> None:
        self._rollout_fn = rollout_fn
        self._seeds = _SeedTree(seed)
        self._calls = 0
        self.episodes = 0

    def rollouts(self, params: ArrayLike, noise: ArrayLike) -> list[StepRollout]:
        """Execute roll-out ``i`` with ``params[i] + noise[i, t]`` at step ``t``.

        Parameters
        ----------
        params : array_like, shape (n, dim)
        noise : array_like, shape (n, T, dim)

        Returns
        -------
        list of StepRollout
            One record per roll-out, carrying ``noise[i]``.
        """
        x = check_array("params", params, (None, None))
        eps = check_array("noise", noise, (x.shape[0], None, x.shape[1]))
        call = self._calls
        self._calls += 1
        out: list[StepRollout] = []
        for i in range(x.shape[0]):
            rng = self._seeds.rng(call, i)
            res = self._rollout_fn(x[i][None, :] + eps[i], rng)
            if not isinstance(res, StepOutcome):
                res = StepOutcome(*res)
            out.append(StepRollout(
                step_costs=np.asarray(res.step_costs, dtype=np.float64),
                noise=eps[i].copy(),
                final_cost=float(res.final_cost),
                basis=None if res.basis is None else np.asarray(res.basis, dtype=np.float64),
            ))
        self.episodes += x.shape[0]
        return out

    __call__ = rollouts

    def state_dict(self) -> dict[str, int]:
        """Counter and call index."""
        return {"calls": self._calls, "episodes": self.episodes}

    def load_state_dict(self, state: dict[str, int]) -> None:
        """Restore :meth:`state_dict`."""
        self._calls = int(state["calls"])
        self.episodes = int(state["episodes"])
