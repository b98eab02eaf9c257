"""The scaled HOAP-2 (thesis Sec. 6.4.3): one description, every model sees the scaled robot."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments.validation.models_crosscheck import compare_tree, random_tree_qpos
from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.numeric.placo_model import load_placo, set_placo_configuration
from ocskills.robots.floating_base import pinocchio_from_mujoco_q
from ocskills.robots.hoap2 import hoap2
from ocskills.sim.tree_twin import TreeTwin

#: Length factor and mass factor (the masses of a body grown at constant density: f^3).
F = 1.7
M = F ** 3


def test_scaled_mass_and_com_in_pinocchio_and_mujoco() -> None:
    # At seeded random postures (base included): the total mass is M times 7.15 kg in Pinocchio
    # and MuJoCo (1e-12 relative); the CoM of the scaled robot is F times the original's when
    # the base position is scaled too (a similarity about the world origin; 1e-12 m); the sole
    # corners (frames) scale the same way; Pinocchio and MuJoCo agree on the scaled robot's
    # mass matrix, CoM, CoM Jacobian and frame poses (1e-9, DESIGN.md)
    base, scaled = hoap2(), hoap2(F, M)
    rng = np.random.default_rng(11)
    pin_base, pin_scaled = PinocchioModel.from_spec(base), PinocchioModel.from_spec(scaled)
    twin, twin_base = TreeTwin.from_spec(scaled), TreeTwin.from_spec(base)
    assert float(np.sum(twin.model.body_mass)) == pytest.approx(M * 7.15, rel=1e-12)
    assert scaled.total_mass == pytest.approx(M * base.total_mass, rel=1e-12)
    for _ in range(3):
        qpos = random_tree_qpos(base, rng)
        q = pinocchio_from_mujoco_q(qpos)
        q_scaled = q.copy()
        q_scaled[:3] *= F
        qpos_scaled = qpos.copy()
        qpos_scaled[:3] *= F
        np.testing.assert_allclose(pin_scaled.com(q_scaled), F * pin_base.com(q), atol=1e-12)
        np.testing.assert_allclose(twin.com(qpos_scaled), F * twin_base.com(qpos), atol=1e-12)
        for frame in ("left_sole_front_left", "right_sole_back_right", "left_hand_tip"):
            np.testing.assert_allclose(pin_scaled.frame_position(frame, q_scaled),
                                       F * pin_base.frame_position(frame, q), atol=1e-12)
    errors = compare_tree(scaled, np.random.default_rng(3), n_states=5)
    for key, err in errors.items():
        assert 0.0 <= err < 1e-9, key


def test_scaled_inertia_and_servo_torque() -> None:
    # mass matrix at the same joint angles: the base's translational block scales with M, the
    # joints' block with M F^2 (box inertias m l^2 and point masses at F-times lever arms;
    # 1e-12 relative); the servo torque limit with M F (the gravity torques) in MuJoCo
    base, scaled = hoap2(), hoap2(F, M)
    q = pinocchio_from_mujoco_q(random_tree_qpos(base, np.random.default_rng(2)))
    mb = PinocchioModel.from_spec(base).mass_matrix(q)
    ms = PinocchioModel.from_spec(scaled).mass_matrix(q)
    np.testing.assert_allclose(ms[:3, :3], M * mb[:3, :3], rtol=1e-12)
    np.testing.assert_allclose(ms[6:, 6:], M * F ** 2 * mb[6:, 6:], rtol=1e-12, atol=1e-15)
    twin = TreeTwin.from_spec(scaled, servo_kp=10.0)
    np.testing.assert_allclose(twin.model.actuator("left_knee").forcerange, [-9.0 * M * F,
                                                                             9.0 * M * F])


def test_placo_sees_the_scaled_robot() -> None:
    # placo loads the same URDF: CoM and sole poses at a posture match Pinocchio's (1e-12 m)
    scaled = hoap2(F, M)
    robot = load_placo(scaled)
    joints = {"left_knee": 0.6, "right_hip_pitch": -0.3, "waist": 0.2}
    set_placo_configuration(robot, np.eye(4), joints)
    pin_model = PinocchioModel.from_spec(scaled)
    q = np.zeros(pin_model.nq)
    q[6] = 1.0  # identity quaternion (x, y, z, w)
    names = scaled.joint_names
    iq = [pin_model.model.joints[pin_model.model.getJointId(n)].idx_q for n in names]
    for name, value in joints.items():
        q[iq[names.index(name)]] = value
    np.testing.assert_allclose(np.array(robot.com_world()), pin_model.com(q), atol=1e-12)
    np.testing.assert_allclose(np.array(robot.get_T_world_frame("left_sole"))[:3, 3],
                               pin_model.frame_position("left_sole", q), atol=1e-12)


def test_scale_factors_must_be_positive() -> None:
    with pytest.raises(ConfigError, match="length_factor must be a finite number > 0"):
        hoap2(0.0)
    with pytest.raises(ConfigError, match="mass_factor must be a finite number > 0"):
        hoap2(1.0, float("nan"))
    assert hoap2(1.0, 1.0).name == "hoap2" and hoap2(2.0, 8.0).name == "hoap2_l2_m8"
