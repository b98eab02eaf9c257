"""Bookkeeping shared by the trajectory costs: horizon, dimensions, input checks, the total."""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


class CostBase(ABC):
    """Base of the :class:`~ocskills.control.costs.trajectory_cost.TrajectoryCost` implementations.

    Subclasses set ``_T`` (horizon), ``n_x`` and ``n_u`` and implement :meth:`values` and
    :meth:`quadratize`; ``J(X, U) = sum_t values(X, U)[t]`` is defined once here.
    """

    _T: int
    n_x: int
    n_u: int

    @property
    def horizon(self) -> int:
        """Number of control steps ``T``."""
        return self._T

    def _check(self, X: ArrayLike, U: ArrayLike) -> tuple[FloatArray, FloatArray]:
        """``X`` as (T + 1, n_x) and ``U`` as (T, n_u) float arrays (ShapeError otherwise)."""
        return (
            check_array("X", X, (self._T + 1, self.n_x)),
            check_array("U", U, (self._T, self.n_u)),
        )

    @abstractmethod
    def values(self, X: ArrayLike, U: ArrayLike) -> FloatArray:
        """Per-step costs ``l_0 .. l_{T-1}, l_T``, shape (T + 1,)."""

    @abstractmethod
    def quadratize(self, X: ArrayLike, U: ArrayLike) -> QuadraticModel:
        """Derivatives of every step's cost at ``(X, U)``."""

    def total(self, X: ArrayLike, U: ArrayLike) -> float:
        """``J(X, U) = sum_t l_t``."""
        return float(np.sum(self.values(X, U)))
