"""Gain, bound, weight and state arguments of the tracking controllers (ch. 5.2.6).

The argument handling shared by :mod:`ocskills.control.tracking.controllers` (PD and inverse
dynamics
control), :mod:`ocskills.control.tracking.id_qp` (the torque-constrained QP) and the executors:
gains
from scalars or vectors, bounds with ``None`` for unbounded, the acceleration weight ``W``,
the actuation matrix ``S`` of a model and the split of a state ``x = [q, qd]``.

Units: gains [Nm/rad], [Nm s/rad] (PD) or [1/s^2], [1/s] (inverse dynamics); bounds [Nm].
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ShapeError
from ocskills.core.shapes import FloatArray, check_array, check_bounds

if TYPE_CHECKING:
    from ocskills.control.tracking.controllers import RigidBodyModel


def acceleration_weight(weight: ArrayLike | None, n_q: int) -> FloatArray:
    """The weight ``W`` (n_q, n_q) from ``None`` (identity), a diagonal (n_q,) or a matrix.

    Raises
    ------
    ConfigError
        If ``W`` is not symmetric positive semi-definite.
    """
    if weight is None:
        return np.eye(n_q)
    w = check_array("weight", weight)
    W = np.diag(check_array("weight", w, (n_q,))) if w.ndim == 1 else check_array(
        "weight", w, (n_q, n_q))
    if not np.allclose(W, W.T, rtol=1e-12, atol=1e-14):
        raise ConfigError("weight W must be symmetric")
    eig = np.linalg.eigvalsh(W)
    if eig.min() < -1e-12 * max(1.0, float(np.abs(eig).max())):
        raise ConfigError(
            f"weight W must be positive semi-definite; its smallest eigenvalue is {eig.min():.3g}"
        )
    return W


def gain_vector(name: str, k: ArrayLike, size: int) -> FloatArray:
    """A gain vector (size,) from a scalar or a vector."""
    arr = check_array(name, k)
    if arr.ndim == 0:
        arr = np.full(size, float(arr))
    return check_array(name, arr, (size,))


def pd_gain_matrix(k: ArrayLike, n_q: int, actuated: Sequence[int]) -> FloatArray:
    """Gain matrix (n_u, n_q) acting on the actuated joints' errors.

    ``k`` is a scalar or a vector (n_u,) (``K = diag(k)`` on the actuated joints, zeros on the
    passive ones), or a full matrix (n_u, n_q) (the general PD law of ch. 5.2.6).
    """
    n_u = len(actuated)
    arr = check_array("gains", k)
    if arr.ndim == 2:
        return check_array("gain matrix", arr, (n_u, n_q))
    kv = gain_vector("gains", arr, n_u)
    K = np.zeros((n_u, n_q))
    K[np.arange(n_u), list(actuated)] = kv
    return K


def bound_vector(name: str, value: ArrayLike | None, size: int, default: float) -> FloatArray:
    """A bound vector (size,) from ``None`` (``default``), a scalar or a vector; inf allowed."""
    if value is None:
        return np.full(size, default)
    arr = check_array(name, value, finite=False)
    if arr.ndim == 0:
        return np.full(size, float(arr))
    return check_array(name, arr, (size,), finite=False).copy()


def control_bounds(
    u_low: ArrayLike | None, u_high: ArrayLike | None, n_u: int
) -> tuple[FloatArray, FloatArray]:
    """Validated control bounds (each (n_u,)); ``None`` means unbounded.

    Raises
    ------
    BoundsError
        If a lower bound exceeds its upper bound or a bound is NaN.
    """
    lo = bound_vector("u_low", u_low, n_u, -np.inf)
    hi = bound_vector("u_high", u_high, n_u, np.inf)
    return check_bounds("control", lo, hi)


def split_state(x: ArrayLike, n_q: int) -> tuple[FloatArray, FloatArray]:
    """``(q, qd)`` of a state ``x = [q, qd]`` (2 n_q,)."""
    xv = check_array("x", x, (2 * n_q,))
    return xv[:n_q], xv[n_q:]


def actuation_argument(S: ArrayLike | None, n_q: int) -> FloatArray:
    """The actuation matrix argument ``S`` (n_q, n_u), ``n_u >= 1``; ``None`` is the identity.

    Raises
    ------
    ShapeError
        If ``S`` does not have ``n_q`` rows.
    ConfigError
        If ``S`` has no column: there is no control to solve for.
    """
    if S is None:
        return np.eye(n_q)
    Sa = check_array("S", S, (n_q, None))
    if Sa.shape[1] == 0:
        raise ConfigError(
            f"S must have at least one column (one per control), got shape {Sa.shape}"
        )
    return Sa




def actuation_matrix(model: RigidBodyModel, n_q: int) -> FloatArray:
    """The actuation matrix ``S`` (n_q, n_u) of ``model`` (joint torques ``tau = S u``).

    Raises
    ------
    ShapeError
        If ``model.actuation_matrix`` does not have ``n_q`` rows (the trajectory's joints).
    """
    S = check_array("model actuation matrix", model.actuation_matrix)
    if S.ndim != 2 or S.shape[0] != n_q:
        raise ShapeError("model actuation matrix", (n_q, None), S.shape)
    return S
