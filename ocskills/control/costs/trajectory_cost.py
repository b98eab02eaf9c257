r"""Costs as planners see them: a trajectory cost and its local quadratic model.

A planner needs the value of a trajectory cost and, around a trajectory ``(X, U)``, its
second-order expansion. :class:`TrajectoryCost` is that interface; :class:`QuadraticModel`
holds the batched derivatives. Conventions: ``X`` (T + 1, n_x), ``U`` (T, n_u); stage costs
``l_t(x_t, u_t)`` for ``t < T`` and a final cost ``l_T(x_T)``:

.. math:: J(X, U) = \sum_{t=0}^{T-1} l_t(x_t, u_t) + l_T(x_T)

and around ``(x_t, u_t)``

.. math:: l_t(x + dx, u + du) \approx l_t + l_x^T dx + l_u^T du
          + \tfrac12 dx^T l_{xx} dx + \tfrac12 du^T l_{uu} du + du^T l_{ux} dx.

(The thesis writes AICO's costs as ``x^T R x - 2 r^T x + u^T H u - 2 h^T u``, so
``R = l_xx / 2``, ``r = (l_xx x_t - l_x) / 2`` and likewise for ``H, h``.)
"""

from __future__ import annotations

from typing import NamedTuple, Protocol, runtime_checkable

import numpy as np

from ocskills.core.types import FloatArray


class QuadraticModel(NamedTuple):
    """Second-order expansion of a trajectory cost at ``(X, U)``.

    Attributes
    ----------
    value : ndarray, shape (T + 1,)
        Cost values; ``value[T]`` is the final cost.
    lx : ndarray, shape (T + 1, n_x)
    lu : ndarray, shape (T, n_u)
    lxx : ndarray, shape (T + 1, n_x, n_x)
    luu : ndarray, shape (T, n_u, n_u)
    lux : ndarray, shape (T, n_u, n_x)
    """

    value: FloatArray
    lx: FloatArray
    lu: FloatArray
    lxx: FloatArray
    luu: FloatArray
    lux: FloatArray

    @property
    def total(self) -> float:
        """``J = sum_t l_t``."""
        return float(np.sum(self.value))


@runtime_checkable
class TrajectoryCost(Protocol):
    """A finite-horizon cost with exact first and second derivatives."""

    @property
    def horizon(self) -> int:
        """Number of control steps ``T``."""
        ...

    def values(self, X: FloatArray, U: FloatArray) -> FloatArray:
        """Per-step costs ``l_0 .. l_{T-1}, l_T``, shape (T + 1,)."""
        ...

    def total(self, X: FloatArray, U: FloatArray) -> float:
        """``J(X, U)``."""
        ...

    def quadratize(self, X: FloatArray, U: FloatArray) -> QuadraticModel:
        """Derivatives of every step's cost at ``(X, U)``."""
        ...
