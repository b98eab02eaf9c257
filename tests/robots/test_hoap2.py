"""The HOAP-2-like humanoid: the public figures of issue 12 in its description."""

from __future__ import annotations

import math

import numpy as np
import pinocchio as pin
import pytest

from ocskills.numeric.pinocchio_model import PinocchioModel
from ocskills.robots.catalog import tree_robot_names, tree_robot_spec
from ocskills.robots.hoap2 import NOMINAL_POSTURE, hoap2
from ocskills.robots.tree_elements import box_inertial

SPEC = hoap2()
SIDES = ("left", "right")


def _q0() -> np.ndarray:
    """Pinocchio configuration: base at the origin, upright, joints at 0."""
    return np.concatenate([np.zeros(3), [0.0, 0.0, 0.0, 1.0], np.zeros(SPEC.n_joints)])


def test_joints_and_catalogue() -> None:
    assert "hoap2" in tree_robot_names()
    assert tree_robot_spec("hoap2") == SPEC
    assert SPEC.floating_base and SPEC.n_joints == 25
    leg = ("hip_yaw", "hip_roll", "hip_pitch", "knee", "ankle_pitch", "ankle_roll")
    arm = ("shoulder_pitch", "shoulder_roll", "elbow_yaw", "elbow", "hand")
    expected = {f"{s}_{j}" for s in SIDES for j in leg + arm} | {"waist", "neck_yaw", "neck_pitch"}
    assert set(SPEC.joint_names) == expected
    assert all(j.effort == 9.0 for j in SPEC.joints)  # servo torque about 9 Nm
    assert set(NOMINAL_POSTURE) <= expected


def test_masses_are_the_public_figures() -> None:
    # per group of bodies, to round-off (1e-12 kg): torso 2.38, pelvis 0.50, each leg 1.26,
    # each arm 0.83, head 0.09; 7.15 kg in all (the 7.16 is the rounded sum)
    mass = {b.name: b.inertial.mass for b in SPEC.bodies if b.inertial is not None}
    leg = ("hip_yaw_link", "hip_roll_link", "thigh", "shank", "ankle_link", "foot")
    arm = ("shoulder_link", "upper_arm_roll_link", "upper_arm", "forearm", "hand_link")
    assert mass["torso"] == 2.38 and mass["pelvis"] == 0.50
    for side in SIDES:
        assert sum(mass[f"{side}_{b}"] for b in leg) == pytest.approx(1.26, abs=1e-12)
        assert sum(mass[f"{side}_{b}"] for b in arm) == pytest.approx(0.83, abs=1e-12)
    assert mass["neck_link"] + mass["head"] == pytest.approx(0.09, abs=1e-12)
    assert SPEC.total_mass == pytest.approx(7.15, abs=1e-12)
    # every inertia is a box's: the torso's is that of its 8 x 16 x 13 cm box
    torso = next(b for b in SPEC.bodies if b.name == "torso").inertial
    assert torso == box_inertial(2.38, (0.08, 0.16, 0.13), (0.0, 0.0, 0.065))


