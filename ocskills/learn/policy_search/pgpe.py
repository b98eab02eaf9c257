r"""Policy gradients with parameter-based exploration, PGPE (thesis Sec. 9.3.1.2).

The search distribution is ``p(w | theta) = N(w | mu, diag(sigma^2))`` with ``theta = {mu,
sigma}``; its likelihood gradient ``sum_j grad_theta log p(w_j | theta) R(tau_j)`` (Sec.
9.3.1.2) is estimated with the symmetric sampling of Sehnke et al. (2010, Algorithm 2;
doi:10.1016/j.neunet.2009.12.004): ``w^(+-)_j = mu +- eps_j``, ``eps_j ~ N(0, diag(sigma^2))``,
and with costs ``c^+-_j`` to minimize

.. math::

    \mu \leftarrow \mu - \frac{\alpha_\mu}{n} \sum_j \varepsilon_j \frac{c^+_j - c^-_j}{2 s},
    \qquad
    \sigma \leftarrow \sigma - \frac{\alpha_\sigma}{n} \sum_j
        \frac{\varepsilon_j^2 - \sigma^2}{\sigma} \, \frac{(c^+_j + c^-_j)/2 - b}{s},

with the baseline ``b`` a moving average of the batch mean cost and ``s`` the cost range of the
batch (``max c - min c``), which normalizes the step as Sehnke et al.'s reward normalization;
the sums over the ``n`` pairs are averaged so that the step does not grow with ``n``.
Mean and standard deviations are in unit-cube coordinates.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.episode_based import EpisodeBasedSearch
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.unit_gaussian import (
    UnitMean,
    check_positive,
    check_rate,
    initial_unit_mean,
)

__all__ = ["PGPE", "pgpe_gradients"]


def pgpe_gradients(
    eps: ArrayLike, costs_plus: ArrayLike, costs_minus: ArrayLike, sigma: ArrayLike, baseline: float
) -> tuple[FloatArray, FloatArray]:
    r"""Symmetric-sampling PGPE estimates of ``dJ/dmu`` and ``dJ/dsigma`` (per pair, averaged).

    Parameters
    ----------
    eps : array_like, shape (n_pairs, dim)
        Perturbations ``eps_j`` (``w^+- = mu +- eps_j``).
    costs_plus, costs_minus : array_like, shape (n_pairs,)
        Costs of ``mu + eps_j`` and ``mu - eps_j``.
    sigma : array_like, shape (dim,)
        Standard deviations the perturbations were drawn with.
    baseline : float
        ``b`` subtracted from the pair means (the derivative with respect to ``sigma`` only).

    Returns
    -------
    grad_mu, grad_sigma : ndarray, shape (dim,)
        ``mean_j eps_j (c+ - c-) / (2 sigma^2)`` and
        ``mean_j (eps_j^2 - sigma^2) / sigma^3 ((c+ + c-)/2 - b)``: unbiased estimates of the
        gradients of ``E[J]`` for a quadratic ``J``.
    """
    e = np.asarray(eps, dtype=np.float64)
    cp = np.asarray(costs_plus, dtype=np.float64)
    cm = np.asarray(costs_minus, dtype=np.float64)
    s = np.asarray(sigma, dtype=np.float64)
    grad_mu = np.mean(e * ((cp - cm) / 2.0)[:, None], axis=0) / s**2
    grad_sigma = np.mean((e**2 - s**2) * ((cp + cm) / 2.0 - baseline)[:, None], axis=0) / s**3
    return grad_mu, grad_sigma


class PGPE(UnitMean, EpisodeBasedSearch):
    """PGPE with symmetric sampling and a moving-average baseline (Sehnke et al. 2010).

    Parameters
    ----------
    space : BoxSpace
        Parameter box.
    mean : array_like, shape (dim,), optional
        Initial ``mu``; the box center if omitted.
    exploration_rate : float or array_like, shape (dim,)
        Initial ``sigma`` in unit-cube coordinates.
    n_pairs : int
        Symmetric pairs per iteration (``popsize = 2 n_pairs``).
    learning_rate_mean, learning_rate_std : float
        ``alpha_mu`` and ``alpha_sigma`` (Sehnke et al. use 0.2 and 0.1).
    baseline_rate : float
        Weight of the newest batch mean cost in the moving-average baseline, in ``(0, 1]``.
    min_exploration : float
        Lower limit of ``sigma`` (unit-cube coordinates), > 0.
    seed : int, Generator, SeedSequence or None
        Source of the perturbations.

    Notes
    -----
    ``ask()`` returns the pairs interleaved, ``[mu + eps_1, mu - eps_1, mu + eps_2, ...]``,
    clipped into the box; ``tell`` takes ``2 n`` such rows and uses ``eps_j = (u^+ - u^-) / 2``
    of what was evaluated.
    """

    def __init__(
        self,
        space: BoxSpace,
        mean: ArrayLike | None = None,
        *,
        exploration_rate: float | ArrayLike = 0.1,
        n_pairs: int = 5,
        learning_rate_mean: float = 0.2,
        learning_rate_std: float = 0.1,
        baseline_rate: float = 0.1,
        min_exploration: float = 1e-6,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, seed=seed)
        self._u = initial_unit_mean(space, mean)
        self._sigma = check_rate("exploration_rate", exploration_rate, space.dim)
        if int(n_pairs) != n_pairs or n_pairs < 1:
            raise ConfigError(f"n_pairs must be a positive integer, got {n_pairs!r}")
        if not (0.0 < baseline_rate <= 1.0):
            raise ConfigError(f"baseline_rate must lie in (0, 1], got {baseline_rate!r}")
        self.n_pairs = int(n_pairs)
        self.learning_rate_mean = check_positive("learning_rate_mean", learning_rate_mean)
        self.learning_rate_std = check_positive("learning_rate_std", learning_rate_std)
        self.baseline_rate = float(baseline_rate)
        self.min_exploration = check_positive("min_exploration", min_exploration)
        self._baseline: float | None = None

    @property
    def popsize(self) -> int:
        """``2 n_pairs`` candidates per iteration."""
        return 2 * self.n_pairs

    @property
    def exploration(self) -> FloatArray:
        """Current ``sigma`` in unit-cube coordinates, shape (dim,)."""
        return self._sigma.copy()

    def _ask(self) -> FloatArray:
        eps = self._rng.standard_normal((self.n_pairs, self.dim)) * self._sigma
        u = np.stack([self._u + eps, self._u - eps], axis=1).reshape(-1, self.dim)
        return self.space.from_unit(np.clip(u, 0.0, 1.0))

    def _tell(self, params: FloatArray, costs: FloatArray) -> None:
        n = params.shape[0]
        if n < 2 or n % 2:
            raise ShapeError("params (symmetric pairs mu + eps, mu - eps)", (self.popsize,), (n,))
        u = self.space.to_unit(params)
        up, um = u[0::2], u[1::2]
        cp, cm = costs[0::2], costs[1::2]
        mean_cost = float(np.mean(costs))
        if self._baseline is None:
            self._baseline = mean_cost
        scale = float(np.max(costs) - np.min(costs))
        if scale > 0.0:
            g_mu, g_sigma = pgpe_gradients((up - um) / 2.0, cp, cm, self._sigma, self._baseline)
            # the updates of the module docstring are sigma^2 times these gradients
            s2 = self._sigma**2
            self._u = np.clip(
                (up + um).mean(axis=0) / 2.0
                - self.learning_rate_mean * s2 * g_mu / scale, 0.0, 1.0)
            self._sigma = np.maximum(
                self._sigma - self.learning_rate_std * s2 * g_sigma / scale,
                self.min_exploration)
        self._baseline += self.baseline_rate * (mean_cost - self._baseline)

    def _get_state(self) -> dict[str, Any]:
        return {**super()._get_state(), "sigma": self._sigma.copy(), "baseline": self._baseline}

    def _set_state(self, state: dict[str, Any]) -> None:
        super()._set_state(state)
        self._sigma = np.array(state["sigma"], dtype=np.float64)
        self._baseline = state["baseline"]
