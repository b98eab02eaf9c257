r"""The advantage-weighted Gaussian policy of LAWER, eq. (4.17).

``pi(a | s) = N(a | mu(s), diag(sigma^2(s)))`` with the mean by LWR on the data states, weighted
by the advantage weights ``u_i`` (``U = diag(w_i(s) u_i)``), and the variance

.. math:: \sigma^2(s) = \frac{\sigma_{init}^2 \alpha_0 + \sum_i w_i(s) u_i (a_i - \mu(s_i))^2}
                             {\alpha_0 + \sum_i w_i(s) u_i},

per action dimension: ``sigma_init^2`` with weight ``alpha_0`` is the initial exploration, which
the data replace where they weigh more. Before any data the policy is ``N(0, sigma_init^2)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocskills.core.types import FloatArray
from ocskills.learn.regression.lwr import (
    DEFAULT_RIDGE,
    LwrIndex,
    build_index,
    lwr_predict,
    lwr_predict_on,
)
from ocskills.learn.value.advantages import Neighbours, kernel_mean


@dataclass(frozen=True)
class AwrPolicyModel:
    """Mean and standard deviation of eq. (4.17) (``None`` indexes: no data yet).

    Attributes
    ----------
    sigma_init : ndarray, shape (n_a,)
        Initial exploration standard deviation.
    alpha0 : float
        Weight of ``sigma_init^2`` against the data.
    mean_index : LwrIndex or None
        Weighted LWR of the actions on the states.
    residuals : ndarray, shape (N, n_a) or None
        ``(a_i - mu(s_i))^2``.
    weights : ndarray, shape (N,) or None
        ``u_i``.
    neighbours : int or None
        ``k`` of the local fits and sums.
    ridge : float
        LWR ridge.
    """

    sigma_init: FloatArray
    alpha0: float
    mean_index: LwrIndex | None = None
    residuals: FloatArray | None = None
    weights: FloatArray | None = None
    neighbours: int | None = None
    ridge: float = DEFAULT_RIDGE

    def mean(self, states: FloatArray) -> FloatArray:
        """``mu(s)`` for observations (Q, n_s); (Q, n_a)."""
        if self.mean_index is None:
            return np.zeros((states.shape[0], self.sigma_init.shape[0]))
        return lwr_predict(self.mean_index, states, k=self.neighbours, ridge=self.ridge).value

    def std(self, states: FloatArray) -> FloatArray:
        """``sigma(s)`` for observations (Q, n_s); (Q, n_a)."""
        if self.mean_index is None or self.residuals is None:
            return np.broadcast_to(self.sigma_init, (states.shape[0], self.sigma_init.shape[0]))
        var = kernel_mean(
            self.mean_index, states, self.residuals, self.weights,
            prior_value=self.sigma_init**2, prior_weight=self.alpha0, neighbours=self.neighbours,
        )
        return np.sqrt(var)


def fit_awr_policy(
    states: FloatArray,
    actions: FloatArray,
    weights: FloatArray,
    bandwidth: FloatArray,
    sigma_init: FloatArray,
    alpha0: float = 3.0,
    neighbours: int | None = None,
    ridge: float = DEFAULT_RIDGE,
    near: Neighbours | None = None,
) -> AwrPolicyModel:
    """Fit eq. (4.17) to states (N, n_s), actions (N, n_a) and weights ``u`` (N,).

    ``near`` are the neighbour sets of the data states under ``bandwidth`` and ``neighbours``
    (:func:`~ocskills.learn.regression.lwr.neighbour_weights`) if the caller has them already
    (fitted Q-iteration finds them once per run); otherwise they are searched here.
    """
    index = build_index(states, actions, bandwidth, weights)
    if near is None:
        mu = lwr_predict(index, states, k=neighbours, ridge=ridge).value
    else:
        mu = lwr_predict_on(index, states, near[0], near[1], ridge).value
    return AwrPolicyModel(
        np.asarray(sigma_init, dtype=np.float64), float(alpha0), index, (actions - mu) ** 2,
        weights, neighbours, ridge,
    )
