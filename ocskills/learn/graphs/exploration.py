r"""Initial exploration of an adaptive state graph (thesis Sec. 3.3.1, Fig. 3.1).

For a visited node ``x_i`` successor candidates ``x~_i^j`` come from simulating the approximate
model ``f_hat`` with constant control laws for a fixed time; candidates closer than
``theta_min`` to a node (or to a queued candidate) are rejected at once. The global queue ``Q``
ranks them by the exploration score

.. math:: \sigma_{exp}(\tilde x) = R^{S}(x_i) + \hat r(x_i \to \tilde x)
          + \hat r(\tilde x \to x^G) + r^{goal},

the reward from the start to the parent ``x_i`` (from the graph), the predicted reward of the
candidate edge and of the direct local controller to the goal (ignoring obstacles), plus the goal
reward. The ``k`` best candidates become terminal nodes behind virtual exploration edges worth
``rho = r_hat(x_i -> x~) + r_hat(x~ -> x^G) + r^goal``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.types import FloatArray, IntArray


def constant_control_laws(
    rng: np.random.Generator, lower: FloatArray, upper: FloatArray, n_laws: int
) -> FloatArray:
    """``n_laws`` random directions in control space, scaled to the border of the box.

    Each law ``u = c + s d`` has a random unit direction ``d`` and the largest ``s`` with ``u``
    inside ``[lower, upper]`` (``c`` the box center), shape (n_laws, n_u).
    """
    center, half = 0.5 * (lower + upper), 0.5 * (upper - lower)
    d = rng.standard_normal((n_laws, lower.size))
    scale = np.max(np.abs(d) / np.maximum(half, 1e-300), axis=1, keepdims=True)
    return np.asarray(center + d / np.maximum(scale, 1e-300))


@dataclass
class Candidate:
    """A successor candidate ``x~`` of a visited node.

    Attributes
    ----------
    state : ndarray, shape (n_x,)
        ``x~`` under ``f_hat``.
    parent : int
        The node it was created from.
    controls : ndarray, shape (n_steps, n_u)
        The control law that leads there.
    edge_reward : float
        ``r_hat(x_i -> x~)``.
    to_goal : float
        ``r_hat(x~ -> x^G) + r^goal`` (the estimated reward-to-goal after the edge).
    """

    state: FloatArray
    parent: int
    controls: FloatArray
    edge_reward: float
    to_goal: float


@dataclass
class ExplorationQueue:
    """The global queue ``Q`` of successor candidates (module docstring)."""

    items: list[Candidate] = field(default_factory=list)

    def __len__(self) -> int:
        return len(self.items)

    def states(self) -> FloatArray:
        """Candidate states, shape (n, n_x) (empty (0, 0) for an empty queue)."""
        if not self.items:
            return np.zeros((0, 0))
        return np.array([c.state for c in self.items])

    def scores(self, reward_from_start: FloatArray) -> FloatArray:
        """``sigma_exp`` of every candidate given ``R^S`` per node (n,)."""
        return np.array([reward_from_start[c.parent] + c.edge_reward + c.to_goal
                         for c in self.items])

    def best(self, reward_from_start: FloatArray, k: int) -> tuple[IntArray, FloatArray]:
        """Indices of the ``k`` highest-scored candidates with a finite score, and the scores."""
        if not self.items:
            return np.zeros(0, dtype=np.int64), np.zeros(0)
        s = self.scores(reward_from_start)
        idx = np.argsort(-s, kind="stable")[:k]
        idx = idx[np.isfinite(s[idx])]
        return idx.astype(np.int64), s[idx]

    def exits(self, idx: IntArray) -> tuple[IntArray, FloatArray]:
        """Virtual exploration edges of candidates ``idx``: parents and ``rho`` values."""
        parents = np.array([self.items[i].parent for i in idx], dtype=np.int64)
        rho = np.array([self.items[i].edge_reward + self.items[i].to_goal for i in idx])
        return parents, rho

    def pop(self, i: int) -> Candidate:
        """Remove and return candidate ``i``."""
        return self.items.pop(i)
