r"""What every policy search shares, and the base of the single-situation searches (ch. 9).

Every method searches a parameter vector ``theta`` of a movement primitive inside a box
(:class:`~ocskills.learn.policy_search.search_space.BoxSpace`) for

.. math::

    \theta^* = \arg\min_\theta J(\theta), \qquad
    J(\theta) = \int_\tau p(\tau; \theta) C(\tau) d\tau          \quad \text{eq. (9.1)}

with the episode cost ``C(tau)`` to *minimize* (the negative summed reward of eq. (9.1)).

- :class:`SearchBase` owns the bookkeeping of any search: the box, the random generator
  (seeding), the iteration and episode counters and the checkpoint (``state_dict``).
- :class:`PolicySearch` adds the single-situation bookkeeping, the best candidate so far and
  the current mean; :class:`~ocskills.learn.policy_search.episode_based.EpisodeBasedSearch`
  and :class:`~ocskills.learn.policy_search.step_based.StepBasedSearch` add the ask/tell pair
  of their kind of exploration (ch. 9.1). The contextual searches of ch. 9.4 and 10 derive from
  :class:`SearchBase` (:mod:`ocskills.learn.policy_search.contextual`).

Template method: the public methods validate their arguments and keep the books; an algorithm
implements its update (``_tell`` or ``_tell_rollouts``), its sampling, ``popsize`` and its state.
"""

from __future__ import annotations

import copy
from abc import ABC, abstractmethod
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, NonFiniteCostError, NonFiniteError
from ocskills.core.seeding import SeedLike, make_rng
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["PolicySearch", "SearchBase", "check_costs"]


def check_costs(costs: ArrayLike, n: int) -> FloatArray:
    """Validate one cost per candidate, shape (n,), rejecting NaN and inf.

    ``+inf`` is rejected as well: a failed roll-out should be given a large finite cost (e.g.
    the task's fall penalty) so that rank- and weight-based updates stay defined.

    Raises
    ------
    ShapeError
        Not exactly ``n`` costs.
    NonFiniteCostError
        A cost is NaN or infinite; the message names the candidates and their costs.
    """
    try:
        return check_array("costs", costs, (n,))
    except NonFiniteError as exc:
        arr = np.asarray(costs, dtype=np.float64).reshape(-1)
        raise NonFiniteCostError({int(i): float(arr[i]) for i in exc.indices or ()}) from exc


class SearchBase(ABC):
    """Bookkeeping shared by every search over a :class:`BoxSpace`.

    Parameters
    ----------
    space : BoxSpace
        Parameter box; every candidate the search proposes lies inside it.
    seed : int, Generator, SeedSequence or None
        Source of all random draws of the search.

    Notes
    -----
    Subclasses implement ``popsize``, ``_get_state`` / ``_set_state`` (the algorithm's own
    state) and ``_books`` / ``_load_books`` (the bookkeeping of their kind of search) and call
    :meth:`_count` once per update.
    """

    def __init__(self, space: BoxSpace, *, seed: SeedLike = None) -> None:
        if not isinstance(space, BoxSpace):
            raise ConfigError(f"space must be a BoxSpace, got {type(space).__name__}")
        self.space = space
        self._rng = make_rng(seed)
        self._iteration = 0
        self._n_candidates = 0

    # -- to implement -----------------------------------------------------------------------
    @property
    @abstractmethod
    def popsize(self) -> int:
        """Number of candidates (episodes) per iteration."""

    @abstractmethod
    def _get_state(self) -> dict[str, Any]:
        """Algorithm state (deep-copied, picklable)."""

    @abstractmethod
    def _set_state(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`_get_state` returned."""

    # -- bookkeeping ------------------------------------------------------------------------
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
    def stop_reason(self) -> str | None:
        """Why the search cannot usefully continue (converged distribution), else ``None``."""
        return None

    def _count(self, n: int) -> None:
        """Book one completed update over ``n`` candidates."""
        self._iteration += 1
        self._n_candidates += int(n)

    @abstractmethod
    def _books(self) -> dict[str, Any]:
        """Bookkeeping of the kind of search (best so far, history) for the checkpoint."""

    @abstractmethod
    def _load_books(self, state: dict[str, Any]) -> None:
        """Restore what :meth:`_books` returned."""

    def state_dict(self) -> dict[str, Any]:
        """A deep-copied, picklable snapshot; :meth:`load_state_dict` continues identically."""
        return {
            "class": type(self).__name__,
            "space": (self.space.lower.copy(), self.space.upper.copy()),
            "iteration": self._iteration,
            "n_candidates": self._n_candidates,
            "rng": copy.deepcopy(self._rng.bit_generator.state),
            "books": copy.deepcopy(self._books()),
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
        self._rng.bit_generator.state = copy.deepcopy(state["rng"])
        self._load_books(copy.deepcopy(state["books"]))
        self._set_state(copy.deepcopy(state["algorithm"]))


class PolicySearch(SearchBase):
    """A single-situation search: one search distribution over ``theta``, minimizing eq. (9.1).

    Adds to :class:`SearchBase` the lowest-cost candidate told so far (:attr:`best`) and the
    current mean (:attr:`mean`). Subclasses implement ``_mean() -> (dim,)`` besides the hooks
    of their kind of exploration.
    """

    def __init__(self, space: BoxSpace, *, seed: SeedLike = None) -> None:
        super().__init__(space, seed=seed)
        self._best_params: FloatArray | None = None
        self._best_cost = float("inf")

    @abstractmethod
    def _mean(self) -> FloatArray:
        """Current mean (the policy the search would return now), shape (dim,)."""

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

    def _record(self, params: FloatArray, costs: FloatArray) -> None:
        """Keep the best candidate and count the update."""
        j = int(np.argmin(costs))
        if costs[j] < self._best_cost:
            self._best_cost = float(costs[j])
            self._best_params = params[j].copy()
        self._count(params.shape[0])

    def _books(self) -> dict[str, Any]:
        best = None if self._best_params is None else self._best_params.copy()
        return {"best_params": best, "best_cost": self._best_cost}

    def _load_books(self, state: dict[str, Any]) -> None:
        best = state["best_params"]
        self._best_params = None if best is None else np.array(best, dtype=np.float64)
        self._best_cost = float(state["best_cost"])
