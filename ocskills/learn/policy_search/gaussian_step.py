r"""The base of the step-based Gaussian searches of Sec. 9.2 (REINFORCE, GPOMDP, eNAC, PoWER).

All four explore with a Gaussian policy over the per-step parameters (eq. (9.3)),

.. math::

    w_t = w + \varepsilon_t, \qquad \varepsilon_t \sim \mathcal N(0, \mathrm{diag}(\sigma^2)),
    \qquad \psi_t = \nabla_w \log \mathcal N(w_t \mid w, \mathrm{diag}(\sigma^2))
                 = \varepsilon_t / \sigma^2,

written in unit-cube coordinates of the box. The score ``psi_t`` is that of the parameter-space
Gaussian; it equals the score of the action likelihood of eq. (9.3) when the features
``Phi_t`` are invertible, and needs no features otherwise. With ``noise="episode"`` one draw is
held over the roll-out, the roll-out counts as a single step with the episode cost, and
``psi = eps / sigma^2`` (the likelihood of one draw).

A subclass implements :meth:`GaussianStepSearch._delta`: the change of the mean from the unit
noise ``e (K, T, dim)``, the per-step costs ``q (K, T)`` (the final cost added to the last step)
and the basis activations.
"""

from __future__ import annotations

from abc import abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.step_based import StepBasedSearch, StepRollout
from ocskills.learn.policy_search.unit_gaussian import (
    UnitMean,
    check_rate,
    initial_unit_mean,
    noise_inside,
)

__all__ = ["GaussianStepSearch", "check_step_data", "step_arrays"]


def check_step_data(
    e: ArrayLike, q: ArrayLike, sigma: ArrayLike
) -> tuple[FloatArray, FloatArray, FloatArray]:
    """Validate noise ``e`` (K, T, dim), step costs ``q`` (K, T) and ``sigma`` (dim,).

    Raises
    ------
    ShapeError, NonFiniteError
        Wrong shapes or non-finite entries.
    """
    eps = check_array("e", e, (None, None, None))
    costs = check_array("q", q, eps.shape[:2])
    return eps, costs, check_array("sigma", sigma, (eps.shape[2],))


def step_arrays(
    rollouts: list[StepRollout], width: FloatArray, per_episode: bool
) -> tuple[FloatArray, FloatArray, FloatArray | None]:
    """Unit noise ``e (K, T, dim)``, step costs ``q (K, T)`` and basis ``(K, T, dim)`` or None.

    The final cost is added to the last step's cost. ``per_episode``: one step per roll-out,
    ``e = noise[0] / width``, ``q = C(tau)`` and no basis.

    Raises
    ------
    ShapeError
        The roll-outs differ in length.
    ConfigError
        Some roll-outs carry basis activations and others do not.
    """
    lengths = {r.n_steps for r in rollouts}
    if len(lengths) != 1:
        raise ShapeError("rollouts (all must have the same number of steps)",
                         (rollouts[0].n_steps,), tuple(sorted(lengths)))
    with_basis = {r.basis is not None for r in rollouts}
    if len(with_basis) != 1:
        raise ConfigError("either every roll-out carries basis activations or none does")
    basis = (np.stack([r.basis for r in rollouts])  # type: ignore[misc]
             if with_basis == {True} else None)
    if per_episode:
        e = np.stack([r.noise[:1] for r in rollouts]) / width
        q = np.array([[r.cost] for r in rollouts])
        return e, q, None
    e = np.stack([r.noise for r in rollouts]) / width
    q = np.stack([r.step_costs for r in rollouts])
    q[:, -1] += np.array([r.final_cost for r in rollouts])
    return e, q, basis


class GaussianStepSearch(UnitMean, StepBasedSearch):
    """Per-step Gaussian exploration around a mean; subclasses supply the update.

    Parameters
    ----------
    space : BoxSpace
        Parameter box.
    n_steps : int
        Steps ``T`` of a roll-out.
    mean : array_like, shape (dim,), optional
        Initial parameters; the box center if omitted.
    exploration_rate : float or array_like, shape (dim,)
        ``sigma`` in unit-cube coordinates (constant: these methods do not adapt it).
    popsize : int
        Roll-outs ``K`` per update (>= 2).
    noise : {"step", "episode"}
        A fresh ``eps_t`` at every step (eq. (9.3)) or one draw held over each roll-out.
    seed : int, Generator, SeedSequence or None
        Source of the exploration noise.

    Notes
    -----
    Executed parameters are clipped into the box and the noise actually executed is what the
    update sees (so near the bounds the score is that of a clipped Gaussian, slightly biased).
    """

    def __init__(
        self,
        space: BoxSpace,
        n_steps: int,
        mean: ArrayLike | None = None,
        *,
        exploration_rate: float | ArrayLike = 0.05,
        popsize: int = 10,
        noise: str = "step",
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, n_steps, seed=seed)
        self._u = initial_unit_mean(space, mean)
        self.sigma = check_rate("exploration_rate", exploration_rate, space.dim)
        if int(popsize) != popsize or popsize < 2:
            raise ConfigError(f"popsize must be an integer >= 2, got {popsize!r}")
        if noise not in ("step", "episode"):
            raise ConfigError(f"noise must be 'step' or 'episode', got {noise!r}")
        self._popsize = int(popsize)
        self.noise_mode = noise

    @abstractmethod
    def _delta(self, e: FloatArray, q: FloatArray, basis: FloatArray | None) -> FloatArray:
        """Change of the unit-cube mean, shape (dim,), from ``e`` (K, T, dim), ``q`` (K, T)."""

    @property
    def popsize(self) -> int:
        """Roll-outs ``K`` per update."""
        return self._popsize

    def _ask_steps(self) -> tuple[FloatArray, FloatArray]:
        theta = self.space.from_unit(self._u)
        steps = self.n_steps if self.noise_mode == "step" else 1
        eps = self._rng.standard_normal((self._popsize, steps, self.dim)) * self.sigma
        eps = np.broadcast_to(eps * self.space.width, (self._popsize, self.n_steps, self.dim))
        noise = noise_inside(self.space, theta, self.space.clip(theta + eps))
        return np.repeat(theta[None, :], self._popsize, axis=0), noise

    def _tell_rollouts(self, params: FloatArray, rollouts: list[StepRollout]) -> None:
        e, q, basis = step_arrays(rollouts, self.space.width, self.noise_mode == "episode")
        # re-express the executed parameters relative to the current mean
        offset = (self.space.to_unit(params) - self._u)[:, None, :]
        delta = self._delta(e + offset, q, basis)
        self._u = np.clip(self._u + delta, 0.0, 1.0)
