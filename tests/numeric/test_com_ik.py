"""placo constrained IK: the CoM moves to its target while both feet stay where they were."""

from __future__ import annotations

import numpy as np
import placo
import pytest

from ocskills.core.exceptions import ShapeError, SolverError, UnknownNameError
from ocskills.numeric.com_ik import shift_com
from ocskills.numeric.placo_model import load_placo, set_placo_configuration
from ocskills.robots.hoap2 import NOMINAL_POSTURE, hoap2

SPEC = hoap2()
LEGS = [j for j in SPEC.joint_names if any(k in j for k in ("hip", "knee", "ankle"))]
FEET = ("left_sole", "right_sole")


def _standing_robot() -> placo.RobotWrapper:
    robot = load_placo(SPEC)
    base = np.eye(4)
    base[2, 3] = 0.2866
    set_placo_configuration(robot, base, NOMINAL_POSTURE)
    return robot


@pytest.mark.parametrize("offset", [(0.02, 0.0), (0.0, 0.03), (-0.015, -0.02)])
def test_com_reaches_its_target_with_the_feet_fixed(offset: tuple[float, float]) -> None:
    # feet poses unchanged to 1e-6 (hard tasks: about 1e-12 here), CoM x, y at the target to
    # 1e-9 m (the stopping tolerance), torso upright to 1e-6, leg joints inside their ranges,
    # the other joints untouched (masked)
    robot = _standing_robot()
    feet = {f: robot.get_T_world_frame(f).copy() for f in FEET}
    torso = robot.get_T_world_frame("torso")[:3, :3].copy()
    start = robot.com_world().copy()
    target = start[:2] + np.array(offset)
    result = shift_com(robot, target, active=LEGS)
    assert np.linalg.norm(result.com[:2] - target) < 1e-9
    np.testing.assert_allclose(robot.com_world(), result.com, atol=0)
    for name, pose in feet.items():
        np.testing.assert_allclose(robot.get_T_world_frame(name), pose, atol=1e-6)
    np.testing.assert_allclose(robot.get_T_world_frame("torso")[:3, :3], torso, atol=1e-6)
    lo, hi = SPEC.joint_limits
    q = np.array([result.joints[n] for n in SPEC.joint_names])
    assert np.all(q >= lo - 1e-9) and np.all(q <= hi + 1e-9)
    moved = {n for n in SPEC.joint_names if abs(q[SPEC.joint_names.index(n)]
                                                 - NOMINAL_POSTURE.get(n, 0.0)) > 1e-12}
    assert moved and moved <= set(LEGS)
    assert 0 < result.iterations <= 50


def test_unreachable_target_and_bad_names() -> None:
    robot = _standing_robot()
    target = robot.com_world()[:2] + np.array([0.3, 0.0])  # 30 cm: beyond the legs' reach
    with pytest.raises(SolverError, match="did not reach"):
        shift_com(robot, target, active=LEGS, max_iter=30)
    with pytest.raises(UnknownNameError, match="unknown frame 'nose'"):
        shift_com(robot, [0.0, 0.0], feet=("nose",))
    with pytest.raises(UnknownNameError, match="unknown joint 'tail'"):
        shift_com(robot, [0.0, 0.0], active=["tail"])
    with pytest.raises(ShapeError, match=r"target_xy must have shape \(2,\), got shape \(3,\)"):
        shift_com(robot, [0.0, 0.0, 0.0])
