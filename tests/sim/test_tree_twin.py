"""MuJoCo twin of a kinematic tree: Pinocchio cross-check, contacts, sensors, servos."""

from __future__ import annotations

import mujoco
import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.experiments.validation.models_crosscheck import compare_tree, random_tree_qpos
from ocskills.robots.biped import SOLE_DEPTH, small_biped
from ocskills.robots.catalog import robot_spec
from ocskills.robots.hoap2 import hoap2
from ocskills.robots.tree_spec import TreeSpec
from ocskills.sim.tree_twin import TreeTwin
from ocskills.sim.twin import MujocoTwin

SEED = 5
SPEC = small_biped()
#: Height of the pelvis origin above the soles with straight legs [m] (0.055 + 0.1 + 0.1 + depth).
STANDING_HEIGHT = 0.055 + 0.10 + 0.10 + SOLE_DEPTH


@pytest.mark.parametrize("spec", [SPEC, hoap2()], ids=lambda s: s.name)
def test_pinocchio_and_mujoco_agree_on_the_floating_tree(spec: TreeSpec) -> None:
    # mass matrix and CoM Jacobian in MuJoCo's velocity coordinates, CoM, all frame poses:
    # tolerance 1e-9 absolute (DESIGN.md); both compute the same quantities, typically 1e-15
    errors = compare_tree(spec, np.random.default_rng(SEED), n_states=10)
    assert set(errors) == {"mass_matrix", "com", "com_jacobian", "frame_pose"}
    for key, err in errors.items():
        assert 0.0 <= err < 1e-9, key


def test_model_layout() -> None:
    twin = TreeTwin.from_spec(SPEC)
    m = twin.model
    assert (twin.nq, twin.nv, m.nu) == (16, 15, 9)
    assert m.joint(0).name == "root" and m.jnt_type[0] == mujoco.mjtJoint.mjJNT_FREE
    assert twin.joint_names == SPEC.joint_names
    assert float(np.sum(m.body_mass)) == pytest.approx(SPEC.total_mass, abs=1e-12)
    names = {m.sensor(i).name for i in range(m.nsensor)}
    assert names == {s.name for s in SPEC.sensors} | {"com"}
    assert {m.geom(i).name for i in range(m.ngeom)} == {"floor", "left_sole_box", "right_sole_box"}
    # the sole box's bottom face is the sole frame: its center 5 mm above it, same axes
    qpos = random_tree_qpos(SPEC, np.random.default_rng(SEED))
    sole = twin.frame_placement("left_sole", qpos)
    d = twin._position(qpos)
    box = d.geom("left_sole_box")
    np.testing.assert_allclose(box.xpos, sole[:3, 3] + sole[:3, 2] * 0.005, atol=1e-12)
    np.testing.assert_allclose(np.array(box.xmat).reshape(3, 3), sole[:3, :3], atol=1e-12)
    with pytest.raises(UnknownNameError, match="unknown frame 'nose'"):
        twin.frame_placement("nose", qpos)


def test_standing_still_the_touch_sensors_carry_the_weight() -> None:
    # straight legs on the floor, servos holding q = 0 for 1 s (dt 2 ms): the 8 corner touch
    # sensors sum to m g and both feet carry half of it (tolerance 1e-6 relative: a static
    # equilibrium of MuJoCo's soft contacts); the robot does not move (1e-3 m)
    twin = TreeTwin.from_spec(SPEC, dt=0.002, servo_kp=20.0)
    qpos = twin.neutral()
    qpos[2] = STANDING_HEIGHT
    twin.set_state(qpos)
    for _ in range(500):
        twin.step(np.zeros(9))
    readings = twin.sensors()
    weight = SPEC.total_mass * SPEC.gravity
    feet = [sum(float(v[0]) for k, v in readings.items() if k.startswith(side) and
                k.endswith("_touch")) for side in ("left", "right")]
    assert sum(feet) == pytest.approx(weight, rel=1e-6)
    assert feet[0] == pytest.approx(weight / 2, rel=1e-6)
    assert np.max(np.abs(twin.data.qpos[:3] - qpos[:3])) < 1e-3
    # the force sensor at the sole measures what the foot gets from the shank: the foot's
    # share of the weight minus its own weight, along the sole's z axis
    foot_weight = 0.3 * SPEC.gravity
    assert abs(readings["left_sole_force"][2]) == pytest.approx(weight / 2 - foot_weight,
                                                                 rel=1e-6)
    np.testing.assert_allclose(readings["com"], twin.com(twin.data.qpos), atol=1e-12)


def test_servos_and_motors() -> None:
    servo = TreeTwin.from_spec(SPEC, servo_kp=20.0, servo_kv=0.5)
    m = servo.model
    knee = m.actuator("left_knee")
    np.testing.assert_array_equal(knee.ctrlrange, [-0.02, 2.27])
    np.testing.assert_array_equal(knee.forcerange, [-9.0, 9.0])
    assert knee.gainprm[0] == 20.0 and knee.biasprm[1] == -20.0 and knee.biasprm[2] == -0.5
    motor = TreeTwin.from_spec(SPEC).model.actuator("left_knee")
    np.testing.assert_array_equal(motor.ctrlrange, [-9.0, 9.0])
    assert motor.gainprm[0] == 1.0 and motor.biasprm[1] == 0.0
    with pytest.raises(ConfigError, match="servo_kp must be a positive gain"):
        TreeTwin.from_spec(SPEC, servo_kp=0.0)


def test_fixed_base_tree_equals_the_planar_twin() -> None:
    # a planar chain loaded as a tree gives the chain twin's mass matrix and CoM (round-off,
    # 1e-12): the same URDF, no free joint
    chain = robot_spec("balancer4")
    tree_twin = TreeTwin.from_spec(chain.to_tree(), dt=0.01)
    chain_twin = MujocoTwin.from_spec(chain, dt=0.01)
    q = random_tree_qpos(chain.to_tree(), np.random.default_rng(SEED))
    assert tree_twin.nq == chain.n_joints
    np.testing.assert_allclose(tree_twin.mass_matrix(q), chain_twin.mass_matrix(q), atol=1e-12)
    np.testing.assert_allclose(tree_twin.com(q), chain_twin.com(q), atol=1e-12)
