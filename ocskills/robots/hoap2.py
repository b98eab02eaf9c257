"""A HOAP-2-like humanoid (Fujitsu HOAP-2, thesis ch. 6): 25 revolute joints on a floating pelvis.

Axes: x forward, y to the left, z up; at ``q = 0`` the robot stands straight with the arms
hanging down. The pelvis is the free-flyer root; the waist joint (``waist``, HOAP-2's "body"
joint, pitch) carries the torso with the arms and the neck. Per leg ``{side}_hip_yaw`` (z),
``{side}_hip_roll`` (x), ``{side}_hip_pitch`` (y) at the hip, ``{side}_knee`` (y),
``{side}_ankle_pitch`` (y) and ``{side}_ankle_roll`` (x) at the ankle; per arm
``{side}_shoulder_pitch`` (y), ``{side}_shoulder_roll`` (x), ``{side}_elbow_yaw`` (z, the
upper-arm rotation), ``{side}_elbow`` (y) and ``{side}_hand`` (y, the gripper); ``neck_yaw`` (z)
and ``neck_pitch`` (y). Every pitch axis is +y (right-hand rule): a positive angle swings a
hanging link backwards and tilts an upright one forwards, so a positive knee angle bends the knee,
a negative hip pitch lifts the leg forwards and a positive ``waist`` angle bends the torso
forwards. Roll angles are positive towards +y (outwards for the left limbs), yaw angles
counter-clockwise seen from above; the right side's roll and yaw ranges mirror the left's.

Lengths, masses, ranges, sole and servo torque are the public figures of issue 12; everything
else (how the masses split over the links, box sizes, the arm, hand and neck ranges, the neck
and head placement) is our choice; ``models/README.md`` has the table. Every inertia is that of
a box (:func:`~ocskills.robots.tree_elements.box_inertial`). Each sole has four corner frames
with touch sensors, a force sensor and a contact box (:func:`~ocskills.robots.biped.sole_parts`).
"""

from __future__ import annotations

import math
from typing import NamedTuple

from ocskills.core.exceptions import ConfigError
from ocskills.robots.biped import LegParts, both_legs, sole_parts
from ocskills.robots.tree_elements import (
    BodySpec,
    FrameSpec,
    InertialSpec,
    JointSpec,
    Vec3,
    box_inertial,
)
from ocskills.robots.tree_spec import TreeSpec

#: Servo torque [Nm] and velocity [rad/s] limits of every joint.
EFFORT, VELOCITY = 9.0, 6.0
#: Hip joints: sideways offset and depth below the waist joint [m].
HIP_Y, HIP_Z = 0.039, 0.055
#: Thigh and shank lengths [m].
THIGH, SHANK = 0.100, 0.100
#: Shoulders: sideways offset and height above the waist joint [m].
SHOULDER_Y, SHOULDER_Z = 0.0995, 0.09
#: Upper arm and forearm lengths [m].
UPPER_ARM, FOREARM = 0.101, 0.100
#: Neck joints above the waist joint [m] and hand frame below the hand joint [m] (our choices).
NECK_Z, HAND_TIP = 0.13, 0.04
#: Masses [kg]: public figures for the torso, pelvis, each leg, each arm and the head.
TORSO_MASS, PELVIS_MASS, LEG_MASS, ARM_MASS, HEAD_MASS = 2.38, 0.50, 1.26, 0.83, 0.09
#: Our split of a leg's mass over hip-yaw link, hip-roll link, thigh, shank, ankle link, foot.
LEG_SPLIT = (0.05, 0.10, 0.35, 0.35, 0.06, 0.35)
#: Our split of an arm's mass over shoulder link, shoulder-roll link, upper arm, forearm, hand.
ARM_SPLIT = (0.05, 0.10, 0.25, 0.28, 0.15)
#: Our split of the head's mass over neck link and head.
HEAD_SPLIT = (0.01, 0.08)


def _deg(lower: float, upper: float) -> tuple[float, float]:
    return math.radians(lower), math.radians(upper)


#: Position ranges [rad] of the left side; public figures for the legs and the waist, our choices
#: for the arms, hands and neck. Right roll and yaw ranges are mirrored (``-upper, -lower``).
RANGES: dict[str, tuple[float, float]] = {
    "hip_yaw": _deg(-31, 91),
    "hip_roll": _deg(-21, 31),
    "hip_pitch": _deg(-82, 71),
    "knee": _deg(-1, 130),
    "ankle_pitch": _deg(-61, 61),
    "ankle_roll": _deg(-25, 25),
    "waist": _deg(-1, 90),
    "shoulder_pitch": _deg(-180, 90),
    "shoulder_roll": _deg(-5, 95),
    "elbow_yaw": _deg(-90, 90),
    "elbow": _deg(-115, 1),
    "hand": _deg(-30, 30),
    "neck_yaw": _deg(-90, 90),
    "neck_pitch": _deg(-30, 60),
}
#: Joints whose range is mirrored on the right side.
MIRRORED = ("hip_yaw", "hip_roll", "ankle_roll", "shoulder_roll", "elbow_yaw")
X: Vec3 = (1.0, 0.0, 0.0)
Y: Vec3 = (0.0, 1.0, 0.0)
Z: Vec3 = (0.0, 0.0, 1.0)


