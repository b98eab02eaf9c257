r"""GPOMDP, the policy-gradient-theorem form of REINFORCE (thesis Sec. 9.2.1).

Baxter and Bartlett (2001), Sutton et al. (1999).

A cost is not affected by later actions, so each step cost is weighted only by the scores of
the steps before it, with a time-dependent optimal baseline:

.. math::

    \nabla_{GP} J = \mathbb E\Big[\sum_{t=0}^{T-1} \Big(\sum_{j=0}^{t} \psi_j\Big)
        (q_t - b_t)\Big], \qquad
    b_{t,i} = \frac{\mathbb E[(\sum_{j \le t} \psi_{j,i})^2 q_t]}
                   {\mathbb E[(\sum_{j \le t} \psi_{j,i})^2]},

equivalently ``E[sum_t psi_t (S_t - b'_t)]`` with the cost-to-go ``S_t`` (the policy-gradient
theorem). Same score and step as :mod:`~ocskills.learn.policy_search.reinforce`.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.gaussian_step import check_step_data
from ocskills.learn.policy_search.reinforce import REINFORCE, optimal_baseline

__all__ = ["GPOMDP", "gpomdp_gradient"]


def gpomdp_gradient(e: ArrayLike, q: ArrayLike, sigma: ArrayLike) -> FloatArray:
    """GPOMDP estimate of ``dJ/dw`` with the optimal per-step, per-parameter baseline.

    Parameters
    ----------
    e : array_like, shape (K, T, dim)
        Per-step exploration noise.
    q : array_like, shape (K, T)
        Per-step costs (the final cost included in the last step).
    sigma : array_like, shape (dim,)
        Standard deviations of the noise.

    Returns
    -------
    ndarray, shape (dim,)
    """
    eps, costs, s = check_step_data(e, q, sigma)
    psi_cum = np.cumsum(eps, axis=1) / s**2  # sum_{j <= t} psi_j, (K, T, dim)
    b = optimal_baseline(psi_cum, costs)  # (T, dim)
    terms = np.sum(psi_cum * (costs[:, :, None] - b[None]), axis=1)  # (K, dim)
    return np.asarray(terms.mean(axis=0), dtype=np.float64)


class GPOMDP(REINFORCE):
    """GPOMDP with the optimal per-step baseline and a fixed learning rate.

    Parameters as :class:`~ocskills.learn.policy_search.reinforce.REINFORCE`.
    """

    def _delta(self, e: FloatArray, q: FloatArray, basis: FloatArray | None) -> FloatArray:
        return -self.learning_rate * gpomdp_gradient(e, q, self.sigma)
