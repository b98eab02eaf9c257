"""Free-flyer conventions: MuJoCo's and Pinocchio's coordinates converted, checked by both."""

from __future__ import annotations

import mujoco
import numpy as np
import pinocchio as pin
import pytest

from ocskills.core.exceptions import ShapeError, UnknownNameError
from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.biped import small_biped
from ocskills.robots.floating_base import (
    joint_permutation,
    mujoco_from_pinocchio_q,
    mujoco_from_pinocchio_v,
    pinocchio_from_mujoco_q,
    pinocchio_from_mujoco_v,
    quat_matrix,
    velocity_map,
)
from ocskills.sim.tree_twin import TreeTwin

SEED = 11


def _random_qpos(rng: np.random.Generator, n: int) -> np.ndarray:
    quat = rng.normal(size=4)
    return np.concatenate([rng.normal(size=3), quat / np.linalg.norm(quat), rng.normal(size=n)])


def test_quat_matrix_equals_mujoco() -> None:
    # same rotation as mju_quat2Mat, to round-off (1e-15); also for a non-unit quaternion
    rng = np.random.default_rng(SEED)
    for _ in range(20):
        quat = rng.normal(size=4)
        ref = np.zeros(9)
        mujoco.mju_quat2Mat(ref, quat / np.linalg.norm(quat))
        np.testing.assert_allclose(quat_matrix(quat), ref.reshape(3, 3), atol=1e-15)


def test_configuration_round_trip_and_quaternion_order() -> None:
    rng = np.random.default_rng(SEED)
    perm = np.array([2, 0, 1])
    qpos = _random_qpos(rng, 3)
    q = pinocchio_from_mujoco_q(qpos, perm)
    # Pinocchio stores (x, y, z, w), MuJoCo (w, x, y, z); joint k of Pinocchio is perm[k]
    np.testing.assert_array_equal(q[3:7], qpos[[4, 5, 6, 3]])
    np.testing.assert_array_equal(q[7:], qpos[7:][perm])
    np.testing.assert_array_equal(mujoco_from_pinocchio_q(q, perm), qpos)
    qvel = rng.normal(size=9)
    v = pinocchio_from_mujoco_v(qpos, qvel, perm)
    np.testing.assert_allclose(mujoco_from_pinocchio_v(qpos, v, perm), qvel, atol=1e-15)
    t = velocity_map(qpos, perm)
    np.testing.assert_allclose(t @ t.T, np.eye(9), atol=1e-15)  # T is orthogonal


def test_velocity_map_gives_the_same_frame_velocities() -> None:
    # MuJoCo's qvel and Pinocchio's v = T qvel move every frame identically: linear velocity of
    # the frame origin and angular velocity, both in world axes (mj_objectVelocity vs
    # pin.getFrameVelocity LOCAL_WORLD_ALIGNED), to round-off (1e-12) at seeded random states
    spec = small_biped()
    pino, twin = PinocchioModel.from_spec(spec), TreeTwin.from_spec(spec)
    perm = joint_permutation(twin.joint_names, pino.joint_names)
    rng = np.random.default_rng(SEED)
    world = pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
    for _ in range(5):
        qpos = _random_qpos(rng, spec.n_joints)
        qvel = rng.normal(size=twin.nv)
        twin.set_state(qpos, qvel)
        q = pinocchio_from_mujoco_q(qpos, perm)
        v = pinocchio_from_mujoco_v(qpos, qvel, perm)
        pin.forwardKinematics(pino.model, pino.data, q, v)
        pin.updateFramePlacements(pino.model, pino.data)
        wrong = np.concatenate([qvel[:6], v[6:]])  # linear velocity left in world axes
        misses = 0.0
        for frame in ("pelvis", *spec.frame_names):
            res = np.zeros(6)  # MuJoCo: [angular, linear]
            obj = mujoco.mjtObj.mjOBJ_BODY if frame == "pelvis" else mujoco.mjtObj.mjOBJ_SITE
            oid = mujoco.mj_name2id(twin.model, obj, frame)
            mujoco.mj_objectVelocity(twin.model, twin.data, obj, oid, res, 0)
            fid = pino.model.getFrameId(frame)
            vel = pin.getFrameVelocity(pino.model, pino.data, fid, world)
            np.testing.assert_allclose(vel.linear, res[3:], atol=1e-12)
            np.testing.assert_allclose(vel.angular, res[:3], atol=1e-12)
            pin.forwardKinematics(pino.model, pino.data, q, wrong)
            wrong_lin = pin.getFrameVelocity(pino.model, pino.data, fid, world).linear
            misses = max(misses, float(np.max(np.abs(wrong_lin - res[3:]))))
            pin.forwardKinematics(pino.model, pino.data, q, v)
        assert misses > 1e-3  # the test can tell the conventions apart


def test_errors() -> None:
    with pytest.raises(UnknownNameError, match="unknown joint 'c'"):
        joint_permutation(["a", "b"], ["a", "c"])
    with pytest.raises(ValueError, match="not permutations"):
        joint_permutation(["a", "b"], ["a", "a"])
    with pytest.raises(ShapeError,
                       match=r"qpos \(7 free-flyer \+ n joint coordinates\) must have shape"):
        pinocchio_from_mujoco_q(np.zeros(5))
    with pytest.raises(ValueError, match="permutation of range"):
        velocity_map(_random_qpos(np.random.default_rng(0), 2), np.array([0, 0]))
