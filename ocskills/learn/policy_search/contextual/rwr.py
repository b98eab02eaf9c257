r"""Reward-weighted regression (RWR) for a linear-Gaussian contextual policy (ch. 9.4, 10.3.1).

Peters and Schaal (2007, ICML, doi:10.1145/1273496.1273590); as a contextual method for
movement primitives Kober et al. (2010). The policy is

.. math:: \pi(w \mid s) = \mathcal N\big(w \mid A \phi(s), \Sigma\big), \qquad
          \phi(s) = [1; s],

and one iteration is a Monte-Carlo EM step, the M-projection of the reward-weighted sample
distribution (ch. 10.3.1):

1. weights from the costs, min-max normalized so that the greediness does not depend on the
   cost scale (the transformation PI2 uses, ``beta`` = its ``h``),

   .. math:: d_i = \frac{\exp(-\beta \tilde C_i)}{\sum_j \exp(-\beta \tilde C_j)}, \qquad
             \tilde C_i = \frac{C_i - \min_j C_j}{\max_j C_j - \min_j C_j};

2. weighted least squares for the gain (``Phi`` rows ``phi(s_i)^T``, ``W`` rows ``w_i^T``,
   ``D = diag(d)``, ridge ``lambda``),

   .. math:: A^T = (\Phi^T D \Phi + \lambda I)^{-1} \Phi^T D W;

3. the weighted maximum-likelihood covariance of the residuals, plus an optional floor,

   .. math:: \Sigma = \sum_i d_i (w_i - A\phi_i)(w_i - A\phi_i)^T
             + \operatorname{diag}\big((\sigma_{\min}\, \mathrm{width})^2\big).

Samples ``w_i ~ pi(w | s_i)`` are clipped into the box (the regression uses what was run).
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.contextual.interface import ContextualPolicySearch
from ocskills.learn.policy_search.contextual.policy import (
    LinearGaussianPolicy,
    context_features,
)
from ocskills.learn.policy_search.pi2 import pi2_probabilities
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["RWR", "rwr_weights", "weighted_linear_regression"]


def rwr_weights(costs: ArrayLike, beta: float) -> FloatArray:
    """Step 1: ``d_i`` of the min-max normalized costs, shape (n,), summing to 1."""
    c = check_array("costs", costs, ndim=1)
    return pi2_probabilities(c[:, None], beta)[:, 0]


def weighted_linear_regression(
    features: ArrayLike, targets: ArrayLike, weights: ArrayLike, ridge: float = 0.0
) -> tuple[FloatArray, FloatArray]:
    """Steps 2-3: weighted least squares ``A`` and the weighted residual covariance.

    Parameters
    ----------
    features : array_like, shape (n, p)
        ``phi(s_i)`` per row.
    targets : array_like, shape (n, dim)
        ``w_i`` per row.
    weights : array_like, shape (n,)
        Non-negative ``d_i``; normalized to sum 1 here.
    ridge : float
        ``lambda >= 0`` added to the diagonal of ``Phi^T D Phi`` (with normalized weights).

    Returns
    -------
    gain : ndarray, shape (dim, p)
        ``A``.
    covariance : ndarray, shape (dim, dim)
        ``sum_i d_i r_i r_i^T`` of the residuals ``r_i = w_i - A phi_i``.

    Raises
    ------
    ConfigError
        Negative ``ridge`` or weights, or all weights zero.
    """
    phi = check_array("features", features, ndim=2)
    n, p = phi.shape
    w = check_array("targets", targets, (n, None))
    d = check_array("weights", weights, (n,))
    if ridge < 0 or not np.isfinite(ridge):
        raise ConfigError(f"ridge must be a finite value >= 0, got {ridge!r}")
    if np.any(d < 0) or d.sum() <= 0:
        raise ConfigError("weights must be non-negative and not all zero")
    d = d / d.sum()
    gram = phi.T @ (d[:, None] * phi) + ridge * np.eye(p)
    rhs = phi.T @ (d[:, None] * w)
    gain_t = np.linalg.lstsq(gram, rhs, rcond=None)[0]  # (p, dim); lstsq if rank-deficient
    res = w - phi @ gain_t
    cov = res.T @ (d[:, None] * res)
    return np.ascontiguousarray(gain_t.T), 0.5 * (cov + cov.T)


class RWR(ContextualPolicySearch):
    """Reward-weighted regression of a linear-Gaussian policy ``w ~ N(A [1; s], Sigma)``.

    Parameters
    ----------
    space : BoxSpace
        Parameter box (e.g. the cannon's angle and speed).
    context_dim : int
        Number of context variables.
    mean : array_like, shape (dim,), optional
        Initial policy mean, the same for every context; the box center if omitted.
    exploration_rate : float or array_like, shape (dim,)
        Initial standard deviation per parameter, in unit-cube coordinates (fraction of each
        range), ``Sigma_0 = diag((rate * width)^2)``.
    popsize : int
        Contexts (episodes) per iteration, at least ``context_dim + 2``.
    beta : float
        Greediness of the weights (step 1); larger favours the best samples.
    min_exploration : float
        Standard-deviation floor ``sigma_min`` in unit-cube coordinates (0: none).
    ridge : float
        ``lambda`` of step 2 (with weights summing to 1).
    n_history : int, optional
        Regress on the last ``n_history >= 2`` told samples; ``None``: on the last
        iteration's (``popsize`` of them).
    seed : int, Generator, SeedSequence or None
        Source of the exploration noise.
    """

    def __init__(
        self,
        space: BoxSpace,
        context_dim: int,
        mean: ArrayLike | None = None,
        *,
        exploration_rate: float | Any = 0.1,
        popsize: int = 20,
        beta: float = 10.0,
        min_exploration: float = 0.0,
        ridge: float = 1e-9,
        n_history: int | None = None,
        seed: SeedLike = None,
    ) -> None:
        if n_history is not None and (isinstance(n_history, bool) or n_history < 2):
            raise ConfigError(
                f"n_history must be an integer >= 2 (the regression of step 2 needs 2 samples) "
                f"or None, got {n_history!r}"
            )
        super().__init__(space, context_dim, seed=seed,
                         history_size=0 if n_history is None else n_history)
        rate = np.broadcast_to(np.asarray(exploration_rate, dtype=np.float64), (space.dim,))
        if not (np.all(np.isfinite(rate)) and np.all(rate > 0)):
            raise ConfigError(f"exploration_rate must be > 0, got {exploration_rate!r}")
        if isinstance(popsize, bool) or int(popsize) != popsize or popsize < context_dim + 2:
            raise ConfigError(
                f"popsize must be an integer >= context_dim + 2 = {context_dim + 2}, "
                f"got {popsize!r}"
            )
        if not (np.isfinite(beta) and beta > 0):
            raise ConfigError(f"beta must be > 0, got {beta!r}")
        if not (np.isfinite(min_exploration) and min_exploration >= 0):
            raise ConfigError(f"min_exploration must be >= 0, got {min_exploration!r}")
        if not (np.isfinite(ridge) and ridge >= 0):
            raise ConfigError(f"ridge must be >= 0, got {ridge!r}")
        m0 = space.center if mean is None else space.check(mean, "mean")
        gain = np.zeros((space.dim, 1 + self.context_dim))
        gain[:, 0] = m0
        self._gain = gain
        self._cov = np.diag((rate * space.width) ** 2)
        self._popsize = int(popsize)
        self.beta = float(beta)
        self.min_exploration = float(min_exploration)
        self.ridge = float(ridge)

    @property
    def popsize(self) -> int:
        """Contexts (episodes) per iteration."""
        return self._popsize

    def _policy(self) -> LinearGaussianPolicy:
        return LinearGaussianPolicy(self._gain.copy(), self._cov.copy())

    def _ask(self, contexts: FloatArray) -> FloatArray:
        return self.space.clip(self._policy().sample(contexts, self._rng))

    def _tell(self, contexts: FloatArray, params: FloatArray, costs: FloatArray) -> None:
        h = self._history
        if h.costs.size < 2:
            raise ShapeError("RWR samples (at least 2 per update)", (None,), h.costs.shape)
        phi = context_features(h.contexts, self.context_dim)
        gain, cov = weighted_linear_regression(phi, h.params, rwr_weights(h.costs, self.beta),
                                               self.ridge)
        floor = (self.min_exploration * self.space.width) ** 2
        self._gain = gain
        self._cov = cov + np.diag(floor)

    def _get_state(self) -> dict[str, Any]:
        return {"gain": self._gain.copy(), "cov": self._cov.copy()}

    def _set_state(self, state: dict[str, Any]) -> None:
        self._gain = np.array(state["gain"], dtype=np.float64)
        self._cov = np.array(state["cov"], dtype=np.float64)
