r"""Greedy operators ``V(s) = max_a Q(s, a)`` of fitted Q-iteration, eq. (4.1), for many states.

:class:`CrossEntropyMax` is the Cross-Entropy optimization of the CE baselines (ch. 4.2, 4.5;
de Boer et al. 2005): per state a Gaussian belief of the optimal action; ``n_CE`` actions are
sampled (the first set uniformly in the action box), the ``e_CE`` best by ``Q`` give the new mean
and standard deviation per action dimension, ``k_CE`` sample sets in all. All states are
processed at once: one ``Q`` query of ``N n_CE`` state-action pairs per iteration. The result is
the best sampled action and its value. :class:`FiniteMax` maximizes exactly over a finite action
set (discrete actions).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import NamedTuple, Protocol

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray
from ocskills.learn.regression.base import Predictor

#: ``n_CE`` of ch. 4.5 per action dimension.
CE_SAMPLES = {1: 10, 2: 25, 3: 64}


class GreedyResult(NamedTuple):
    """Maximum of ``Q`` over the actions at ``N`` states.

    Attributes
    ----------
    values : ndarray, shape (N,)
        ``max_a Q(s, a)`` (as found).
    actions : ndarray, shape (N, n_a)
        The maximizing actions.
    """

    values: FloatArray
    actions: FloatArray


class GreedyOperator(Protocol):
    """``max_a Q(s, a)`` at a batch of states."""

    @property
    def n_a(self) -> int:
        """Action dimension."""
        ...

    def maximize(
        self, q: Predictor, states: FloatArray, rng: np.random.Generator
    ) -> GreedyResult:
        """Maximize ``q([s, a])`` over ``a`` for states (N, n_s)."""
        ...


def query_pairs(states: FloatArray, actions: FloatArray) -> FloatArray:
    """Inputs ``[s_i, a_ij]`` (N M, n_s + n_a) of states (N, n_s) and actions (N, M, n_a)."""
    n, m, n_a = actions.shape
    reps = np.repeat(states, m, axis=0)
    return np.hstack([reps, actions.reshape(n * m, n_a)])


@dataclass(frozen=True)
class FiniteMax:
    """Exact maximum over a finite action set.

    Parameters
    ----------
    actions : array_like, shape (M, n_a)
        Candidate actions.
    """

    actions: FloatArray

    def __post_init__(self) -> None:
        a = check_array("actions", self.actions, (None, None))
        if a.shape[0] < 1:
            raise ConfigError("FiniteMax needs at least one action")
        object.__setattr__(self, "actions", a)

    @property
    def n_a(self) -> int:
        """Action dimension."""
        return int(self.actions.shape[1])

    def maximize(
        self, q: Predictor, states: FloatArray, rng: np.random.Generator
    ) -> GreedyResult:
        """``max_j Q(s, a_j)`` for states (N, n_s)."""
        n = states.shape[0]
        cand = np.broadcast_to(self.actions, (n, *self.actions.shape))
        values = q.predict(query_pairs(states, cand)).reshape(n, -1)
        best = np.argmax(values, axis=1)
        return GreedyResult(values[np.arange(n), best], self.actions[best])


@dataclass(frozen=True)
class CrossEntropyMax:
    """Cross-Entropy maximization over a box of actions (module docstring).

    Parameters
    ----------
    lower, upper : array_like, shape (n_a,)
        Action bounds.
    n_samples : int, optional
        ``n_CE`` (default 10 / 25 / 64 for 1- / 2- / 3-D actions, ch. 4.5).
    elite_fraction : float
        ``e_CE / n_CE`` (0.3).
    iterations : int
        ``k_CE`` (3).
    """

    lower: FloatArray
    upper: FloatArray
    n_samples: int | None = None
    elite_fraction: float = 0.3
    iterations: int = 3

    def __post_init__(self) -> None:
        lo, hi = check_bounds("action", self.lower, self.upper)
        if not (np.all(np.isfinite(lo)) and np.all(np.isfinite(hi))):
            raise ConfigError("CrossEntropyMax needs finite action bounds")
        object.__setattr__(self, "lower", lo)
        object.__setattr__(self, "upper", hi)
        if self.n_samples is None:
            if lo.shape[0] not in CE_SAMPLES:
                raise ConfigError(
                    f"no default n_CE for {lo.shape[0]}-D actions (defaults for "
                    f"{sorted(CE_SAMPLES)}-D); pass n_samples"
                )
            object.__setattr__(self, "n_samples", CE_SAMPLES[lo.shape[0]])
        if self.iterations < 1 or not 0.0 < self.elite_fraction <= 1.0:
            raise ConfigError("CE needs iterations >= 1 and elite_fraction in (0, 1]")
        if int(self.n_samples or 0) < 1:
            raise ConfigError(f"CE needs n_samples >= 1, got {self.n_samples}")

    @property
    def n_a(self) -> int:
        """Action dimension."""
        return int(self.lower.shape[0])

    @property
    def n_elite(self) -> int:
        """``e_CE = round(elite_fraction n_CE)``, at least 1."""
        return max(1, int(round(self.elite_fraction * int(self.n_samples or 1))))

    def maximize(
        self, q: Predictor, states: FloatArray, rng: np.random.Generator
    ) -> GreedyResult:
        """CE search for all states (N, n_s) at once; the best sampled action per state."""
        n, m, e = states.shape[0], int(self.n_samples or 1), self.n_elite
        lo, hi = self.lower, self.upper
        acts = rng.uniform(lo, hi, (n, m, self.n_a))
        best_v = np.full(n, -np.inf)
        best_a = np.zeros((n, self.n_a))
        rows = np.arange(n)
        for it in range(self.iterations):
            values = q.predict(query_pairs(states, acts)).reshape(n, m)
            j = np.argmax(values, axis=1)
            better = values[rows, j] > best_v
            best_v = np.where(better, values[rows, j], best_v)
            best_a[better] = acts[rows[better], j[better]]
            if it == self.iterations - 1:
                break
            elite = np.argsort(-values, axis=1)[:, :e]
            pick = np.take_along_axis(acts, elite[:, :, None], axis=1)  # (N, e, n_a)
            mean, std = pick.mean(axis=1), pick.std(axis=1)
            noise = rng.standard_normal((n, m, self.n_a))
            acts = np.clip(mean[:, None, :] + std[:, None, :] * noise, lo, hi)
        return GreedyResult(best_v, best_a)