class _Scale(NamedTuple):
    """Multipliers of the lengths, the masses and the servo torque limit."""

    length: float
    mass: float

    def vec(self, v: Vec3) -> Vec3:
        return (self.length * v[0], self.length * v[1], self.length * v[2])

    def joint(self, side: str, kind: str, axis: Vec3, xyz: Vec3 = (0.0, 0.0, 0.0)) -> JointSpec:
        lower, upper = RANGES[kind]
        if side == "right" and kind in MIRRORED:
            lower, upper = -upper, -lower
        name = f"{side}_{kind}" if side else kind
        return JointSpec(name, axis=axis, xyz=self.vec(xyz), lower=lower, upper=upper,
                         effort=EFFORT * self.mass * self.length, velocity=VELOCITY)

    def link(self, mass: float, size: Vec3, com: Vec3 = (0.0, 0.0, 0.0)) -> InertialSpec:
        return box_inertial(self.mass * mass, self.vec(size), self.vec(com))


def _leg(side: str, sign: int, k: _Scale) -> LegParts:
    """Bodies, sole frames, sole contact and sensors of one leg (``sign`` +1 left, -1 right)."""
    m = LEG_SPLIT
    p = f"{side}_"
    _joint, _link = k.joint, k.link
    bodies = [
        BodySpec(f"{p}hip_yaw_link", "pelvis",
                 _joint(side, "hip_yaw", Z, (0.0, sign * HIP_Y, -HIP_Z)),
                 _link(m[0], (0.03, 0.03, 0.02))),
        BodySpec(f"{p}hip_roll_link", f"{p}hip_yaw_link", _joint(side, "hip_roll", X),
                 _link(m[1], (0.04, 0.04, 0.04))),
        BodySpec(f"{p}thigh", f"{p}hip_roll_link", _joint(side, "hip_pitch", Y),
                 _link(m[2], (0.04, 0.05, THIGH), (0.0, 0.0, -THIGH / 2))),
        BodySpec(f"{p}shank", f"{p}thigh", _joint(side, "knee", Y, (0.0, 0.0, -THIGH)),
                 _link(m[3], (0.04, 0.05, SHANK), (0.0, 0.0, -SHANK / 2))),
        BodySpec(f"{p}ankle_link", f"{p}shank",
                 _joint(side, "ankle_pitch", Y, (0.0, 0.0, -SHANK)),
                 _link(m[4], (0.04, 0.04, 0.03))),
        BodySpec(f"{p}foot", f"{p}ankle_link", _joint(side, "ankle_roll", X),
                 _link(m[5], (0.095, 0.065, 0.03), (0.0, 0.0, -0.025))),
    ]
    frames, contacts, sensors = sole_parts(side, f"{p}foot", k.length)
    return bodies, frames, contacts, sensors


def _arm(side: str, sign: int, k: _Scale) -> tuple[list[BodySpec], list[FrameSpec]]:
    """Bodies and the hand frame of one arm (``sign`` +1 left, -1 right)."""
    m = ARM_SPLIT
    p = f"{side}_"
    _joint, _link = k.joint, k.link
    bodies = [
        BodySpec(f"{p}shoulder_link", "torso",
                 _joint(side, "shoulder_pitch", Y, (0.0, sign * SHOULDER_Y, SHOULDER_Z)),
                 _link(m[0], (0.03, 0.03, 0.03))),
        BodySpec(f"{p}upper_arm_roll_link", f"{p}shoulder_link", _joint(side, "shoulder_roll", X),
                 _link(m[1], (0.04, 0.04, 0.04))),
        BodySpec(f"{p}upper_arm", f"{p}upper_arm_roll_link", _joint(side, "elbow_yaw", Z),
                 _link(m[2], (0.04, 0.04, UPPER_ARM), (0.0, 0.0, -UPPER_ARM / 2))),
        BodySpec(f"{p}forearm", f"{p}upper_arm", _joint(side, "elbow", Y, (0.0, 0.0, -UPPER_ARM)),
                 _link(m[3], (0.04, 0.04, FOREARM), (0.0, 0.0, -FOREARM / 2))),
        BodySpec(f"{p}hand_link", f"{p}forearm", _joint(side, "hand", Y, (0.0, 0.0, -FOREARM)),
                 _link(m[4], (0.03, 0.05, 0.06), (0.0, 0.0, -0.03))),
    ]
    return bodies, [FrameSpec(f"{p}hand_tip", f"{p}hand_link", k.vec((0.0, 0.0, -HAND_TIP)))]


