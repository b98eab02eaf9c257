r"""Step-based exploration (thesis ch. 9.2: PI2, PoWER, REINFORCE, eNAC).

The parameters are perturbed at every time step, ``theta_t = theta + eps_t`` (eq. (9.3)), and
the update needs the per-step costs and the noise of each roll-out:
:meth:`StepBasedSearch.ask_steps` returns nominal parameters and per-step noise,
:meth:`StepBasedSearch.tell_rollouts` gives one :class:`StepRollout` per roll-out.
"""

from __future__ import annotations

from abc import abstractmethod
from collections.abc import Iterable
from dataclasses import dataclass

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError, SolverError
from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.base import PolicySearch
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["StepBasedSearch", "StepRollout", "check_rollouts"]


@dataclass(frozen=True)
class StepRollout:
    """Per-step record of one roll-out, for step-based methods.

    Attributes
    ----------
    step_costs : ndarray, shape (T,)
        Immediate costs ``q_t`` of the steps ``t = 0 .. T-1`` (negative rewards ``r_t``).
    noise : ndarray, shape (T, dim)
        Exploration noise of each step in parameter units: step ``t`` was executed with the
        parameters ``params + noise[t]`` (eq. (9.3)); ``params`` is the nominal vector passed to
        ``tell_rollouts`` with this record.
    final_cost : float
        Terminal cost ``phi_T`` of the final state (0 if the task has none).
    basis : ndarray, shape (T, dim), optional
        Basis activations ``g_t`` of each parameter at step ``t`` (for a DMP the normalized
        Gaussian features times the phase); ``None`` if the policy supplies none.

    Notes
    -----
    An episode that ends early (the robot fell) still reports ``T`` step costs: pad the steps
    after the end with zeros and put the penalty into ``final_cost`` (or the last real step).
    """

    step_costs: FloatArray
    noise: FloatArray
    final_cost: float = 0.0
    basis: FloatArray | None = None

    def __post_init__(self) -> None:
        costs = check_array("step_costs", self.step_costs, ndim=1)
        n_steps = costs.shape[0]
        if n_steps < 1:
            raise ShapeError("step_costs", (None,), costs.shape)
        noise = check_array("noise", self.noise, (n_steps, None))
        if not np.isfinite(self.final_cost):
            raise NonFiniteError("final_cost")
        object.__setattr__(self, "step_costs", costs)
        object.__setattr__(self, "noise", noise)
        object.__setattr__(self, "final_cost", float(self.final_cost))
        if self.basis is not None:
            basis = check_array("basis", self.basis, noise.shape)
            object.__setattr__(self, "basis", basis)

    @property
    def n_steps(self) -> int:
        """Number of steps ``T``."""
        return int(self.step_costs.shape[0])

    @property
    def cost(self) -> float:
        """Episode cost ``C(tau) = sum_t q_t + phi_T``."""
        return float(np.sum(self.step_costs) + self.final_cost)

    def cost_to_go(self) -> FloatArray:
        """``S_t = phi_T + sum_{j >= t} q_j`` for ``t = 0 .. T-1``, shape (T,)."""
        return np.cumsum(self.step_costs[::-1])[::-1] + self.final_cost


class StepBasedSearch(PolicySearch):
    """A search that explores per time step (eq. (9.3)) and learns from per-step records.

    Parameters
    ----------
    space : BoxSpace
        Parameter box.
    n_steps : int
        Time steps ``T`` of a roll-out (the length of the noise sequences).
    seed : int, Generator, SeedSequence or None
        Source of the random draws.

    Notes
    -----
    Subclasses implement ``popsize``, ``_ask_steps() -> (params, noise)``,
    ``_tell_rollouts(params, rollouts)`` (the update), ``_mean() -> (dim,)`` and
    ``_get_state`` / ``_set_state``. An episode-based evaluator can drive a step-based search
    whose noise is constant over each roll-out (``EpisodeRollouts`` in the loop).
    """

    def __init__(self, space: BoxSpace, n_steps: int, *, seed: SeedLike = None) -> None:
        super().__init__(space, seed=seed)
        if int(n_steps) != n_steps or n_steps < 1:
            raise ConfigError(f"n_steps must be a positive integer, got {n_steps!r}")
        self.n_steps = int(n_steps)

    @abstractmethod
    def _ask_steps(self) -> tuple[FloatArray, FloatArray]:
        """Nominal parameters (n, dim) and per-step noise (n, T, dim), ``params + noise`` in box."""

    @abstractmethod
    def _tell_rollouts(self, params: FloatArray, rollouts: list[StepRollout]) -> None:
        """Update from validated per-step records."""

    def ask_steps(self) -> tuple[FloatArray, FloatArray]:
        """Roll-outs to execute: step ``t`` of roll-out ``i`` uses ``params[i] + noise[i, t]``.

        Returns
        -------
        params : ndarray, shape (popsize, dim)
        noise : ndarray, shape (popsize, n_steps, dim)
            Chosen so that every per-step parameter vector lies inside the bounds.
        """
        params, noise = self._ask_steps()
        n = params.shape[0]
        if noise.shape != (n, self.n_steps, self.dim):
            raise SolverError(f"{type(self).__name__} produced noise of shape {noise.shape}")
        if not np.all(self.space.contains(params[:, None, :] + noise)):
            raise SolverError(f"{type(self).__name__} produced step parameters outside the bounds")
        return params, noise

    def tell_rollouts(self, params: ArrayLike, rollouts: list[StepRollout]) -> None:
        """Give one :class:`StepRollout` per nominal parameter vector and update the search."""
        x = self.space.check_batch(params, "params")
        recs = check_rollouts(rollouts, x.shape[0], self.dim)
        self._tell_rollouts(x, recs)
        self._record(x, np.array([r.cost for r in recs]))


def check_rollouts(rollouts: Iterable[StepRollout], n: int, dim: int) -> list[StepRollout]:
    """Validate ``n`` :class:`StepRollout` records of ``dim`` parameters each."""
    recs = list(rollouts)
    if len(recs) != n:
        raise ShapeError("rollouts", (n,), (len(recs),))
    for i, r in enumerate(recs):
        if not isinstance(r, StepRollout):
            raise ConfigError(f"rollouts[{i}] must be a StepRollout, got {type(r).__name__}")
        if r.noise.shape[1] != dim:
            raise ShapeError(f"rollouts[{i}].noise", (r.n_steps, dim), r.noise.shape)
    return recs
