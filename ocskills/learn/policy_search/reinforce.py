r"""Episodic REINFORCE with the optimal baseline (thesis Sec. 9.2.1; Williams 1992).

The likelihood-ratio gradient of eq. (9.1), with the cost ``C(tau)`` to minimize,

.. math::

    \nabla_{RF} J = \mathbb E\Big[\Big(\sum_{t=0}^{T-1} \psi_t\Big) (C(\tau) - b)\Big],
    \qquad b_i = \frac{\mathbb E[(\sum_t \psi_{t,i})^2 C(\tau)]}{\mathbb E[(\sum_t \psi_{t,i})^2]},

with the variance-minimizing baseline ``b_i`` per parameter (Greensmith et al. 2004; Peters and
Schaal 2008), expectations replaced by the ``K`` roll-outs, and the step ``w <- w - alpha grad``.
The score ``psi_t = eps_t / sigma^2`` is that of the Gaussian policy over per-step parameters
(:mod:`~ocskills.learn.policy_search.gaussian_step`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.gaussian_step import GaussianStepSearch, check_step_data
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.unit_gaussian import check_positive

__all__ = ["REINFORCE", "optimal_baseline", "reinforce_gradient"]


def optimal_baseline(psi: FloatArray, returns: FloatArray) -> FloatArray:
    """``b_i = sum_k psi_ki^2 R_k / sum_k psi_ki^2`` over the first axis (0 where psi is 0).

    ``psi`` has shape (K, ...) and ``returns`` shape (K,) or ``psi.shape[:-1]``.
    """
    r = returns if returns.ndim == psi.ndim else returns[..., None]
    den = np.sum(psi**2, axis=0)
    num = np.sum(psi**2 * r, axis=0)
    return np.divide(num, den, out=np.zeros_like(den), where=den > 0)


def reinforce_gradient(e: ArrayLike, q: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """REINFORCE estimate of ``dJ/dw`` with the optimal per-parameter baseline.

    Parameters
    ----------
    e : array_like, shape (K, T, dim)
        Per-step exploration noise ``eps_{k,t}``.
    q : array_like, shape (K, T)
        Per-step costs (the final cost included in the last step).
    sigma : array_like, shape (dim,)
        Standard deviations of the noise.

    Returns
    -------
    ndarray, shape (dim,)
    """
    eps, step_q, s = check_step_data(e, q, sigma)
    cost = step_q.sum(axis=1)
    psi = eps.sum(axis=1) / s**2  # (K, dim)
    b = optimal_baseline(psi, cost)
    return np.asarray(np.mean(psi * (cost[:, None] - b), axis=0), dtype=np.float64)


class REINFORCE(GaussianStepSearch):
    """Episodic REINFORCE with the optimal baseline and a fixed learning rate.

    Parameters
    ----------
    space, n_steps, mean, exploration_rate, popsize, noise, seed
        As :class:`~ocskills.learn.policy_search.gaussian_step.GaussianStepSearch`.
    learning_rate : float
        ``alpha`` of ``u <- u - alpha grad`` in unit-cube coordinates.
    """

    def __init__(
        self,
        space: BoxSpace,
        n_steps: int,
        mean: ArrayLike | None = None,
        *,
        learning_rate: float = 0.01,
        exploration_rate: float | ArrayLike = 0.05,
        popsize: int = 10,
        noise: str = "step",
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, n_steps, mean, exploration_rate=exploration_rate,
                         popsize=popsize, noise=noise, seed=seed)
        self.learning_rate = check_positive("learning_rate", learning_rate)

    def _delta(self, e: FloatArray, q: FloatArray, basis: FloatArray | None) -> FloatArray:
        return -self.learning_rate * reinforce_gradient(e, q, self.sigma)
