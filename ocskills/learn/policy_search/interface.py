r"""The ask/tell interface of episodic policy search (thesis ch. 9).

Every method searches a parameter vector ``theta`` of a movement primitive inside a box
(:class:`~ocskills.learn.policy_search.search_space.BoxSpace`) for

.. math::

    \theta^* = \arg\min_\theta J(\theta), \qquad
    J(\theta) = \int_\tau p(\tau; \theta) C(\tau) d\tau          \quad \text{eq. (9.1)}

with the episode cost ``C(tau)`` to *minimize* (the negative summed reward of eq. (9.1)).
The thesis distinguishes two kinds of exploration (ch. 9.1):

*episode-based* methods (CMA-ES, FD, PGPE, CEM; ch. 9.3)
    draw one parameter vector per roll-out and only need its cost: ``ask()`` returns the
    candidates, ``tell(params, costs)`` gives their costs.
*step-based* methods (PI2, PoWER, REINFORCE, eNAC; ch. 9.2)
    perturb the parameters at every time step, ``theta_t = theta + eps_t`` (eq. (9.3)), and
    need per-step costs and the noise of each roll-out: ``ask_steps()`` returns nominal
    parameters and per-step noise, ``tell_rollouts(params, rollouts)`` gives one
    :class:`StepRollout` per roll-out.

Template method: the public :meth:`EpisodicSearch.ask` / :meth:`EpisodicSearch.tell` validate
their arguments, keep the best candidate and count iterations; an algorithm only implements
``_ask``, ``_tell`` (its update), ``_mean``, ``popsize`` and its state.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any

import numpy as np

from ocskills.core.exceptions import ConfigError, NonFiniteError, ShapeError, SolverError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["EpisodicSearch", "StepBasedSearch", "StepRollout", "check_costs"]


def check_costs(costs: Any, n: int) -> FloatArray:
    """Validate one cost per candidate, shape (n,), rejecting NaN with the candidate index.

    ``+inf`` is rejected as well: a failed roll-out should be given a large finite cost (e.g.
    the task's fall penalty) so that rank- and weight-based updates stay defined.

    Raises
    ------
    ShapeError
        Not exactly ``n`` costs.
    NonFiniteError
        A cost is NaN or infinite; the message names the candidates.
    """
    arr = check_array("costs", costs, (n,), finite=False)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        kinds = ", ".join(f"costs[{i}] = {arr[i]}" for i in bad[:5])
        err = NonFiniteError("costs", bad.tolist())
        err.args = (
            f"costs must be finite, one per candidate, got {kinds}; evaluate those candidates "
            "again or assign them a finite penalty cost",
        )
        raise err
    return arr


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


class EpisodicSearch(ABC):
    """Abstract ask/tell search over a :class:`BoxSpace` (episode-based exploration).

    Parameters
    ----------
    space : BoxSpace
        Parameter box; every candidate of :meth:`ask` lies inside it.
    seed : int, Generator, SeedSequence or None
        Source of all random draws of the search.

    Notes
    -----
    Subclasses implement ``popsize``, ``_ask() -> (n, dim)`` (candidates in parameter units,
    inside the box), ``_tell(params, costs)`` (the update), ``_mean() -> (dim,)`` and
    ``_get_state`` / ``_set_state``. Costs are always minimized.
    """

    def __init__(self, space: BoxSpace, *, seed: SeedLike = None) -> None:
        if not isinstance(space, BoxSpace):
            raise ConfigError(f"space must be a BoxSpace, got {type(space).__name__}")
        self.space = space
        self._rng = make_rng(seed)
        self._iteration = 0
        self._n_candidates = 0
        self._best_params: FloatArray | None = None
        self._best_cost = float("inf")

    # -- to implement -----------------------------------------------------------------------
    @property
    @abstractmethod
    def popsize(self) -> int:
        """Number of candidates per :meth:`ask`."""

    @abstractmethod
    def _ask(self) -> FloatArray:
        """Candidates of this iteration in parameter units, shape (popsize, dim)."""

    @abstractmethod
    def _tell(self, params: FloatArray, costs: FloatArray) -> None:
        """Update the search distribution from validated candidates and their costs."""

    @abstractmethod
    def _mean(self) -> FloatArray:
        """Current mean (the policy the search would return now), shape (dim,)."""

    @abstractmethod
    def _get_state(self) -> dict[str, Any]:
        """Algorithm state (deep-copied, picklable)."""

    @abstractmethod
    def _set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`_get_state` returned."""

    # -- public template --------------------------------------------------------------------
    @property
    def dim(self) -> int:
        """Number of searched parameters."""
        return self.space.dim

    @property
    def iteration(self) -> int:
        """Number of completed updates (``tell`` calls)."""
        return self._iteration

    @property
    def n_candidates(self) -> int:
        """Number of candidates told so far (each one an episode or a K-roll-out average)."""
        return self._n_candidates

    @property
    def mean(self) -> FloatArray:
        """Current mean of the search distribution in parameter units, shape (dim,)."""
        return self.space.clip(self._mean())

    @property
    def best(self) -> tuple[FloatArray | None, float]:
        """``(params, cost)`` of the lowest-cost candidate told so far (``(None, inf)`` before).

        With noisy evaluations this is the lowest *estimate*, biased low; re-evaluate it.
        """
        return (None if self._best_params is None else self._best_params.copy(), self._best_cost)

    @property
    def stop_reason(self) -> str | None:
        """Why the search cannot usefully continue (converged distribution), else ``None``."""
        return None

    def ask(self) -> FloatArray:
        """Candidates to evaluate next, shape (popsize, dim), each inside the bounds."""
        params = np.asarray(self._ask(), dtype=np.float64)
        if params.ndim != 2 or params.shape[1] != self.dim or not np.all(np.isfinite(params)):
            raise SolverError(
                f"{type(self).__name__} produced invalid candidates of shape {params.shape}"
            )
        if not np.all(self.space.contains(params)):
            raise SolverError(f"{type(self).__name__} produced candidates outside the bounds")
        return params

    def tell(self, params: Any, costs: Any) -> None:
        """Give the costs of evaluated candidates and update the search.

        Parameters
        ----------
        params : array_like, shape (n, dim)
            The evaluated candidates (normally those of the last :meth:`ask`).
        costs : array_like, shape (n,)
            Their costs, to minimize; NaN or inf raise :class:`NonFiniteError`.
        """
        x = self.space.check_batch(params, "params")
        c = check_costs(costs, x.shape[0])
        self._tell(x, c)
        self._record(x, c)

    def tell_rollouts(self, params: Any, rollouts: list[StepRollout]) -> None:
        """Give per-step roll-out records; episode-based methods use only their costs.

        Raises
        ------
        ConfigError
            A record carries non-zero step noise: an episode-based method cannot attribute
            per-step exploration; use a step-based method (e.g. PI2) or noise-free roll-outs.
        """
        x = self.space.check_batch(params, "params")
        recs = _check_rollouts(rollouts, x.shape[0], self.dim)
        if any(np.any(r.noise != 0.0) for r in recs):
            raise ConfigError(
                f"{type(self).__name__} explores episode-wise and cannot use per-step noise; "
                "tell it noise-free roll-outs (noise == 0) or use a step-based method such as PI2"
            )
        self.tell(x, [r.cost for r in recs])

    def state_dict(self) -> dict[str, Any]:
        """A deep-copied, picklable snapshot; :meth:`load_state_dict` continues identically."""
        return {
            "class": type(self).__name__,
            "space": (self.space.lower.copy(), self.space.upper.copy()),
            "iteration": self._iteration,
            "n_candidates": self._n_candidates,
            "best_params": None if self._best_params is None else self._best_params.copy(),
            "best_cost": self._best_cost,
            "rng": copy.deepcopy(self._rng.bit_generator.state),
            "algorithm": self._get_state(),
        }

    def load_state_dict(self, state: dict[str, Any]) -> None:
        """Restore a snapshot of the same class over the same box.

        Raises
        ------
        ConfigError
            The snapshot belongs to another algorithm or another box.
        """
        if state.get("class") != type(self).__name__:
            raise ConfigError(
                f"state of {state.get('class')!r} cannot be loaded into {type(self).__name__}"
            )
        lo, hi = state["space"]
        if not (np.array_equal(lo, self.space.lower) and np.array_equal(hi, self.space.upper)):
            raise ConfigError("state was saved for a different search space (bounds differ)")
        self._iteration = int(state["iteration"])
        self._n_candidates = int(state["n_candidates"])
        best = state["best_params"]
        self._best_params = None if best is None else np.array(best, dtype=np.float64)
        self._best_cost = float(state["best_cost"])
        self._rng.bit_generator.state = copy.deepcopy(state["rng"])
        self._set_state(copy.deepcopy(state["algorithm"]))

    # -- helpers ----------------------------------------------------------------------------
    def _record(self, params: FloatArray, costs: FloatArray) -> None:
        j = int(np.argmin(costs))
        if costs[j] < self._best_cost:
            self._best_cost = float(costs[j])
            self._best_params = params[j].copy()
        self._iteration += 1
        self._n_candidates += int(params.shape[0])


class StepBasedSearch(EpisodicSearch):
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
    Subclasses implement, besides the episode-based hooks, ``_ask_steps() -> (params, noise)``
    and ``_tell_rollouts(params, rollouts)``.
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

    def tell_rollouts(self, params: Any, rollouts: list[StepRollout]) -> None:
        """Give one :class:`StepRollout` per nominal parameter vector and update the search."""
        x = self.space.check_batch(params, "params")
        recs = _check_rollouts(rollouts, x.shape[0], self.dim)
        self._tell_rollouts(x, recs)
        self._record(x, np.array([r.cost for r in recs]))


def _check_rollouts(rollouts: Any, n: int, dim: int) -> list[StepRollout]:
    recs = list(rollouts)
    if len(recs) != n:
        raise ShapeError("rollouts", (n,), (len(recs),))
    for i, r in enumerate(recs):
        if not isinstance(r, StepRollout):
            raise ConfigError(f"rollouts[{i}] must be a StepRollout, got {type(r).__name__}")
        if r.noise.shape[1] != dim:
            raise ShapeError(f"rollouts[{i}].noise", (r.n_steps, dim), r.noise.shape)
    return recs