def test_geometry_is_the_public_figures() -> None:
    # joint and frame positions at q = 0 from Pinocchio (round-off, 1e-12 m): hips 3.9 cm
    # sideways and 5.5 cm below the waist joint, thigh and shank 10 cm, sole 4.05 cm below the
    # ankle and 9.5 x 6.5 cm, shoulders 9.95 cm sideways and 9 cm above the waist, upper arm
    # 10.1 cm, forearm 10 cm
    pino = PinocchioModel.from_spec(SPEC)
    pin_data = pino.data
    pin.forwardKinematics(pino.model, pin_data, _q0())

    def joint(name: str) -> np.ndarray:
        return np.array(pin_data.oMi[pino.model.getJointId(name)].translation)

    tol = 1e-12
    waist = joint("waist")
    for side, sign in (("left", 1.0), ("right", -1.0)):
        np.testing.assert_allclose(joint(f"{side}_hip_pitch") - waist, [0, sign * 0.039, -0.055],
                                   atol=tol)
        np.testing.assert_allclose(joint(f"{side}_hip_yaw"), joint(f"{side}_hip_pitch"), atol=tol)
        np.testing.assert_allclose(joint(f"{side}_hip_pitch") - joint(f"{side}_knee"),
                                   [0, 0, 0.100], atol=tol)
        np.testing.assert_allclose(joint(f"{side}_knee") - joint(f"{side}_ankle_pitch"),
                                   [0, 0, 0.100], atol=tol)
        np.testing.assert_allclose(joint(f"{side}_ankle_roll"), joint(f"{side}_ankle_pitch"),
                                   atol=tol)
        sole = pino.frame_position(f"{side}_sole", _q0())
        np.testing.assert_allclose(joint(f"{side}_ankle_roll") - sole, [0, 0, 0.0405], atol=tol)
        corners = np.stack([pino.frame_position(f"{side}_sole_{c}", _q0()) for c in
                            ("front_left", "front_right", "back_left", "back_right")])
        np.testing.assert_allclose(np.ptp(corners, axis=0), [0.095, 0.065, 0.0], atol=tol)
        np.testing.assert_allclose(joint(f"{side}_shoulder_pitch") - waist,
                                   [0, sign * 0.0995, 0.09], atol=tol)
        np.testing.assert_allclose(joint(f"{side}_shoulder_pitch") - joint(f"{side}_elbow"),
                                   [0, 0, 0.101], atol=tol)
        np.testing.assert_allclose(joint(f"{side}_elbow") - joint(f"{side}_hand"),
                                   [0, 0, 0.100], atol=tol)
    # the double-support polygon: 9.5 cm forward x 14.3 cm sideways (outer sole edges)
    corners = np.stack([pino.frame_position(f, _q0()) for f in SPEC.frame_names
                        if "_sole_" in f])
    np.testing.assert_allclose(np.ptp(corners[:, :2], axis=0), [0.095, 0.143], atol=tol)


def test_ranges_are_the_public_figures() -> None:
    # degrees converted exactly (math.radians); roll and yaw mirrored on the right side
    joints = {j.name: (j.lower, j.upper) for j in SPEC.joints}
    public = {"hip_yaw": (-31, 91), "hip_roll": (-21, 31), "hip_pitch": (-82, 71),
              "knee": (-1, 130), "ankle_pitch": (-61, 61), "ankle_roll": (-25, 25)}
    for kind, (lo, hi) in public.items():
        assert joints[f"left_{kind}"] == (math.radians(lo), math.radians(hi))
        mirrored = kind in ("hip_yaw", "hip_roll", "ankle_roll")
        right = (-math.radians(hi), -math.radians(lo)) if mirrored else joints[f"left_{kind}"]
        assert joints[f"right_{kind}"] == right
    assert joints["waist"] == (math.radians(-1), math.radians(90))


def test_sole_sensors_at_the_corners() -> None:
    touch = [s for s in SPEC.sensors if s.kind == "touch"]
    assert len(touch) == 8
    assert {s.frame for s in touch} == {f"{side}_sole_{c}" for side in SIDES for c in
                                        ("front_left", "front_right", "back_left", "back_right")}
    assert {c.name: c.size for c in SPEC.contacts} == {
        f"{side}_sole_box": (0.095, 0.065, 0.01) for side in SIDES}


def test_nominal_posture_keeps_torso_upright_and_soles_flat() -> None:
    # knees bent, hips and ankles pitched back: the soles are level and under the hips (1e-12)
    pino = PinocchioModel.from_spec(SPEC)
    q = _q0()
    for name, value in NOMINAL_POSTURE.items():
        q[7 + pino.joint_names.index(name)] = value
    for side in SIDES:
        sole = pino.frame_placement(f"{side}_sole", q)
        np.testing.assert_allclose(sole[:3, :3], np.eye(3), atol=1e-12)
        np.testing.assert_allclose(sole[0, 3], 0.0, atol=1e-12)
        assert sole[2, 3] == pytest.approx(-(0.055 + 0.2 * math.cos(0.3) + 0.0405), abs=1e-12)
