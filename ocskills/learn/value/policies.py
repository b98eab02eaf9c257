r"""Policies of the value-based learners, usable wherever a ``Policy`` is (``act(x, t)``).

:class:`GaussianPolicy` acts with ``a = clip(mu(s) + sigma(s) eps, a_min, a_max)``,
``eps ~ N(0, I)``, ``s = obs(x)``: LAWER's policy ``N(a | mu(s), diag(sigma^2(s)))`` of
eq. (4.17), and the CE baselines' greedy action plus the exploration noise ``N(0, 1)`` of ch. 4.5.
``explore=False`` gives the exploration-free (greedy) policy, ``sigma = 0``, used for evaluation.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, replace

import numpy as np

from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray

#: Maps observations (N, n_s) to per-state action vectors (N, n_a).
ActionMap = Callable[[FloatArray], FloatArray]
#: Maps states (N, n_x) to observations (N, n_s).
ObservationMap = Callable[[FloatArray], FloatArray]


@dataclass(frozen=True)
class GaussianPolicy:
    """``a = clip(mean(s) + std(s) eps)`` with ``s = observe(x)`` (module docstring).

    Parameters
    ----------
    mean, std : callable
        Observations (N, n_s) -> (N, n_a): the mean action and its standard deviation.
    observe : callable
        States (N, n_x) -> observations (N, n_s).
    lower, upper : ndarray, shape (n_a,)
        Action bounds.
    rng : Generator
        Source of the exploration noise.
    explore : bool
        Add the noise (``False``: the greedy policy).
    """

    mean: ActionMap
    std: ActionMap
    observe: ObservationMap
    lower: FloatArray
    upper: FloatArray
    rng: np.random.Generator
    explore: bool = True

    def greedy(self) -> GaussianPolicy:
        """The same policy without exploration (``sigma = 0``)."""
        return replace(self, explore=False)

    def act_batch(self, states: FloatArray) -> FloatArray:
        """Actions (N, n_a) for states (N, n_x)."""
        s = self.observe(check_array("states", states, (None, None)))
        a = np.asarray(self.mean(s), dtype=np.float64)
        if self.explore:
            a = a + np.asarray(self.std(s)) * self.rng.standard_normal(a.shape)
        return np.clip(a, self.lower, self.upper)

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Action (n_a,) at state ``x`` (n_x,); ``t`` is unused (stationary policy)."""
        return self.act_batch(np.asarray(x, dtype=np.float64)[None, :])[0]
