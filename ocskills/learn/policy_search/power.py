r"""PoWER, policy learning by weighting exploration with the returns (thesis Sec. 9.2.2).

Kober and Peters (2011), doi:10.1007/s10994-010-5223-6.

The expectation-maximization update of a policy that is linear in features with parameter
noise (eq. (9.3)) weights each step's noise by its return:

.. math::

    w \leftarrow w + \Big\langle \sum_{t} W_t Q_t \Big\rangle^{-1}
                     \Big\langle \sum_{t} W_t \varepsilon_t Q_t \Big\rangle, \qquad
    W_t = \phi_t \phi_t^T (\phi_t^T \Sigma \phi_t)^{-1},

with ``<.>`` the average over roll-outs. PoWER needs returns that behave like an improper
probability (positive); the cost-to-go ``S_t`` is transformed per step into
``Q_t = exp(-h (S_t - min_k S_t) / (max_k S_t - min_k S_t))``. With basis activations
``phi_t = g_t`` (one output, all parameters its features) only the diagonal of ``W_t`` is
kept, ``W_{t,ii} = g_{t,i}^2 / sum_j g_{t,j}^2 sigma_j^2``; without, ``W_t = I``. Noise held
per episode gives the reward-weighted average ``sum_k Q_k eps_k / sum_k Q_k``.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.gaussian_step import GaussianStepSearch, check_step_data
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.unit_gaussian import check_positive

__all__ = ["PoWER", "power_delta", "power_weights"]


def power_weights(cost_to_go: ArrayLike, h: float) -> FloatArray:
    """``Q_{k,t} = exp(-h (S_{k,t} - min_k S) / (max_k S - min_k S))``, shape (K, T).

    A step whose costs-to-go are all equal gets ``Q = 1`` for every roll-out.
    """
    s = check_array("cost_to_go", cost_to_go, (None, None))
    lo, hi = s.min(axis=0), s.max(axis=0)
    span = np.where(hi > lo, hi - lo, 1.0)
    return np.asarray(np.exp(-h * (s - lo) / span), dtype=np.float64)


def power_delta(
    e: ArrayLike, q: ArrayLike, sigma: ArrayLike, basis: ArrayLike | None = None, h: float = 10.0
) -> FloatArray:
    """The PoWER change of the mean, shape (dim,).

    Parameters
    ----------
    e : array_like, shape (K, T, dim)
        Per-step exploration noise.
    q : array_like, shape (K, T)
        Per-step costs (the final cost included in the last step).
    sigma : array_like, shape (dim,)
        Standard deviations of the noise.
    basis : array_like, shape (K, T, dim), optional
        Activations ``g_t``; ``W_t = I`` if omitted.
    h : float
        Sharpness of the reward transformation.
    """
    eps, costs, s = check_step_data(e, q, sigma)
    weights = power_weights(np.cumsum(costs[:, ::-1], axis=1)[:, ::-1], h)  # (K, T)
    if basis is None:
        w = np.ones_like(eps)
    else:
        g2 = check_array("basis", basis, eps.shape) ** 2
        den = np.sum(g2 * s**2, axis=2, keepdims=True)
        w = np.divide(g2, den, out=np.zeros_like(g2), where=den > 0)
    wq = w * weights[:, :, None]
    num = np.sum(wq * eps, axis=(0, 1))
    den_all = np.sum(wq, axis=(0, 1))
    return np.divide(num, den_all, out=np.zeros_like(num), where=den_all > 0)


class PoWER(GaussianStepSearch):
    """PoWER with the exponential reward transformation (no learning rate).

    Parameters
    ----------
    space, n_steps, mean, exploration_rate, popsize, noise, seed
        As :class:`~ocskills.learn.policy_search.gaussian_step.GaussianStepSearch`.
    h : float
        Sharpness of the reward transformation ``Q_t``.
    """

    def __init__(
        self,
        space: BoxSpace,
        n_steps: int,
        mean: ArrayLike | None = None,
        *,
        h: float = 10.0,
        exploration_rate: float | ArrayLike = 0.05,
        popsize: int = 10,
        noise: str = "step",
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, n_steps, mean, exploration_rate=exploration_rate,
                         popsize=popsize, noise=noise, seed=seed)
        self.h = check_positive("h", h)

    def _delta(self, e: FloatArray, q: FloatArray, basis: FloatArray | None) -> FloatArray:
        return power_delta(e, q, self.sigma, basis, self.h)
