r"""Torque- and joint-limit penalty costs of the ch. 8 appendix ("AICO with torque limits").

For a box ``v_min <= v <= v_max`` on a vector ``v`` (the controls ``u_t`` or the joint angles
``q_t``) the penalty is (no factor 1/2, as in the thesis)

.. math:: c(v) = (v - v_{max})^T H^U (v - v_{max}) + (v - v_{min})^T H^L (v - v_{min}),

with diagonal active-set matrices ``H^U_{ii} = w_i`` if ``v_i > v_{max,i}`` and 0 otherwise,
``H^L_{ii} = w_i`` if ``v_i < v_{min,i}`` and 0 otherwise (``w`` the penalty weight). Written
as ``c = v^T (H^U + H^L) v - 2 h^T v + const`` the local model has the linear term

.. math:: h = H^U v_{max} + H^L v_{min}

that enters AICO's control prior ``N[u_t | h_t, \hat H_t]``, ``\hat H_t = H_t + H^U_t + H^L_t``
(eq. (8.17)); for joint limits ``H^U + H^L`` and ``h`` add to ``R_t`` and ``r_t`` of eq. (8.13).

The value and the gradient are continuous; the Hessian jumps at the limit. Exactly at the limit
(``v_i = v_{max,i}``) the component counts as **inactive** (inside the box), following the
thesis' "zero if ``u_i <= u_{max,i}``"; only strictly outside it is active.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.costs.base import CostBase
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import check_array, check_bounds
from ocskills.core.types import FloatArray


class LimitModel(NamedTuple):
    """Active-set model of a box penalty at a set of points, shape (S, n) each.

    Attributes
    ----------
    upper : ndarray
        Diagonals of ``H^U`` (``w_i`` where ``v_i > v_max,i``, else 0).
    lower : ndarray
        Diagonals of ``H^L``.
    H : ndarray
        ``upper + lower``, the precision added to ``H_t`` (torques) or ``R_t`` (joints).
    h : ndarray
        ``H^U v_max + H^L v_min``, the linear term of eq. (8.17).
    """

    upper: FloatArray
    lower: FloatArray
    H: FloatArray
    h: FloatArray


def _weights(weight: ArrayLike, n: int, name: str) -> FloatArray:
    w = np.asarray(weight, dtype=np.float64)
    if w.ndim == 0:
        w = np.full(n, float(w))
    w = check_array(f"{name} weight", w, (n,))
    if np.any(w <= 0):
        raise ConfigError(f"{name} weight must be > 0 for every component, got {w.tolist()}")
    return w


def box_limit_model(V: FloatArray, low: FloatArray, high: FloatArray, w: FloatArray) -> LimitModel:
    """Active sets and linear terms at the points ``V`` (S, n); strictly outside is active."""
    up = np.where(V > high, w, 0.0)
    lo = np.where(V < low, w, 0.0)
    h = np.where(up > 0, up * np.where(np.isfinite(high), high, 0.0), 0.0)
    h += np.where(lo > 0, lo * np.where(np.isfinite(low), low, 0.0), 0.0)
    return LimitModel(upper=up, lower=lo, H=up + lo, h=h)


def box_penalty(V: FloatArray, low: FloatArray, high: FloatArray, w: FloatArray) -> FloatArray:
    """``sum_i w_i (max(v_i - v_max,i, 0)^2 + max(v_min,i - v_i, 0)^2)`` per row, shape (S,)."""
    over = np.maximum(V - high, 0.0)
    under = np.maximum(low - V, 0.0)
    return np.sum(w * (over**2 + under**2), axis=1)


def _box_gradient(V: FloatArray, low: FloatArray, high: FloatArray, w: FloatArray) -> FloatArray:
    return 2.0 * w * (np.maximum(V - high, 0.0) - np.maximum(low - V, 0.0))


def _horizon(horizon: int) -> int:
    if isinstance(horizon, bool) or not isinstance(horizon, int | np.integer) or horizon < 1:
        raise ConfigError(f"horizon must be a positive integer, got {horizon!r}")
    return int(horizon)


class TorqueLimitCost(CostBase):
    """Torque-limit penalty ``c^u(u_t)`` on every control ``u_0 .. u_{T-1}`` (a TrajectoryCost).

    Parameters
    ----------
    u_low, u_high : array_like, shape (n_u,)
        Control bounds (``-inf`` / ``inf`` for none; ``u_low <= u_high``).
    weight : float or array_like, shape (n_u,)
        Penalty weight ``w > 0`` (diagonal of the active ``H^U``, ``H^L``) [cost / (N m)^2].
    horizon : int
        ``T``.
    n_x : int
        State dimension (for the zero state derivatives).

    Raises
    ------
    BoundsError
        ``u_low > u_high`` or NaN bounds.
    ConfigError
        Non-positive weights or horizon.
    """

    def __init__(
        self, u_low: ArrayLike, u_high: ArrayLike, weight: ArrayLike, horizon: int, n_x: int
    ) -> None:
        self.u_low, self.u_high = check_bounds("torque limit", u_low, u_high)
        self.n_u = self.u_low.shape[0]
        self.weight = _weights(weight, self.n_u, "torque limit")
        self._T = _horizon(horizon)
        self.n_x = int(n_x)

    def _U(self, U: ArrayLike) -> FloatArray:
        return check_array("U", U, (self._T, self.n_u))

    def limit_model(self, U: ArrayLike) -> LimitModel:
        """``H^U_t, H^L_t, h_t`` at the controls ``U`` (T, n_u), for eq. (8.17)."""
        return box_limit_model(self._U(U), self.u_low, self.u_high, self.weight)

    def values(self, X: ArrayLike, U: ArrayLike) -> FloatArray:
        """Per-step penalties, shape (T + 1,) (the final entry is 0)."""
        check_array("X", X, (self._T + 1, self.n_x))
        return np.append(box_penalty(self._U(U), self.u_low, self.u_high, self.weight), 0.0)

    def quadratize(self, X: ArrayLike, U: ArrayLike) -> QuadraticModel:
        """Exact piecewise derivatives: ``l_u = 2 w (u - u_max)`` where active, ``l_uu = 2 H``."""
        Ua = self._U(U)
        m = box_limit_model(Ua, self.u_low, self.u_high, self.weight)
        T, n_x, n_u = self._T, self.n_x, self.n_u
        return QuadraticModel(
            value=self.values(X, Ua),
            lx=np.zeros((T + 1, n_x)),
            lu=_box_gradient(Ua, self.u_low, self.u_high, self.weight),
            lxx=np.zeros((T + 1, n_x, n_x)),
            luu=2.0 * m.H[:, :, None] * np.eye(n_u),
            lux=np.zeros((T, n_u, n_x)),
        )


class JointLimitCost(CostBase):
    """Joint-limit penalty ``c^q(x_t)`` on the joint angles of every state ``x_0 .. x_T``.

    Parameters
    ----------
    q_low, q_high : array_like, shape (n_j,)
        Joint-angle bounds [rad] (``-inf`` / ``inf`` for none).
    weight : float or array_like, shape (n_j,)
        Penalty weight ``w > 0`` [cost / rad^2].
    horizon : int
        ``T``.
    n_x, n_u : int
        State and control dimensions.
    indices : sequence of int, optional
        State components holding the limited joint angles (default ``0 .. n_j - 1``, the
        positions of ``x = [q, qd]``).

    Raises
    ------
    BoundsError, ConfigError, ShapeError
        Inconsistent bounds, non-positive weights, indices outside the state.
    """

    def __init__(
        self,
        q_low: ArrayLike,
        q_high: ArrayLike,
        weight: ArrayLike,
        horizon: int,
        n_x: int,
        n_u: int,
        indices: Sequence[int] | None = None,
    ) -> None:
        self.q_low, self.q_high = check_bounds("joint limit", q_low, q_high)
        n_j = self.q_low.shape[0]
        self.weight = _weights(weight, n_j, "joint limit")
        self._T = _horizon(horizon)
        self.n_x, self.n_u = int(n_x), int(n_u)
        idx = np.arange(n_j) if indices is None else np.asarray(indices, dtype=np.int64)
        if idx.shape != (n_j,):
            raise ShapeError("joint limit indices", (n_j,), idx.shape)
        if np.any(idx < 0) or np.any(idx >= self.n_x) or len(set(idx.tolist())) != n_j:
            raise ConfigError(
                f"joint limit indices {idx.tolist()} must be distinct state indices in "
                f"0 .. {self.n_x - 1}"
            )
        self.indices = idx

    def _Q(self, X: ArrayLike) -> FloatArray:
        return check_array("X", X, (self._T + 1, self.n_x))[:, self.indices]

    def limit_model(self, X: ArrayLike) -> LimitModel:
        """Active sets and ``h`` embedded in state space, shape (T + 1, n_x) each.

        ``H`` adds to the state precision ``R_t`` and ``h`` to ``r_t`` of eq. (8.13).
        """
        m = box_limit_model(self._Q(X), self.q_low, self.q_high, self.weight)
        out = []
        for part in m:
            full = np.zeros((self._T + 1, self.n_x))
            full[:, self.indices] = part
            out.append(full)
        return LimitModel(*out)

    def values(self, X: ArrayLike, U: ArrayLike) -> FloatArray:
        """Per-step penalties, shape (T + 1,)."""
        check_array("U", U, (self._T, self.n_u))
        return box_penalty(self._Q(X), self.q_low, self.q_high, self.weight)

    def quadratize(self, X: ArrayLike, U: ArrayLike) -> QuadraticModel:
        """Exact piecewise derivatives on the limited components; zero elsewhere."""
        Q = self._Q(X)
        T, n_x, n_u = self._T, self.n_x, self.n_u
        m = self.limit_model(X)
        lx = np.zeros((T + 1, n_x))
        lx[:, self.indices] = _box_gradient(Q, self.q_low, self.q_high, self.weight)
        return QuadraticModel(
            value=self.values(X, U),
            lx=lx,
            lu=np.zeros((T, n_u)),
            lxx=2.0 * m.H[:, :, None] * np.eye(n_x),
            luu=np.zeros((T, n_u, n_u)),
            lux=np.zeros((T, n_u, n_x)),
        )
