r"""Time-varying quadratic tracking cost, the cost of every linear-quadratic test problem.

.. math::

    J = \sum_{t=0}^{T-1} \big[(x_t - \bar x_t)^T Q_t (x_t - \bar x_t)
        + (u_t - \bar u_t)^T R_t (u_t - \bar u_t)\big]
        + (x_T - \bar x_T)^T Q_T (x_T - \bar x_T)

(no factor 1/2, as in the thesis' ``x^T R x`` costs). ``Q_t`` must be symmetric positive
semi-definite and ``R_t`` symmetric positive definite.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.base import CostBase
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array, per_step_matrices
from ocskills.core.types import FloatArray


def _check_psd(name: str, mats: FloatArray, strict: bool) -> None:
    if not np.allclose(mats, np.swapaxes(mats, 1, 2), rtol=1e-10, atol=1e-12):
        t = int(np.argmax(np.abs(mats - np.swapaxes(mats, 1, 2)).reshape(len(mats), -1).max(1)))
        raise ConfigError(f"{name}[{t}] must be symmetric")
    eig = np.linalg.eigvalsh(mats)
    scale = np.maximum(1.0, np.abs(eig).max(axis=1))
    bad = eig.min(axis=1) <= 0 if strict else eig.min(axis=1) < -1e-12 * scale
    if np.any(bad):
        t = int(np.flatnonzero(bad)[0])
        kind = "positive definite" if strict else "positive semi-definite"
        raise ConfigError(
            f"{name}[{t}] must be {kind}; its smallest eigenvalue is {eig[t].min():.3g}"
        )


class QuadraticCost(CostBase):
    """Quadratic tracking cost with time-indexed weights and references.

    Parameters
    ----------
    Q : array_like, shape (n_x, n_x) or (T + 1, n_x, n_x)
        State weights; the last entry is the final weight ``Q_T``.
    R : array_like, shape (n_u, n_u) or (T, n_u, n_u)
        Control weights.
    horizon : int
        Number of control steps ``T``.
    x_ref : array_like, shape (n_x,) or (T + 1, n_x), optional
        State references (default 0).
    u_ref : array_like, shape (n_u,) or (T, n_u), optional
        Control references (default 0).
    Q_final : array_like, shape (n_x, n_x), optional
        Overrides ``Q_T`` when ``Q`` is given as a single matrix.

    Raises
    ------
    ConfigError
        Non-symmetric or indefinite weights, or a horizon < 1.
    ShapeError
        Weights or references of the wrong shape.
    """

    def __init__(
        self,
        Q: ArrayLike,
        R: ArrayLike,
        horizon: int,
        x_ref: ArrayLike | None = None,
        u_ref: ArrayLike | None = None,
        Q_final: ArrayLike | None = None,
    ) -> None:
        if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
            raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
        T = int(horizon)
        Qa = np.asarray(Q, dtype=np.float64)
        Ra = np.asarray(R, dtype=np.float64)
        if Qa.ndim not in (2, 3) or Qa.shape[-1] != Qa.shape[-2]:
            raise ShapeError("Q", (None, None), Qa.shape)
        if Ra.ndim not in (2, 3) or Ra.shape[-1] != Ra.shape[-2]:
            raise ShapeError("R", (None, None), Ra.shape)
        n_x, n_u = Qa.shape[-1], Ra.shape[-1]
        self.Q = per_step_matrices("Q", Qa, T + 1, n_x)
        if Q_final is not None:
            self.Q[T] = check_array("Q_final", Q_final, (n_x, n_x))
        self.R = per_step_matrices("R", Ra, T, n_u)
        _check_psd("Q", self.Q, strict=False)
        _check_psd("R", self.R, strict=True)
        xr = np.zeros(n_x) if x_ref is None else np.asarray(x_ref, dtype=np.float64)
        ur = np.zeros(n_u) if u_ref is None else np.asarray(u_ref, dtype=np.float64)
        if xr.ndim == 1:
            xr = np.broadcast_to(check_array("x_ref", xr, (n_x,)), (T + 1, n_x))
        if ur.ndim == 1:
            ur = np.broadcast_to(check_array("u_ref", ur, (n_u,)), (T, n_u))
        self.x_ref = check_array("x_ref", xr, (T + 1, n_x)).copy()
        self.u_ref = check_array("u_ref", ur, (T, n_u)).copy()
        self._T, self.n_x, self.n_u = T, n_x, n_u

    def values(self, X: ArrayLike, U: ArrayLike) -> FloatArray:
        """Per-step costs, shape (T + 1,)."""
        Xa, Ua = self._check(X, U)
        dx = Xa - self.x_ref
        du = Ua - self.u_ref
        out = np.einsum("ti,tij,tj->t", dx, self.Q, dx)
        out[:-1] += np.einsum("ti,tij,tj->t", du, self.R, du)
        return out

    def quadratize(self, X: ArrayLike, U: ArrayLike) -> QuadraticModel:
        """Exact derivatives (the cost is quadratic)."""
        Xa, Ua = self._check(X, U)
        dx = Xa - self.x_ref
        du = Ua - self.u_ref
        return QuadraticModel(
            value=self.values(Xa, Ua),
            lx=2.0 * np.einsum("tij,tj->ti", self.Q, dx),
            lu=2.0 * np.einsum("tij,tj->ti", self.R, du),
            lxx=2.0 * self.Q,
            luu=2.0 * self.R,
            lux=np.zeros((self._T, self.n_u, self.n_x)),
        )
