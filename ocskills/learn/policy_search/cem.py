r"""The cross-entropy method (thesis Sec. 9.3.2; Mannor et al. 2003, de Boer et al. 2005).

Offspring ``w_j ~ N(mu_k, Sigma_k)``; the ``n_elite`` lowest-cost ones refit the Gaussian by
maximum likelihood, optionally smoothed with the previous estimate:

.. math::

    \mu_{k+1} = (1 - \lambda) \mu_k + \lambda \frac{1}{n_e} \sum_{j \in E} w_j, \qquad
    \Sigma_{k+1} = (1 - \lambda) \Sigma_k + \lambda \Big(\frac{1}{n_e} \sum_{j \in E}
        (w_j - \bar w_E)(w_j - \bar w_E)^T + \epsilon I\Big),

with ``lambda = smoothing`` (1: no smoothing) and a small ridge ``epsilon`` that keeps the
covariance positive definite. Everything is in unit-cube coordinates.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.episode_based import EpisodeBasedSearch
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.unit_gaussian import UnitMean, check_rate, initial_unit_mean

__all__ = ["CEM", "cem_refit"]


def cem_refit(samples: ArrayLike, costs: ArrayLike, n_elite: int) -> tuple[FloatArray, FloatArray]:
    """Maximum-likelihood Gaussian of the ``n_elite`` lowest-cost samples.

    Parameters
    ----------
    samples : array_like, shape (n, dim)
    costs : array_like, shape (n,)
    n_elite : int
        ``1 <= n_elite <= n``; ties are broken by sample order.

    Returns
    -------
    mean : ndarray, shape (dim,)
    cov : ndarray, shape (dim, dim)
        The biased (``1 / n_elite``) sample covariance of the elites.
    """
    x = np.asarray(samples, dtype=np.float64)
    order = np.argsort(np.asarray(costs, dtype=np.float64), kind="stable")[:n_elite]
    elite = x[order]
    mean = elite.mean(axis=0)
    d = elite - mean
    return mean, d.T @ d / n_elite


class CEM(UnitMean, EpisodeBasedSearch):
    """Cross-entropy search with a full covariance.

    Parameters
    ----------
    space : BoxSpace
        Parameter box.
    mean : array_like, shape (dim,), optional
        Initial mean; the box center if omitted.
    exploration_rate : float or array_like, shape (dim,)
        Initial standard deviations (``Sigma_0 = diag(rate^2)``), unit-cube coordinates.
    popsize : int
        Offspring per iteration.
    elite_fraction : float
        Fraction of the offspring that refit the Gaussian, in ``(0, 1]`` (at least one elite).
    smoothing : float
        ``lambda`` in ``(0, 1]``: weight of the refit against the previous estimate.
    ridge : float
        ``epsilon >= 0`` added to the refit covariance's diagonal.
    seed : int, Generator, SeedSequence or None
        Source of the offspring.
    """

    def __init__(
        self,
        space: BoxSpace,
        mean: ArrayLike | None = None,
        *,
        exploration_rate: float | ArrayLike = 0.1,
        popsize: int = 20,
        elite_fraction: float = 0.2,
        smoothing: float = 1.0,
        ridge: float = 1e-8,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, seed=seed)
        self._u = initial_unit_mean(space, mean)
        self._cov = np.diag(check_rate("exploration_rate", exploration_rate, space.dim) ** 2)
        if int(popsize) != popsize or popsize < 2:
            raise ConfigError(f"popsize must be an integer >= 2, got {popsize!r}")
        if not (0.0 < elite_fraction <= 1.0):
            raise ConfigError(f"elite_fraction must lie in (0, 1], got {elite_fraction!r}")
        if not (0.0 < smoothing <= 1.0):
            raise ConfigError(f"smoothing must lie in (0, 1], got {smoothing!r}")
        if not (np.isfinite(ridge) and ridge >= 0.0):
            raise ConfigError(f"ridge must be finite and >= 0, got {ridge!r}")
        self._popsize = int(popsize)
        self.n_elite = max(1, int(round(elite_fraction * self._popsize)))
        self.smoothing = float(smoothing)
        self.ridge = float(ridge)

    @property
    def popsize(self) -> int:
        """Offspring per iteration."""
        return self._popsize

    @property
    def covariance(self) -> FloatArray:
        """Current covariance in unit-cube coordinates, shape (dim, dim)."""
        return self._cov.copy()

    def _ask(self) -> FloatArray:
        u = self._rng.multivariate_normal(self._u, self._cov, size=self._popsize,
                                          method="cholesky")
        return self.space.from_unit(np.clip(u, 0.0, 1.0))

    def _tell(self, params: FloatArray, costs: FloatArray) -> None:
        n_elite = min(self.n_elite, params.shape[0])
        mean, cov = cem_refit(self.space.to_unit(params), costs, n_elite)
        lam = self.smoothing
        self._u = np.clip((1.0 - lam) * self._u + lam * mean, 0.0, 1.0)
        self._cov = (1.0 - lam) * self._cov + lam * (cov + self.ridge * np.eye(self.dim))

    def _get_state(self) -> dict[str, Any]:
        return {**super()._get_state(), "cov": self._cov.copy()}

    def _set_state(self, state: dict[str, Any]) -> None:
        super()._set_state(state)
        self._cov = np.array(state["cov"], dtype=np.float64)
