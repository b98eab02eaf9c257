r"""Finite-difference policy gradient by least squares (thesis Sec. 9.3.1.1).

Around the current mean ``w`` the search evaluates ``J`` perturbed parameter vectors
``w + Delta w_j`` and the mean itself, and regresses the cost differences on the perturbations
(a first-order Taylor expansion of ``J``):

.. math::

    \nabla_{FD} J(w) = (\Delta W^T \Delta W)^{-1} \Delta W^T \Delta J, \qquad
    \Delta J_j = J(w + \Delta w_j) - J(w),

followed by a gradient step ``w <- w - alpha grad`` (costs are minimized). With
``symmetric=True`` the perturbations come in pairs ``+-Delta w_j``, so the even (quadratic)
part of ``J`` cancels from ``Delta W^T Delta J`` and the estimate is exact for a quadratic
``J``. Mean, perturbations
and the step live in unit-cube coordinates (:mod:`~ocskills.learn.policy_search.unit_gaussian`).
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.seeding import SeedLike
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.learn.policy_search.episode_based import EpisodeBasedSearch
from ocskills.learn.policy_search.search_space import BoxSpace
from ocskills.learn.policy_search.unit_gaussian import (
    UnitMean,
    check_positive,
    check_rate,
    initial_unit_mean,
)

__all__ = ["FiniteDifference", "fd_gradient"]


def fd_gradient(perturbations: ArrayLike, cost_differences: ArrayLike) -> FloatArray:
    r"""Least-squares gradient ``(dW^T dW)^{-1} dW^T dJ`` of Sec. 9.3.1.1.

    Parameters
    ----------
    perturbations : array_like, shape (J, dim)
        ``Delta W``, one perturbation per row (``J >= dim``).
    cost_differences : array_like, shape (J,)
        ``Delta J_j = J(w + Delta w_j) - J(w)``.

    Returns
    -------
    ndarray, shape (dim,)
        The gradient estimate (``lstsq``; the minimum-norm solution if ``dW`` is rank deficient).
    """
    dw = check_array("perturbations", perturbations, (None, None))
    dj = check_array("cost_differences", cost_differences, (dw.shape[0],))
    grad, *_ = np.linalg.lstsq(dw, dj, rcond=None)
    return np.asarray(grad, dtype=np.float64)


class FiniteDifference(UnitMean, EpisodeBasedSearch):
    """Finite-difference policy gradient: Gaussian perturbations, least squares, gradient step.

    Parameters
    ----------
    space : BoxSpace
        Parameter box.
    mean : array_like, shape (dim,), optional
        Initial parameters; the box center if omitted.
    perturbation : float or array_like, shape (dim,)
        Standard deviation of the perturbations ``Delta w_j`` in unit-cube coordinates.
    learning_rate : float
        ``alpha`` of the step ``u <- u - alpha grad`` in unit-cube coordinates.
    n_perturbations : int, optional
        ``J`` (at least ``dim``, even if ``symmetric``); ``2 dim`` if omitted.
        ``popsize = J + 1``.
    symmetric : bool
        Draw the perturbations in pairs ``+-Delta w_j`` (central differences).
    seed : int, Generator, SeedSequence or None
        Source of the perturbations.

    Notes
    -----
    ``ask()`` returns the mean as row 0 and the ``J`` perturbed vectors after it (clipped into
    the box); ``tell`` takes exactly these ``J + 1`` rows and uses the perturbations actually
    evaluated, ``to_unit(params[j]) - to_unit(params[0])``.
    """

    def __init__(
        self,
        space: BoxSpace,
        mean: ArrayLike | None = None,
        *,
        perturbation: float | ArrayLike = 0.05,
        learning_rate: float = 0.1,
        n_perturbations: int | None = None,
        symmetric: bool = True,
        seed: SeedLike = None,
    ) -> None:
        super().__init__(space, seed=seed)
        self._u = initial_unit_mean(space, mean)
        self.perturbation = check_rate("perturbation", perturbation, space.dim)
        self.learning_rate = check_positive("learning_rate", learning_rate)
        n = 2 * space.dim if n_perturbations is None else n_perturbations
        if int(n) != n or n < space.dim:
            raise ConfigError(
                f"n_perturbations must be an integer >= dim = {space.dim}, got {n_perturbations!r}"
            )
        if symmetric and n % 2:
            raise ConfigError(f"symmetric perturbations come in pairs, n_perturbations = {n}")
        self.n_perturbations = int(n)
        self.symmetric = bool(symmetric)

    @property
    def popsize(self) -> int:
        """``J + 1``: the perturbed vectors and the mean."""
        return self.n_perturbations + 1

    def _ask(self) -> FloatArray:
        n = self.n_perturbations // 2 if self.symmetric else self.n_perturbations
        d = self._rng.standard_normal((n, self.dim)) * self.perturbation
        if self.symmetric:
            d = np.stack([d, -d], axis=1).reshape(-1, self.dim)
        u = np.vstack([self._u, np.clip(self._u + d, 0.0, 1.0)])
        return self.space.from_unit(u)

    def _tell(self, params: FloatArray, costs: FloatArray) -> None:
        if params.shape[0] != self.popsize:
            raise ShapeError("params (the mean, then the perturbed vectors)",
                             (self.popsize, self.dim), params.shape)
        u = self.space.to_unit(params)
        grad = fd_gradient(u[1:] - u[0], costs[1:] - costs[0])
        self._u = np.clip(u[0] - self.learning_rate * grad, 0.0, 1.0)
