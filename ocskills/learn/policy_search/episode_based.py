"""Episode-based exploration (thesis ch. 9.3: CMA-ES, FD, PGPE, CEM).

One parameter vector is drawn per roll-out and only its cost is needed: :meth:`ask` returns
the candidates, :meth:`tell` gives their costs.
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.base import PolicySearch, check_costs
from ocskills.learn.policy_search.step_based import StepRollout, check_rollouts

__all__ = ["EpisodeBasedSearch"]


class EpisodeBasedSearch(PolicySearch):
    """Ask/tell search that explores episode-wise.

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

    @abstractmethod
    def _ask(self) -> FloatArray:
        """Candidates of this iteration in parameter units, shape (popsize, dim)."""

    @abstractmethod
    def _tell(self, params: FloatArray, costs: FloatArray) -> None:
        """Update the search distribution from validated candidates and their costs."""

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

    def tell(self, params: ArrayLike, costs: ArrayLike) -> None:
        """Give the costs of evaluated candidates and update the search.

        Parameters
        ----------
        params : array_like, shape (n, dim)
            The evaluated candidates (normally those of the last :meth:`ask`).
        costs : array_like, shape (n,)
            Their costs, to minimize; NaN or inf raise :class:`NonFiniteCostError`.
        """
        x = self.space.check_batch(params, "params")
        c = check_costs(costs, x.shape[0])
        self._tell(x, c)
        self._record(x, c)

    def tell_rollouts(self, params: ArrayLike, rollouts: list[StepRollout]) -> None:
        """Give per-step roll-out records without exploration noise; only their costs are used.

        Raises
        ------
        ConfigError
            A record carries non-zero step noise: an episode-based method cannot attribute
            per-step exploration; use a step-based method (e.g. PI2) or noise-free roll-outs.
        """
        x = self.space.check_batch(params, "params")
        recs = check_rollouts(rollouts, x.shape[0], self.dim)
        if any(np.any(r.noise != 0.0) for r in recs):
            raise ConfigError(
                f"{type(self).__name__} explores episode-wise and cannot use per-step noise; "
                "tell it noise-free roll-outs (noise == 0) or use a step-based method such as PI2"
            )
        self.tell(x, [r.cost for r in recs])
