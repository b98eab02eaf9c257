"""Inverse dynamics tracking, eq. (5.1), with a gain schedule (one pair of gains per step)."""

from __future__ import annotations

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.tracking.controllers import DesiredTrajectory, RigidBodyModel
from ocskills.core.shapes import check_array
from ocskills.core.types import FloatArray


class ScheduledInverseDynamics:
    """Inverse dynamics tracking eq. (5.1) with per-step gains, clipped to the torque limits.

    ``u_t = clip(M(q) (k_pos,t (y_t - q) + k_vel,t (yd_t - qd)) + n(q, qd), u_min, u_max)``;
    with constant gains this is
    :class:`~ocskills.control.tracking.controllers.InverseDynamicsPolicy`
    (clipped, no feed-forward). Steps past the schedules reuse the last entry.

    Parameters
    ----------
    model : RigidBodyModel
        ``mass_matrix(q)``, ``bias(q, qd)`` (fully actuated).
    trajectory : DesiredTrajectory
        Desired ``y``, ``yd`` (T + 1, n_q).
    k_pos, k_vel : array_like, shape (T, n_q)
        Gain schedules [1/s^2], [1/s].
    u_low, u_high : array_like, shape (n_q,)
        Torque limits [Nm].

    Raises
    ------
    ShapeError, NonFiniteError
        Schedules or limits of the wrong shape or non-finite.
    """

    def __init__(self, model: RigidBodyModel, trajectory: DesiredTrajectory, k_pos: ArrayLike,
                 k_vel: ArrayLike, u_low: ArrayLike, u_high: ArrayLike) -> None:
        n = trajectory.n_q
        self.model, self.trajectory = model, trajectory
        self.k_pos = check_array("k_pos", k_pos, (None, n))
        self.k_vel = check_array("k_vel", k_vel, (self.k_pos.shape[0], n))
        self.u_low = check_array("u_low", u_low, (n,))
        self.u_high = check_array("u_high", u_high, (n,))

    def act(self, x: FloatArray, t: int) -> FloatArray:
        """Torques (n_q,) [Nm] at ``x = [q, qd]`` and step ``t``."""
        n = self.trajectory.n_q
        q, qd = x[:n], x[n:]
        y, yd, _ = self.trajectory.at(t)
        i = min(int(t), self.k_pos.shape[0] - 1)
        z = self.k_pos[i] * (y - q) + self.k_vel[i] * (yd - qd)
        u = self.model.mass_matrix(q) @ z + self.model.bias(q, qd)
        return np.asarray(np.clip(u, self.u_low, self.u_high))
