r"""Cost-regularized kernel regression (CRKR, Kober et al. 2010) as a contextual search.

Kober, Oztop and Peters, "Reinforcement learning to adjust robot movements to new
situations", RSS 2010 (doi:10.15607/RSS.2010.VI.005); thesis ch. 10.1 (the kernelized RWR, an
M-projection). From the samples ``<s_i, w_i, C_i>`` (parameters in unit-cube coordinates,
offset by the box center ``1/2``), the policy at a context ``s`` is

.. math:: \bar w(s) = \tfrac12 + k(s)^T (K + \lambda C)^{-1} (W - \tfrac12), \qquad
          \sigma^2(s) = k(s, s) + \lambda - k(s)^T (K + \lambda C)^{-1} k(s),

with the Gaussian kernel ``k(s, s') = exp(-|s - s'|^2 / (2 h^2))`` (bandwidth ``h`` in scaled
context units), ``K_ij = k(s_i, s_j)``, ``k(s)_i = k(s, s_i)`` and the cost regularizer
``C = diag(C_i / c_scale)``: low-cost samples are interpolated, high-cost ones are smoothed
away. Exploration draws ``w ~ N(w_bar(s), sigma^2(s) I)`` in unit coordinates, clipped.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np
import scipy.linalg
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, SolverError
from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.contextual.interface import (
    ContextualPolicySearch,
    check_search_options,
    unit_contexts,
)
from ocskills.learn.policy_search.contextual.policy import context_features
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["CRKR", "CRKRPolicy", "gaussian_kernel"]


def gaussian_kernel(a: FloatArray, b: FloatArray, bandwidth: float) -> FloatArray:
    """``exp(-|a_i - b_j|^2 / (2 h^2))``, shape (len(a), len(b))."""
    d2 = np.sum(a * a, axis=1)[:, None] + np.sum(b * b, axis=1)[None, :] - 2.0 * a @ b.T
    return np.exp(-np.maximum(d2, 0.0) / (2.0 * bandwidth**2))


@dataclass(frozen=True, eq=False)
class CRKRPolicy:
    """The CRKR policy ``N(w_bar(s), sigma^2(s) I)`` over its samples (parameter units).

    Attributes
    ----------
    contexts : ndarray, shape (N, context_dim)
        Scaled contexts of the samples.
    targets : ndarray, shape (N, dim)
        ``w_i - 1/2`` in unit coordinates.
    costs : ndarray, shape (N,)
        ``C_i / c_scale``.
    space : BoxSpace
        The parameter box.
    context_space : BoxSpace or None
        Context scaling (``None``: contexts as given).
    bandwidth, ridge : float
        ``h`` and ``lambda``.
    """

    contexts: FloatArray
    targets: FloatArray
    costs: FloatArray
    space: BoxSpace
    context_space: BoxSpace | None
    bandwidth: float
    ridge: float
    _factor: tuple[FloatArray, bool] | None = field(init=False, repr=False)

    def __post_init__(self) -> None:
        if self.contexts.shape[0] == 0:
            object.__setattr__(self, "_factor", None)
            return
        gram = gaussian_kernel(self.contexts, self.contexts, self.bandwidth)
        try:
            factor = scipy.linalg.cho_factor(gram + self.ridge * np.diag(self.costs)
                                             + 1e-10 * np.eye(gram.shape[0]))
        except np.linalg.LinAlgError as exc:
            raise SolverError("CRKR: K + lambda C is not positive definite") from exc
        object.__setattr__(self, "_factor", factor)

    @property
    def context_dim(self) -> int:
        """Number of context variables."""
        return int(self.contexts.shape[1])

    def mean_and_variance(self, contexts: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``w_bar(s)`` (n, dim) and ``sigma^2(s)`` (n,) in unit coordinates."""
        s = unit_contexts(context_features(contexts, self.context_dim)[:, 1:], self.context_space)
        if self._factor is None:
            return np.full((s.shape[0], self.space.dim), 0.5), np.full(s.shape[0],
                                                                       1.0 + self.ridge)
        k = gaussian_kernel(s, self.contexts, self.bandwidth)          # (n, N)
        sol = scipy.linalg.cho_solve(self._factor, np.hstack([self.targets, k.T]))
        mean = 0.5 + k @ sol[:, :self.space.dim]
        var = 1.0 + self.ridge - np.sum(k * sol[:, self.space.dim:].T, axis=1)
        return mean, np.maximum(var, 0.0)

    def mean(self, contexts: ArrayLike) -> FloatArray:
        """``w_bar(s)`` in parameter units, shape (n, dim)."""
        return self.space.lower + self.space.width * self.mean_and_variance(contexts)[0]

    def sample(self, contexts: ArrayLike, rng: np.random.Generator) -> FloatArray:
        """``w ~ N(w_bar(s), sigma^2(s) I)`` per context, parameter units, shape (n, dim)."""
        mean, var = self.mean_and_variance(contexts)
        unit = mean + np.sqrt(var)[:, None] * rng.standard_normal(mean.shape)
        return self.space.lower + self.space.width * unit


