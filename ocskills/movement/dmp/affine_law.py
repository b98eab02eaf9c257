r"""A one-DoF DMP tracked by the PD law, written as a time-varying affine state feedback law.

The PD tracking law of the ch. 8 appendix on the state ``x_t = [q_t, qd_t]`` of one joint,

.. math:: u_t = [\ddot y_t +] k_{pos,t} (y_t - q_t) + k_{vel,t} (\dot y_t - \dot q_t)
          = k_t + K_t x_t, \qquad K_t = -[k_{pos,t}, k_{vel,t}], \quad
          k_t = k_{pos,t} y_t + k_{vel,t} \dot y_t [+ \ddot y_t],

is affine in the state, so a DMP's desired trajectory ``y, yd, ydd`` (Table 8.2) and its gains
give ``(K, k)`` of the :class:`~ocskills.core.protocols.AffinePolicy` form that the exact and
batched evaluations of :mod:`~ocskills.movement.pmp.evaluation` take. The optional feed-forward
``ydd_t`` is the inverse-dynamics form of a unit point mass.
"""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ShapeError
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray
from ocskills.movement.dmp.integration import dmp_rollout
from ocskills.movement.dmp.primitive import DmpConfig


def _desired(name: str, value: ArrayLike, n_steps: int) -> FloatArray:
    arr = check_array(name, value, ndim=1)
    if arr.shape[0] < n_steps:
        raise ShapeError(name, (n_steps,), arr.shape)  # T samples needed, more accepted
    return arr


def pd_affine_law(y: ArrayLike, yd: ArrayLike, k_pos: ArrayLike, k_vel: ArrayLike, n_steps: int,
                  ydd: ArrayLike | None = None) -> tuple[FloatArray, FloatArray]:
    """``(K, k)`` of ``u_t = [ydd_t +] k_pos (y_t - q_t) + k_vel (yd_t - qd_t)`` (module docstring).

    Parameters
    ----------
    y, yd : array_like, shape (T,) or longer
        Desired position [rad or m] and velocity (entries past ``T - 1`` are unused, so a
        roll-out of ``T + 1`` samples can be passed as it is).
    k_pos, k_vel : float or array_like, shape (T,)
        Gains [1/s^2], [1/s], constant or one per step.
    n_steps : int
        Number of control steps ``T``.
    ydd : array_like, shape (T,) or longer, optional
        Desired acceleration, added as feed-forward to ``k_t``.

    Returns
    -------
    K : ndarray, shape (T, 1, 2)
    k : ndarray, shape (T, 1)

    Raises
    ------
    ShapeError, NonFiniteError
        Desired trajectories shorter than ``T``, gains that do not broadcast to (T,).
    """
    T = int(n_steps)
    y_a, yd_a = _desired("y", y, T), _desired("yd", yd, T)
    try:
        kp = np.broadcast_to(np.asarray(k_pos, dtype=float), (T,))
        kv = np.broadcast_to(np.asarray(k_vel, dtype=float), (T,))
    except ValueError as exc:
        raise ShapeError("gains k_pos, k_vel", (T,), np.shape(k_pos)) from exc
    K = -np.stack([kp, kv], axis=1)[:, None, :]
    k = kp * y_a[:T] + kv * yd_a[:T]
    if ydd is not None:
        k = k + _desired("ydd", ydd, T)[:T]
    return K, k[:, None]


def dmp_affine_law(theta: ArrayLike, config: DmpConfig, start: float, goal: float, dt: float,
                   n_steps: int, feedforward: bool = False) -> tuple[FloatArray, FloatArray]:
    """``(K, k)`` of the one-DoF DMP of ``theta = [w_1..w_K, k_pos, k_vel]`` tracked by PD.

    The desired trajectory is the DMP's roll-out from ``start`` to ``goal`` (zero start
    velocity, :func:`~ocskills.movement.dmp.integration.dmp_rollout`); the law is
    :func:`pd_affine_law` with the constant gains of ``theta`` (Table 8.3).

    Parameters
    ----------
    theta : array_like, shape (K + 2,)
        Weights (``K = config.n_basis``) and the two gains.
    config : DmpConfig
        The DMP's constants and form (e.g. ``VIAPOINT_DMP_CONFIG``).
    start, goal : float
        ``y_0`` and ``g``.
    dt : float
        Control step [s].
    n_steps : int
        Number of control steps ``T``.
    feedforward : bool
        Add the DMP's acceleration ``ydd_t`` to ``k_t``.

    Returns
    -------
    K : ndarray, shape (T, 1, 2)
    k : ndarray, shape (T, 1)

    Raises
    ------
    ShapeError, NonFiniteError
        ``theta`` not of length ``K + 2`` or non-finite.
    """
    n_basis = config.n_basis
    th = check_array("DMP theta [w, k_pos, k_vel]", theta, (n_basis + 2,))
    traj = dmp_rollout(th[:n_basis].reshape(1, n_basis), [start], [goal], config, dt, n_steps)
    y, yd, ydd = traj.y[:, 0], traj.yd[:, 0], traj.ydd[:, 0]
    return pd_affine_law(y, yd, th[n_basis], th[n_basis + 1], n_steps,
                         ydd if feedforward else None)
