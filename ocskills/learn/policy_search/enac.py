r"""The episodic natural actor-critic, eNAC (thesis Sec. 9.2.1.1; Peters and Schaal 2008).

The natural gradient ``F^{-1} grad_RF J`` with the Fisher matrix of the trajectory
distribution is obtained, together with a baseline ``J``, from the least-squares regression of
the episode costs on the summed scores (Peters and Schaal 2008, Table 2):

.. math::

    \begin{bmatrix} g_{NAC} \\ J \end{bmatrix} = (\Phi^T \Phi)^{-1} \Phi^T C, \qquad
    \Phi_k = \Big[\sum_{t} \psi_{k,t}^T, 1\Big], \qquad C_k = C(\tau_k),

which equals ``F_hat^{-1} g_hat`` with the sample covariance ``F_hat`` of the summed scores and
their sample covariance ``g_hat`` with the costs; then ``w <- w - alpha g_NAC``. For the
Gaussian per-step policy of :mod:`~ocskills.learn.policy_search.gaussian_step` the Fisher matrix
is ``F = T diag(sigma^-2)`` (``diag(sigma^-2)`` with noise held per episode).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ShapeError
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.gaussian_step import check_step_data
from ocskills.learn.policy_search.reinforce import REINFORCE

__all__ = ["ENAC", "enac_gradient", "summed_scores"]


def summed_scores(e: FloatArray, sigma: FloatArray) -> FloatArray:
    r"""``sum_t psi_{k,t}`` (K, dim), ``psi_{k,t} = e_{k,t} / sigma^2`` (the Gaussian's score).

    eNAC's regressors; their sample covariance is the Fisher matrix ``F_hat`` that the least
    squares inverts (``E[F_hat] = T diag(sigma^-2)`` for noise drawn at every step).
    """
    return np.asarray(e.sum(axis=1) / sigma**2)


def enac_gradient(e: ArrayLike, q: ArrayLike, sigma: ArrayLike) -> tuple[FloatArray, float]:
    """Natural gradient ``g_NAC`` and baseline ``J`` of eNAC, by least squares.

    Parameters
    ----------
    e : array_like, shape (K, T, dim)
        Per-step exploration noise (``K >= dim + 1`` roll-outs).
    q : array_like, shape (K, T)
        Per-step costs (the final cost included in the last step).
    sigma : array_like, shape (dim,)
        Standard deviations of the noise.

    Returns
    -------
    g_nac : ndarray, shape (dim,)
    baseline : float
    """
    eps, step_q, s = check_step_data(e, q, sigma)
    cost = step_q.sum(axis=1)
    n_k, _, dim = eps.shape
    if n_k < dim + 1:
        raise ShapeError("e (eNAC needs at least dim + 1 roll-outs)", (dim + 1, None, dim),
                         eps.shape)
    phi = np.hstack([summed_scores(eps, s), np.ones((n_k, 1))])
    sol, *_ = np.linalg.lstsq(phi, cost, rcond=None)
    return np.asarray(sol[:dim], dtype=np.float64), float(sol[dim])


class ENAC(REINFORCE):
    """eNAC with a fixed learning rate on the natural gradient.

    Parameters as :class:`~ocskills.learn.policy_search.reinforce.REINFORCE`
    (``popsize >= dim + 1``); ``learning_rate`` multiplies ``g_NAC = F^{-1} grad J``, which is
    ``sigma^2 / T`` times the vanilla gradient here, so its scale is about ``T / sigma^2``
    times that of REINFORCE's (e.g. 100 for ``T = 5``, ``sigma = 0.05``).
    """

    def _delta(self, e: FloatArray, q: FloatArray, basis: FloatArray | None) -> FloatArray:
        g_nac, _ = enac_gradient(e, q, self.sigma)
        return -self.learning_rate * g_nac