class CRKR(ContextualPolicySearch):
    """Cost-regularized kernel regression as a contextual ask/tell search.

    Parameters
    ----------
    space : BoxSpace
        Parameter box.
    context_dim : int
        Number of context variables.
    context_space : BoxSpace, optional
        Context box, used to scale the contexts to [0, 1].
    bandwidth : float
        Kernel bandwidth ``h`` in scaled context units.
    ridge : float
        ``lambda``: the weight of the cost regularizer and the exploration floor.
    cost_scale : float
        ``C_i`` are divided by it. The costs must keep ``K + lambda C`` positive definite:
        non-negative costs always do (``K`` is positive semi-definite); negative ones can
        make the matrix indefinite, and the update then raises ``SolverError`` (shift such
        costs by a constant first).
    popsize : int
        Contexts (episodes) per iteration.
    n_history : int, optional
        Regress on the last ``n_history`` samples (``None``: all).
    seed : int, Generator, SeedSequence or None
        Source of the exploration noise.
    """

    def __init__(
        self,
        space: BoxSpace,
        context_dim: int,
        *,
        context_space: BoxSpace | None = None,
        bandwidth: float = 0.1,
        ridge: float = 0.01,
        cost_scale: float = 1.0,
        popsize: int = 10,
        n_history: int | None = None,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, context_dim, seed=seed, history_size=n_history)
        for key, value in (("bandwidth", bandwidth), ("ridge", ridge),
                           ("cost_scale", cost_scale)):
            if not (np.isfinite(value) and value > 0):
                raise ConfigError(f"{key} must be a finite value > 0, got {value!r}")
        check_search_options(context_dim, popsize, n_history, context_space)
        self.context_space = context_space
        self.bandwidth = float(bandwidth)
        self.ridge = float(ridge)
        self.cost_scale = float(cost_scale)
        self._popsize = int(popsize)
        self._current = self._fit()

    @property
    def popsize(self) -> int:
        """Contexts (episodes) per iteration."""
        return self._popsize

    def _fit(self) -> CRKRPolicy:
        h = self._history
        s = unit_contexts(h.contexts, self.context_space)
        targets = self.space.to_unit(h.params) - 0.5
        return CRKRPolicy(s.reshape(-1, self.context_dim), targets.reshape(-1, self.dim),
                          h.costs / self.cost_scale, self.space, self.context_space,
                          self.bandwidth, self.ridge)

    def _policy(self) -> CRKRPolicy:
        return self._current

    def _ask(self, contexts: FloatArray) -> FloatArray:
        return self.space.clip(self._current.sample(contexts, self._rng))

    def _tell(self, contexts: FloatArray, params: FloatArray, costs: FloatArray) -> None:
        self._current = self._fit()

    def _get_state(self) -> dict[str, Any]:
        return {}

    def _set_state(self, state: dict[str, Any]) -> None:
        """The policy is refitted from the restored history."""
        self._current = self._fit()
