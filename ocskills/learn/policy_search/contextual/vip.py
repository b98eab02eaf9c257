r"""Variational inference for policy search in changing situations (VIP, ch. 10, Algorithm 3).

:class:`VIP` learns from the history ``<s_i, w_i, C_i>`` of all situations seen so far. For each
new situation ``s_t`` it re-estimates a Gaussian over the joint vector ``[s; w]`` (state part
clamped at ``s_t`` by a sharp prior) as the I-projection (or the M-projection) of the
reward-weighted sample distribution (:func:`~.vip_projection.vip_estimate`), and acts with its
conditional

.. math:: \pi(w \mid s_t) = \mathcal N\big(w \mid \mu_w + \Sigma_{ws}\Sigma_{ss}^{-1}(s_t - \mu_s),
          \; \Sigma_{ww} - \Sigma_{ws}\Sigma_{ss}^{-1}\Sigma_{sw}\big)

(Sec. 10.4.4). Parameters are scaled to [0, 1] by their box; contexts by ``context_space`` if
given. :class:`VIPPolicy` is the conditional policy over a frozen history.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any, NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.contextual.interface import (
    ContextualPolicySearch,
    check_search_options,
    unit_contexts,
)
from ocskills.learn.policy_search.contextual.policy import context_features
from ocskills.learn.policy_search.contextual.vip_projection import VIPSettings, vip_estimate
from ocskills.learn.policy_search.search_space import BoxSpace

__all__ = ["VIP", "ConditionalGaussian", "VIPPolicy", "condition_gaussian"]

_CHUNK = 64  # situations estimated together


class ConditionalGaussian(NamedTuple):
    """``pi(w | s_t)`` per situation: mean (B, dim) and covariance (B, dim, dim)."""

    mean: FloatArray
    covariance: FloatArray


def condition_gaussian(
    mean: FloatArray, covariance: FloatArray, contexts: FloatArray
) -> ConditionalGaussian:
    """Condition ``N([s; w] | mu, Sigma)`` (B, D), (B, D, D) on ``s = contexts`` (B, ds)."""
    ds = contexts.shape[1]
    s_ss, s_sw = covariance[:, :ds, :ds], covariance[:, :ds, ds:]
    gain = np.linalg.solve(s_ss, s_sw)                            # Sigma_ss^-1 Sigma_sw
    mu = mean[:, ds:] + np.einsum("bij,bi->bj", gain, contexts - mean[:, :ds])
    cov = covariance[:, ds:, ds:] - np.swapaxes(s_sw, 1, 2) @ gain
    return ConditionalGaussian(mu, 0.5 * (cov + np.swapaxes(cov, 1, 2)))


@dataclass(frozen=True, eq=False)
class VIPPolicy:
    """``pi(w | s)`` of Algorithm 3 over a frozen history (parameter units).

    Attributes
    ----------
    samples : ndarray, shape (N, context_dim + dim)
        ``[s_i; w_i]`` in unit coordinates.
    costs : ndarray, shape (N,)
    space : BoxSpace
        The parameter box.
    context_space : BoxSpace or None
        The context box used for scaling (``None``: contexts as given).
    settings : VIPSettings
    min_samples : int
        With fewer samples the policy is uniform over the box (mean: its center).
    """

    samples: FloatArray
    costs: FloatArray
    space: BoxSpace
    context_space: BoxSpace | None
    settings: VIPSettings
    min_samples: int

    @property
    def context_dim(self) -> int:
        """Number of context variables."""
        return int(self.samples.shape[1] - self.space.dim)

    def _unit_contexts(self, contexts: ArrayLike) -> FloatArray:
        return unit_contexts(context_features(contexts, self.context_dim)[:, 1:],
                             self.context_space)

    def conditional(self, contexts: ArrayLike) -> ConditionalGaussian:
        """``pi(w | s_t)`` per context in unit coordinates (the estimate of Algorithm 3).

        Raises
        ------
        ShapeError
            Contexts not of shape (n, context_dim), or fewer than ``min_samples`` samples.
        """
        s = self._unit_contexts(contexts)
        if self.samples.shape[0] < self.min_samples:
            raise ShapeError(f"VIP history (at least {self.min_samples} samples)",
                             (self.min_samples, None), self.samples.shape)
        unique, inverse = np.unique(s, axis=0, return_inverse=True)
        if unique.shape[0] < s.shape[0]:  # equal situations have equal estimates: solve once
            cond = self._conditional_units(unique)
            pick = inverse.reshape(-1)
            return ConditionalGaussian(cond.mean[pick], cond.covariance[pick])
        return self._conditional_units(s)

    def _conditional_units(self, s: FloatArray) -> ConditionalGaussian:
        """``pi(w | s_t)`` for unit contexts ``s`` (B, context_dim), in chunks of situations."""
        parts = [vip_estimate(self.samples, self.costs, s[i:i + _CHUNK], self.settings)
                 for i in range(0, s.shape[0], _CHUNK)]
        return condition_gaussian(np.concatenate([p.mean for p in parts]),
                                  np.concatenate([p.covariance for p in parts]), s)

    def mean(self, contexts: ArrayLike) -> FloatArray:
        """The conditional mean per context, shape (n, dim) (box center before learning)."""
        n = self._unit_contexts(contexts).shape[0]
        if self.samples.shape[0] < self.min_samples:
            return np.tile(self.space.center, (n, 1))
        return self.space.lower + self.space.width * self.conditional(contexts).mean

    def sample(self, contexts: ArrayLike, rng: np.random.Generator) -> FloatArray:
        """``w ~ pi(w | s)`` per context, shape (n, dim) (uniform before learning; unclipped)."""
        n = self._unit_contexts(contexts).shape[0]
        if self.samples.shape[0] < self.min_samples:
            return self.space.sample_uniform(rng, n)
        cond = self.conditional(contexts)
        eig, vec = np.linalg.eigh(cond.covariance)
        factor = vec * np.sqrt(np.maximum(eig, 0.0))[:, None, :]
        unit = cond.mean + np.einsum("bij,bj->bi", factor, rng.standard_normal(cond.mean.shape))
        return self.space.lower + self.space.width * unit


class VIP(ContextualPolicySearch):
    """Variational inference for policy search (Algorithm 3) as a contextual ask/tell search.

    Parameters
    ----------
    space : BoxSpace
        Parameter box (scaled to [0, 1] inside).
    context_dim : int
        Number of context variables.
    context_space : BoxSpace, optional
        Context box, used to scale the contexts to [0, 1] (``None``: contexts as given).
    settings : VIPSettings, optional
        Algorithm 3's settings (projection, ``L``, ``n_act``, ``P_z``, variant, priors).
    popsize : int
        Situations (episodes) per iteration; each gets its own estimate from the history.
    n_history : int, optional
        Learn from the last ``n_history`` samples (the thesis: 100 to 10000); ``None``: all.
    min_samples : int, optional
        Episodes drawn uniformly from the box before the first estimate (default
        ``max(2 (context_dim + dim), ceil(n_act))``).
    seed : int, Generator, SeedSequence or None
        Source of the exploration noise.
    """

    def __init__(
        self,
        space: BoxSpace,
        context_dim: int,
        *,
        context_space: BoxSpace | None = None,
        settings: VIPSettings | None = None,
        popsize: int = 10,
        n_history: int | None = None,
        min_samples: int | None = None,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, context_dim, seed=seed, history_size=n_history)
        check_search_options(context_dim, popsize, n_history, context_space)
        self.settings = VIPSettings() if settings is None else settings
        d = context_dim + space.dim
        floor = max(2 * d, int(np.ceil(self.settings.n_act)))
        m = floor if min_samples is None else min_samples
        if isinstance(m, bool) or int(m) != m or m < int(np.ceil(self.settings.n_act)) or m < 2:
            raise ConfigError(f"min_samples must be an integer >= max(2, n_act), got {m!r}")
        if n_history is not None and n_history < m:
            raise ConfigError(f"n_history = {n_history} must be at least min_samples = {m}")
        self.context_space = context_space
        self.min_samples = int(m)
        self._popsize = int(popsize)

    @property
    def popsize(self) -> int:
        """Situations (episodes) per iteration."""
        return self._popsize

    def _policy(self) -> VIPPolicy:
        h = self._history
        s = unit_contexts(h.contexts, self.context_space)
        samples = np.hstack([s.reshape(-1, self.context_dim), self.space.to_unit(h.params)
                             .reshape(-1, self.dim)])
        return VIPPolicy(samples, h.costs.copy(), self.space, self.context_space, self.settings,
                         self.min_samples)

    def _ask(self, contexts: FloatArray) -> FloatArray:
        return self.space.clip(self._policy().sample(contexts, self._rng))

    def _tell(self, contexts: FloatArray, params: FloatArray, costs: FloatArray) -> None:
        """Nothing beyond keeping the history: every situation is estimated when it occurs."""

    def _get_state(self) -> dict[str, Any]:
        return {}

    def _set_state(self, state: dict[str, Any]) -> None:
        """No state beyond the history (kept by the base)."""
