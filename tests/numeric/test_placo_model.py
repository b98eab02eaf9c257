"""placo's RobotWrapper of the floating-base tree equals Pinocchio's model."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ModelError, UnknownNameError
from ocskills.experiments.validation.models_crosscheck import random_tree_qpos
from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.numeric.placo_model import load_placo, set_placo_configuration
from ocskills.robots.biped import small_biped
from ocskills.robots.floating_base import joint_permutation, pinocchio_from_mujoco_q
from ocskills.robots.hoap2 import hoap2
from ocskills.robots.tree_spec import TreeSpec

SEED = 7
SPEC = small_biped()


@pytest.mark.parametrize("spec", [SPEC, hoap2()], ids=lambda s: s.name)
def test_placo_com_frames_and_mass_matrix_equal_pinocchio(spec: TreeSpec) -> None:
    # the same URDF loaded twice with a free-flyer: CoM, every frame pose and the mass matrix
    # agree to round-off (1e-12) at seeded random configurations set by name in placo
    pino = PinocchioModel.from_spec(spec)
    robot = load_placo(spec)
    perm = joint_permutation(spec.joint_names, pino.joint_names)
    rng = np.random.default_rng(SEED)
    for _ in range(5):
        q = pinocchio_from_mujoco_q(random_tree_qpos(spec, rng), perm)
        base = pino.frame_placement("pelvis", q)
        set_placo_configuration(robot, base, dict(zip(pino.joint_names, q[7:], strict=True)))
        np.testing.assert_allclose(robot.com_world(), pino.com(q), atol=1e-12)
        for frame in spec.frame_names:
            np.testing.assert_allclose(robot.get_T_world_frame(frame),
                                       pino.frame_placement(frame, q), atol=1e-12)
        names = list(robot.joint_names())
        order = np.concatenate([np.arange(6), 6 + joint_permutation(names, pino.joint_names)])
        np.testing.assert_allclose(robot.mass_matrix()[np.ix_(order, order)],
                                   pino.mass_matrix(q), atol=1e-12)
    with pytest.raises(UnknownNameError, match="unknown joint 'elbow'"):
        set_placo_configuration(robot, np.eye(4), {"elbow": 0.0})


def test_pinocchio_floating_base_model() -> None:
    pino = PinocchioModel.from_spec(SPEC)
    assert (pino.nq, pino.nv, pino.n_joints, pino.n_u) == (16, 15, 9, 9)
    assert sorted(pino.joint_names) == sorted(SPEC.joint_names)
    s = pino.actuation_matrix
    assert s.shape == (15, 9) and not s[:6].any()
    np.testing.assert_array_equal(s[6:], np.eye(9))
    q = pinocchio_from_mujoco_q(random_tree_qpos(SPEC, np.random.default_rng(SEED)),
                                joint_permutation(SPEC.joint_names, pino.joint_names))
    pose = pino.frame_placement("left_sole", q)
    np.testing.assert_allclose(pose[:3, 3], pino.frame_position("left_sole", q), atol=0)
    np.testing.assert_allclose(pose[:3, :3].T @ pose[:3, :3], np.eye(3), atol=1e-12)
    # the total mass is what the CoM is weighted by: M[:3, :3] = m R^T R = m I in body axes
    np.testing.assert_allclose(pino.mass_matrix(q)[:3, :3], SPEC.total_mass * np.eye(3),
                               atol=1e-12)
    with pytest.raises(ModelError, match="fixed-base models"):
        pino.state_derivative(np.zeros(31), np.zeros(9))
