r"""FQI with a greedy operator: the CE baselines of ch. 4.5 (CE-Tree, CE-Net, CE-LWR).

Each iteration fits ``Q_{k+1} = Regress({([s_i, a_i], Q~_{k+1}(i))})`` (eq. (4.2)) and returns
``V_{k+1}(s'_i) = max_a Q_{k+1}(s'_i, a)`` by the greedy operator (eq. (4.1)); the policy is the
greedy action (found by the same operator at the visited state) plus Gaussian exploration noise
``N(0, sigma_explore^2)`` (ch. 4.5: ``sigma_explore = 1``). Before the first fit ``Q = 0``, so the
CE policy draws uniformly random actions. :func:`ce_tree`, :func:`ce_net` and :func:`ce_lwr`
build the three baselines with the thesis' settings.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import SeedLike
from ocskills.core.types import FloatArray
from ocskills.learn.regression.base import Predictor, Regressor
from ocskills.learn.regression.extra_trees import ExtraTreesRegression
from ocskills.learn.regression.lwr_regression import LwrRegression
from ocskills.learn.regression.mlp import MlpRegression
from ocskills.learn.value.collect import Observation
from ocskills.learn.value.fqi import FittedQIteration
from ocskills.learn.value.greedy import CrossEntropyMax, GreedyOperator
from ocskills.learn.value.history import Transitions
from ocskills.learn.value.policies import GaussianPolicy


class ZeroFunction:
    """The function ``f = 0`` (the Q-function before the first fit)."""

    def predict(self, inputs: FloatArray) -> FloatArray:
        """Zeros (Q,)."""
        return np.zeros(np.shape(inputs)[0])


class GreedyFqi(FittedQIteration):
    """FQI with a pluggable regressor and greedy operator (module docstring).

    Parameters
    ----------
    n_s : int
        Observation dimension.
    lower, upper : array_like, shape (n_a,)
        Action bounds.
    regressor : Regressor
        ``Regress`` of eq. (4.2), on inputs ``[s, a]``.
    greedy : GreedyOperator
        ``max_a Q(s, a)``.
    exploration_std : float
        Standard deviation of the exploration noise of data collection.
    gamma, iterations, seed
        See :class:`~ocskills.learn.value.fqi.FittedQIteration`.
    """

    def __init__(
        self,
        n_s: int,
        lower: ArrayLike,
        upper: ArrayLike,
        regressor: Regressor,
        greedy: GreedyOperator,
        exploration_std: float = 1.0,
        gamma: float = 0.99,
        iterations: int = 50,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(n_s, lower, upper, gamma, iterations, seed)
        if greedy.n_a != self.lower.shape[0]:
            raise ConfigError(
                f"greedy operator works on {greedy.n_a}-D actions, the bounds are "
                f"{self.lower.shape[0]}-D"
            )
        if not (np.isfinite(exploration_std) and exploration_std >= 0):
            raise ConfigError(f"exploration_std must be >= 0, got {exploration_std}")
        self.regressor = regressor
        self.greedy = greedy
        self.exploration_std = float(exploration_std)
        self.q: Predictor = ZeroFunction()

    def iterate(self, data: Transitions, targets: FloatArray) -> FloatArray:
        """``Q_{k+1} = Regress(D_k)``; returns ``max_a Q_{k+1}(s'_i, a)``."""
        self.q = self.regressor.fit(data.state_actions, targets)
        return self.greedy.maximize(self.q, data.next_states, self.rng).values

    def improve(self, data: Transitions) -> None:
        """Nothing to build: the policy queries the greedy operator on the last ``Q``."""

    def greedy_actions(
        self, states: FloatArray, rng: np.random.Generator | None = None
    ) -> FloatArray:
        """``argmax_a Q(s, a)`` for observations (N, n_s) (CE draws from ``rng``)."""
        return self.greedy.maximize(self.q, states, self.rng if rng is None else rng).actions

    def policy(self, observe: Observation, explore: bool) -> GaussianPolicy:
        """The greedy action, plus ``N(0, exploration_std^2)`` if ``explore``.

        The exploration-free policy draws its CE samples from its own generator (seed 0), so
        two such policies act alike on the same states (evaluation on the model and in MuJoCo).
        """
        std = np.full(self.lower.shape[0], self.exploration_std)
        rng = self.rng if explore else np.random.default_rng(0)
        return GaussianPolicy(
            lambda s: self.greedy_actions(s, rng),
            lambda s: np.broadcast_to(std, (s.shape[0], std.shape[0])),
            observe, self.lower, self.upper, rng, explore,
        )


def ce_fqi(
    n_s: int, lower: Any, upper: Any, regressor: Regressor, **options: Any
) -> GreedyFqi:
    """FQI with ``regressor`` and the CE greedy operator of ch. 4.5 (``n_CE`` by dimension)."""
    return GreedyFqi(n_s, lower, upper, regressor, CrossEntropyMax(lower, upper), **options)


def ce_tree(
    n_s: int, lower: ArrayLike, upper: ArrayLike, seed: int = 0, **options: Any
) -> GreedyFqi:
    """CE-Tree: extra-trees with ``M = 20``, ``K = n_s + n_a``, ``n_min = 2`` (ch. 4.5)."""
    return ce_fqi(n_s, lower, upper, ExtraTreesRegression(seed=seed), seed=seed, **options)


def ce_net(
    n_s: int, lower: ArrayLike, upper: ArrayLike, seed: int = 0, **options: Any
) -> GreedyFqi:
    """CE-Net: a 2 x 10 MLP trained full-batch (L-BFGS, 600 iterations; ch. 4.5)."""
    return ce_fqi(n_s, lower, upper, MlpRegression(seed=seed), seed=seed, **options)


def ce_lwr(
    n_s: int, lower: ArrayLike, upper: ArrayLike, metric: ArrayLike, seed: int = 0, **options: Any
) -> GreedyFqi:
    """CE-LWR: LWR with the state-action metric ``diag(D, D_A)`` (``metric``, n_s + n_a)."""
    return ce_fqi(n_s, lower, upper, LwrRegression(metric), seed=seed, **options)
