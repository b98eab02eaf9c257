r"""Constrained inverse kinematics with placo: move the projected CoM while the feet stay fixed.

:func:`shift_com` solves, by repeated placo QP steps (``KinematicsSolver.solve(True)``),

.. math:: \min_{\Delta q} \; \|J_{c,xy} \Delta q - (c^*_{xy} - c_{xy})\|^2
          + w_o \|e_{torso}\|^2 + \epsilon \|\Delta q\|^2
          \quad \text{s.t.} \quad J_{foot} \Delta q = 0 \text{ (both soles, 6D)},
          \; q_{lo} \le q + \Delta q \le q_{hi},

with the joints outside ``active`` masked (``mask_dof``) and the floating base free (the feet fix
it). These are the placo tasks behind step 1 of the synergy construction (thesis Fig. 6.4: move
the projected CoM to a table point with the torso upright): hard ``frame`` tasks for the soles,
a soft ``com`` task on x and y, a soft ``orientation`` task keeping the torso's world
orientation, and a small ``regularization`` task (the minimum-norm step of the thesis' Jacobian
pseudo-inverse).
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import NamedTuple

import numpy as np
import placo
from numpy.typing import ArrayLike

from ocskills.core.exceptions import SolverError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array


class ComShift(NamedTuple):
    """Result of :func:`shift_com` (the robot is left in this configuration).

    Attributes
    ----------
    joints : dict of str to float
        All joint angles [rad], by name.
    base_pose : ndarray, shape (4, 4)
        Pose of the floating base in the world.
    com : ndarray, shape (3,)
        Center of mass reached [m].
    iterations : int
        QP steps taken.
    """

    joints: dict[str, float]
    base_pose: FloatArray
    com: FloatArray
    iterations: int


def shift_com(
    robot: placo.RobotWrapper,
    target_xy: ArrayLike,
    *,
    feet: Sequence[str] = ("left_sole", "right_sole"),
    upright: str | None = "torso",
    active: Sequence[str] | None = None,
    tol: float = 1e-9,
    max_iter: int = 50,
    regularization: float = 1e-6,
) -> ComShift:
    """Move the CoM's ground projection to ``target_xy`` with the ``feet`` frames fixed.

    Parameters
    ----------
    robot : placo.RobotWrapper
        The robot at its start configuration (kinematics updated); moved in place.
    target_xy : array_like, shape (2,)
        Target of the CoM's x and y in the world [m].
    feet : sequence of str
        Frames held at their start poses (hard 6D frame tasks).
    upright : str or None
        Frame whose world orientation is kept (soft task, weight 1); ``None`` for none.
    active : sequence of str, optional
        Joints the solver may move (the others are masked); all joints by default.
    tol : float
        Stop when ``|c_xy - target_xy| < tol`` [m].
    max_iter : int
        Largest number of QP steps.
    regularization : float
        Weight of the regularization task (``epsilon`` above).

    Raises
    ------
    ShapeError
        If ``target_xy`` is not two finite numbers.
    UnknownNameError
        For a frame or joint the robot does not have.
    SolverError
        If the CoM does not reach the target within ``max_iter`` steps (out of reach with the
        feet fixed and the joint limits).
    """
    target = check_array("target_xy", target_xy, (2,))
    frames = list(robot.frame_names())
    for name in [*feet, *([upright] if upright is not None else [])]:
        if name not in frames:
            raise UnknownNameError("frame", name, frames)
    joints = list(robot.joint_names())
    moving = joints if active is None else list(active)
    for name in moving:
        if name not in joints:
            raise UnknownNameError("joint", name, joints)
    solver = placo.KinematicsSolver(robot)
    solver.enable_joint_limits(True)
    for name in feet:
        task = solver.add_frame_task(name, robot.get_T_world_frame(name).copy())
        task.configure(name, "hard", 1.0, 1.0)
    if upright is not None:
        orientation = solver.add_orientation_task(
            upright, robot.get_T_world_frame(upright)[:3, :3].copy())
        orientation.configure(upright, "soft", 1.0)
    com_task = solver.add_com_task(np.array([target[0], target[1], 0.0]))
    com_task.configure("com", "soft", 1.0)
    com_task.mask.set_axises("xy")
    solver.add_regularization_task(regularization)
    for name in joints:
        if name not in moving:
            solver.mask_dof(name)
    error = float(np.linalg.norm(robot.com_world()[:2] - target))
    steps = 0
    while error >= tol:
        if steps == max_iter:
            raise SolverError(
                f"the CoM did not reach {target.tolist()} in {max_iter} steps "
                f"(|error| = {error:.3g} m): out of reach with the feet fixed and the limits"
            )
        try:
            solver.solve(True)
        except RuntimeError as exc:
            raise SolverError(f"placo's kinematics QP failed: {exc}") from exc
        robot.update_kinematics()
        steps += 1
        error = float(np.linalg.norm(robot.com_world()[:2] - target))
    return ComShift({name: float(robot.get_joint(name)) for name in joints},
                    np.array(robot.get_T_world_fbase()), np.array(robot.com_world()), steps)
