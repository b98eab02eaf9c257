r"""RBF value-function approximation, the baseline of thesis Sec. 3.5.3 (Fig. 3.8).

Normalized Gaussian radial basis functions on a regular grid of centers over the state box
(``m_d`` centers along axis ``d``, widths ``sigma_d = width * spacing_d``); because the Gaussians
factor over the axes, the normalized feature vector is the outer product of the normalized
per-axis vectors,

.. math:: \phi(x) = \bigotimes_d \frac{g_d(x_d)}{\sum_k g_{d,k}(x_d)}, \qquad
          g_{d,k}(x_d) = \exp\Big(-\frac{(x_d - c_{d,k})^2}{2 \sigma_d^2}\Big),

so ``sum phi = 1``. With discrete held actions ``Q(x, a) = w_a^T phi(x)`` is learned online by
Q-learning, ``w_a <- w_a + alpha delta phi(x)``,
``delta = r + gamma max_a' Q(x', a') - Q(x, a)`` (no bootstrap at termination), acting
epsilon-greedily.
"""

from __future__ import annotations

import math

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray
from ocskills.learn.graphs.environment import Traversal
from ocskills.learn.value.prioritized_sweeping import HeldActionAgent
from ocskills.tasks.base import EpisodicTask


class RbfFeatures:
    """Normalized Gaussian RBFs on a grid of centers (module docstring).

    Parameters
    ----------
    lower, upper : array_like, shape (n_x,)
        The box of the centers (finite, non-empty).
    counts : tuple of int
        Centers per axis (>= 1).
    width : float
        ``sigma_d`` in units of the center spacing (> 0).
    """

    def __init__(
        self, lower: FloatArray, upper: FloatArray, counts: tuple[int, ...], width: float = 0.7
    ) -> None:
        lo, hi = check_bounds("rbf box", lower, upper)
        if len(counts) != lo.size or any(int(c) < 1 for c in counts):
            raise ConfigError(f"counts must have {lo.size} entries >= 1, got {counts}")
        if np.any(~np.isfinite(lo)) or np.any(~np.isfinite(hi)) or np.any(hi <= lo):
            raise ConfigError(f"rbf box must be finite and non-empty, got [{lo}, {hi}]")
        if not width > 0:
            raise ConfigError(f"width must be positive, got {width}")
        self.centers = [np.linspace(a, b, int(c)) for a, b, c in zip(lo, hi, counts, strict=True)]
        self.sigma = [(b - a) / max(int(c) - 1, 1) * width
                      for a, b, c in zip(lo, hi, counts, strict=True)]

    @property
    def n_features(self) -> int:
        """Number of features ``prod_d m_d``."""
        return math.prod(c.size for c in self.centers)

    def __call__(self, x: FloatArray) -> FloatArray:
        """``phi(x)`` (n_features,), summing to one."""
        xv = check_array("state", x, (len(self.centers),))
        phi = np.ones(1)
        for d, (c, s) in enumerate(zip(self.centers, self.sigma, strict=True)):
            g = np.exp(-0.5 * ((xv[d] - c) / s) ** 2)
            g = g / g.sum() if g.sum() > 0 else np.eye(c.size)[np.argmin(np.abs(xv[d] - c))]
            phi = np.outer(phi, g).ravel()
        return phi


class RbfQLearning:
    """Linear ``Q(x, a) = w_a^T phi(x)`` learned by Q-learning (module docstring).

    Parameters
    ----------
    n_features, n_actions : int
        Table sizes.
    alpha : float
        Step size (> 0).
    gamma : float
        Discount per action in ``(0, 1]``.
    initial_value : float
        Initial ``Q`` everywhere (optimistic if high).
    """

    def __init__(
        self, n_features: int, n_actions: int, alpha: float = 0.5, gamma: float = 0.99,
        initial_value: float = 0.0,
    ) -> None:
        if n_features < 1 or n_actions < 1 or not alpha > 0 or not 0 < gamma <= 1:
            raise ConfigError("need n_features, n_actions >= 1, alpha > 0, gamma in (0, 1]")
        self.weights = np.full((n_actions, n_features), float(initial_value))
        self.alpha, self.gamma = float(alpha), float(gamma)

    def q(self, phi: FloatArray) -> FloatArray:
        """``Q(x, .)`` for features ``phi`` (n_actions,)."""
        return np.asarray(self.weights @ phi)

    def update(self, phi: FloatArray, a: int, reward: float, phi_next: FloatArray | None) -> float:
        """One Q-learning step; returns the TD error ``delta``."""
        target = reward if phi_next is None else reward + self.gamma * float(
            np.max(self.q(phi_next)))
        delta = target - float(self.weights[a] @ phi)
        self.weights[a] += self.alpha * delta * phi
        return delta


class RbfAgent(HeldActionAgent):
    """RBF Q-learning on a task with discrete held actions.

    Parameters
    ----------
    task : EpisodicTask
        The environment.
    features : RbfFeatures
        ``phi``.
    actions : ndarray, shape (n_actions, n_u)
        Discrete controls, each held for ``action_steps`` steps.
    action_steps : int
        Steps per action.
    epsilon : float
        Exploration rate.
    rng : seed or Generator
        Randomness of the exploration.
    alpha, gamma, initial_value
        Options of :class:`RbfQLearning`.
    """

    def __init__(
        self,
        task: EpisodicTask,
        features: RbfFeatures,
        actions: FloatArray,
        action_steps: int = 1,
        epsilon: float = 0.1,
        rng: SeedLike = None,
        alpha: float = 0.5,
        gamma: float = 0.99,
        initial_value: float = 0.0,
    ) -> None:
        super().__init__(task, actions, action_steps, epsilon, rng)
        self.features = features
        self.learner = RbfQLearning(features.n_features, self.actions.shape[0], alpha, gamma,
                                    initial_value)

    def greedy_action(self, x: FloatArray) -> int:
        """Action of the largest ``Q(x, a)`` (ties at random)."""
        q = self.learner.q(self.features(x))
        return int(self.rng.choice(np.flatnonzero(q >= q.max() - 1e-12)))

    def learn_from(self, x: FloatArray, a: int, trav: Traversal) -> None:
        """One Q-learning step."""
        nxt = None if trav.terminated else self.features(trav.final_state)
        self.learner.update(self.features(x), a, trav.reward, nxt)