def hoap2(length_factor: float = 1.0, mass_factor: float = 1.0) -> TreeSpec:
    """The HOAP-2-like humanoid: 25 revolute joints, 7.15 kg, about 0.5 m tall.

    Bodies: ``pelvis`` (free-flyer root), ``torso`` (``waist``), per leg ``{side}_hip_yaw_link``,
    ``{side}_hip_roll_link``, ``{side}_thigh``, ``{side}_shank``, ``{side}_ankle_link``,
    ``{side}_foot``; per arm ``{side}_shoulder_link``, ``{side}_upper_arm_roll_link``,
    ``{side}_upper_arm``, ``{side}_forearm``, ``{side}_hand_link``; ``neck_link`` and ``head``.
    Frames: ``{side}_sole``, ``{side}_sole_{front,back}_{left,right}``, ``{side}_hand_tip``,
    ``torso_top`` (at the neck joints). With ``q = 0`` the soles are
    ``HIP_Z + THIGH + SHANK + SOLE_DEPTH = 0.2955`` m below the pelvis origin.

    Parameters
    ----------
    length_factor : float
        Multiplies every length (joint and frame placements, box sizes, the soles and their
        sensors), > 0 (thesis Sec. 6.4.3).
    mass_factor : float
        Multiplies every mass, > 0; the inertias follow from the scaled boxes and masses.
        The servo torque limit is multiplied by ``mass_factor * length_factor``, the scale of
        the gravity torques, so that a scaled robot can hold itself as the original does.

    Raises
    ------
    ConfigError
        If a factor is not a finite number > 0.
    """
    for name, factor in (("length_factor", length_factor), ("mass_factor", mass_factor)):
        if not (math.isfinite(factor) and factor > 0):
            raise ConfigError(f"hoap2: {name} must be a finite number > 0, got {factor!r}")
    k = _Scale(float(length_factor), float(mass_factor))
    _joint, _link = k.joint, k.link
    bodies = [
        BodySpec("pelvis", inertial=_link(PELVIS_MASS, (0.06, 0.12, 0.05), (0.0, 0.0, -0.02))),
        BodySpec("torso", "pelvis",
                 _joint("", "waist", Y),
                 _link(TORSO_MASS, (0.08, 0.16, 0.13), (0.0, 0.0, 0.065))),
    ]
    frames = [FrameSpec("torso_top", "torso", k.vec((0.0, 0.0, NECK_Z)))]
    leg_bodies, leg_frames, contacts, sensors = both_legs(lambda side, sign: _leg(side, sign, k))
    bodies += leg_bodies
    frames += leg_frames
    for side, sign in (("left", 1), ("right", -1)):
        b, f = _arm(side, sign, k)
        bodies += b
        frames += f
    bodies += [
        BodySpec("neck_link", "torso", _joint("", "neck_yaw", Z, (0.0, 0.0, NECK_Z)),
                 _link(HEAD_SPLIT[0], (0.02, 0.02, 0.02))),
        BodySpec("head", "neck_link", _joint("", "neck_pitch", Y),
                 _link(HEAD_SPLIT[1], (0.06, 0.06, 0.06), (0.0, 0.0, 0.03))),
    ]
    scaled = (length_factor, mass_factor) != (1.0, 1.0)
    return TreeSpec(
        f"hoap2_l{length_factor:g}_m{mass_factor:g}" if scaled else "hoap2", tuple(bodies),
        tuple(frames), tuple(contacts), tuple(sensors),
        floating_base=True,
        description="HOAP-2-like humanoid of ch. 6 (25 joints, 7.15 kg; public figures of "
                    "issue 12, box inertias)" + (f", lengths x {length_factor:g}, masses x "
                                                 f"{mass_factor:g}" if scaled else ""),
    )


#: The nominal standing posture [rad] (joints not named are 0): knees bent by 0.6 rad, hips and
#: ankles pitched by -0.3 rad so that the torso stays upright and the soles flat under the hips.
NOMINAL_POSTURE: dict[str, float] = {
    f"{side}_{kind}": value
    for side in ("left", "right")
    for kind, value in (("hip_pitch", -0.3), ("knee", 0.6), ("ankle_pitch", -0.3))
}

#: The initial posture of the synergies (thesis Fig. 6.5-A: arms spread to avoid self collision):
#: :data:`NOMINAL_POSTURE` with the shoulders rolled 0.5 rad outwards (our choice of angle).
SYNERGY_POSTURE: dict[str, float] = {
    **NOMINAL_POSTURE, "left_shoulder_roll": 0.5, "right_shoulder_roll": -0.5,
}
