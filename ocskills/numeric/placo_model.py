"""placo's ``RobotWrapper`` of a robot description (placo always adds a floating base).

placo loads URDF files, so the spec's URDF is written to a temporary directory for the load and
removed afterwards. Its configuration follows Pinocchio's free-flyer convention
(:mod:`ocskills.robots.floating_base`); set it by name with :func:`set_placo_configuration`.
"""

from __future__ import annotations

import tempfile
from collections.abc import Mapping
from pathlib import Path

import numpy as np
import placo

from ocskills.core.exceptions import ModelError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.robots.tree_spec import TreeSpec


def load_placo(spec: TreeSpec) -> placo.RobotWrapper:
    """The placo ``RobotWrapper`` of ``spec`` (its ``to_urdf()``, gravity ``spec.gravity``).

    Raises
    ------
    ModelError
        If placo cannot load the URDF.
    """
    with tempfile.TemporaryDirectory(prefix="ocskills_placo_") as tmp:
        path = Path(tmp) / "robot.urdf"
        path.write_text(spec.to_urdf(), encoding="utf-8")
        try:
            robot = placo.RobotWrapper(str(path))
        except RuntimeError as exc:
            raise ModelError(f"placo cannot load the URDF of {spec.name!r}: {exc}") from exc
    robot.set_gravity(np.array([0.0, 0.0, -float(spec.gravity)]))
    return robot


def set_placo_configuration(
    robot: placo.RobotWrapper, base_pose: FloatArray, joints: Mapping[str, float]
) -> None:
    """Set the floating-base pose (4, 4) and the joint angles [rad] by name; update kinematics.

    Raises
    ------
    UnknownNameError
        For a joint name the robot does not have.
    """
    names = list(robot.joint_names())
    for name, value in joints.items():
        if name not in names:
            raise UnknownNameError("joint", name, names)
        robot.set_joint(name, float(value))
    robot.set_T_world_fbase(check_array("base_pose", base_pose, (4, 4)))
    robot.update_kinematics()
