r"""Push perturbations: the velocity jump caused by an impulse at a point of the robot.

A short push of impulse ``p = int F dt`` [N s] at a frame with translational Jacobian
``J_f(q)`` (3, n) changes the joint velocities instantly (the configuration does not move
during the impact):

.. math:: M(q)\,\Delta\dot q = J_f(q)^\top p
          \quad\Longrightarrow\quad \Delta\dot q = M(q)^{-1} J_f(q)^\top p .

This is the physical push for any robot, computed from either model (Pinocchio or the MuJoCo
twin). The thesis' own push-to-state table of the 4-link balancer (ch. 8.3.2) belongs to the
tasks layer.
"""

from __future__ import annotations

from typing import Protocol

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.shapes import FloatArray, check_array


class PushableModel(Protocol):
    """Anything with a mass matrix and translational frame Jacobians (both model classes)."""

    @property
    def n_joints(self) -> int:
        """Number of joints."""
        ...

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """``M(q)`` (n, n)."""
        ...

    def frame_jacobian(self, name: str, q: ArrayLike) -> FloatArray:
        """Translational Jacobian (3, n) of a frame."""
        ...


def push_velocity_jump(
    model: PushableModel, q: ArrayLike, frame: str, impulse: ArrayLike
) -> FloatArray:
    """Joint-velocity change ``dqd = M^-1 J_f^T p`` (n,) [rad/s] of an impulse at a frame.

    Parameters
    ----------
    model : PinocchioModel or MujocoTwin
        The robot model.
    q : array_like, shape (n,)
        Configuration at the push [rad].
    frame : str
        Frame (e.g. ``"trunk_tip"``) where the impulse acts.
    impulse : array_like, shape (3,)
        Impulse in world axes [N s]; a push towards +x is ``(p, 0, 0)``.
    """
    qv = check_array("q", q, (model.n_joints,))
    p = check_array("impulse", impulse, (3,))
    jac = model.frame_jacobian(frame, qv)
    return np.asarray(np.linalg.solve(model.mass_matrix(qv), jac.T @ p), dtype=np.float64)


def push_state(model: PushableModel, x: ArrayLike, frame: str, impulse: ArrayLike) -> FloatArray:
    """State ``[q, qd + dqd]`` (2n,) right after an impulse at ``frame`` (see above)."""
    n = model.n_joints
    xv = check_array("x", x, (2 * n,))
    dqd = push_velocity_jump(model, xv[:n], frame, impulse)
    return np.concatenate([xv[:n], xv[n:] + dqd])
