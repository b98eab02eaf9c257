"""A small floating-base biped: the test tree of the robot descriptions (not a thesis robot).

Pelvis on a free-flyer; a torso on a waist (yaw) joint; two legs of hip roll, hip pitch, knee and
ankle pitch; feet with a sole frame, four sole-corner frames with touch sensors, a sole contact box
and a force sensor at the sole. Sizes are rounded HOAP-2-like figures; every inertia is that of a
box (:func:`~ocskills.robots.tree_spec.box_inertial`). It serves the cross-checks of Pinocchio,
placo and MuJoCo on a tree with a floating base and rotated frames.
"""

from __future__ import annotations

from collections.abc import Callable

from ocskills.robots.tree_elements import (
    BodySpec,
    ContactBoxSpec,
    FrameSpec,
    JointSpec,
    SensorSpec,
    box_inertial,
)
from ocskills.robots.tree_spec import TreeSpec

#: Sole size (forward x sideways) [m] and the height of the sole below the ankle [m].
SOLE_SIZE = (0.095, 0.065)
SOLE_DEPTH = 0.0405
#: Thickness of the sole contact box [m].
SOLE_THICKNESS = 0.01
#: Torque [Nm] and velocity [rad/s] limits of every joint.
EFFORT, VELOCITY = 9.0, 6.0
#: Corner names and their (forward, left) signs.
CORNERS = {"front_left": (1, 1), "front_right": (1, -1), "back_left": (-1, 1),
           "back_right": (-1, -1)}

#: Parts of one leg: bodies, frames, contact boxes, sensors.
LegParts = tuple[list[BodySpec], list[FrameSpec], list[ContactBoxSpec], list[SensorSpec]]


def _joint(name: str, axis: tuple[float, float, float], xyz: tuple[float, float, float],
           lower: float, upper: float) -> JointSpec:
    return JointSpec(name, axis=axis, xyz=xyz, lower=lower, upper=upper, effort=EFFORT,
                     velocity=VELOCITY)


def _leg(side: str, sign: int) -> LegParts:
    """Bodies, frames, sole contact and sensors of one leg (``sign`` +1 left, -1 right)."""
    p = f"{side}_"
    bodies = [
        BodySpec(f"{p}hip", "pelvis",
                 _joint(f"{p}hip_roll", (1.0, 0.0, 0.0), (0.0, sign * 0.039, -0.055),
                        -0.37 if sign > 0 else -0.54, 0.54 if sign > 0 else 0.37),
                 box_inertial(0.1, (0.04, 0.04, 0.04))),
        BodySpec(f"{p}thigh", f"{p}hip",
                 _joint(f"{p}hip_pitch", (0.0, 1.0, 0.0), (0.0, 0.0, 0.0), -1.43, 1.24),
                 box_inertial(0.4, (0.04, 0.04, 0.10), com=(0.0, 0.0, -0.05))),
        BodySpec(f"{p}shank", f"{p}thigh",
                 _joint(f"{p}knee", (0.0, 1.0, 0.0), (0.0, 0.0, -0.10), -0.02, 2.27),
                 box_inertial(0.4, (0.04, 0.04, 0.10), com=(0.0, 0.0, -0.05))),
        BodySpec(f"{p}foot", f"{p}shank",
                 _joint(f"{p}ankle_pitch", (0.0, 1.0, 0.0), (0.0, 0.0, -0.10), -1.06, 1.06),
                 box_inertial(0.3, (SOLE_SIZE[0], SOLE_SIZE[1], 0.02), com=(0.0, 0.0, -0.03))),
    ]
    frames, contacts, sensors = sole_parts(side, f"{p}foot")
    return bodies, frames, contacts, sensors


def both_legs(leg: Callable[[str, int], LegParts]) -> LegParts:
    """The parts of ``leg("left", 1)`` followed by those of ``leg("right", -1)``, list by list."""
    left, right = leg("left", 1), leg("right", -1)
    return left[0] + right[0], left[1] + right[1], left[2] + right[2], left[3] + right[3]


def sole_parts(side: str, foot: str, scale: float = 1.0) -> tuple[
        list[FrameSpec], list[ContactBoxSpec], list[SensorSpec]]:
    """Sole frame, corner frames, contact box and sensors of the foot body ``foot``.

    Frames ``{side}_sole`` (:data:`SOLE_DEPTH` below the foot origin, foot axes) and
    ``{side}_sole_{corner}`` at the four corners of the :data:`SOLE_SIZE` rectangle, a touch
    sensor ``..._touch`` (radius 1 cm) at each corner, a force sensor ``{side}_sole_force`` at
    the sole, and the contact box ``{side}_sole_box`` (:data:`SOLE_THICKNESS` thick) whose
    bottom face is the sole. ``scale`` multiplies every length (sizes, depth, radius).
    """
    sole = f"{side}_sole"
    depth, size, thick = scale * SOLE_DEPTH, (scale * SOLE_SIZE[0], scale * SOLE_SIZE[1]), \
        scale * SOLE_THICKNESS
    frames = [FrameSpec(sole, foot, (0.0, 0.0, -depth))]
    sensors = []
    for corner, (fx, fy) in CORNERS.items():
        name = f"{sole}_{corner}"
        frames.append(FrameSpec(name, foot, (fx * size[0] / 2, fy * size[1] / 2, -depth)))
        sensors.append(SensorSpec(f"{name}_touch", name, "touch", radius=0.01 * scale))
    sensors.append(SensorSpec(f"{sole}_force", sole, "force"))
    contact = ContactBoxSpec(f"{sole}_box", sole, (size[0], size[1], thick),
                             xyz=(0.0, 0.0, thick / 2))
    return frames, [contact], sensors


def small_biped() -> TreeSpec:
    """The floating-base test tree: 9 revolute joints, 4.9 kg, about 0.4 m tall.

    Bodies: ``pelvis`` (free-flyer root), ``torso`` (``waist`` yaw joint), per side ``{side}_hip``
    (``{side}_hip_roll``), ``{side}_thigh`` (``{side}_hip_pitch``), ``{side}_shank``
    (``{side}_knee``), ``{side}_foot`` (``{side}_ankle_pitch``). Frames: ``torso_top``, a rotated
    ``imu`` on the torso, ``{side}_sole`` and ``{side}_sole_{front,back}_{left,right}``. With
    ``q = 0`` the legs are straight and the soles 0.2955 m below the pelvis origin.
    """
    bodies = [
        BodySpec("pelvis", inertial=box_inertial(0.5, (0.06, 0.14, 0.06))),
        BodySpec("torso", "pelvis",
                 _joint("waist", (0.0, 0.0, 1.0), (0.0, 0.0, 0.03), -1.0, 1.0),
                 box_inertial(2.0, (0.08, 0.14, 0.16), com=(0.0, 0.0, 0.08))),
    ]
    frames = [
        FrameSpec("torso_top", "torso", (0.0, 0.0, 0.16)),
        FrameSpec("imu", "torso", (0.02, -0.01, 0.1), (0.1, -0.2, 0.3)),
    ]
    leg_bodies, leg_frames, contacts, sensors = both_legs(_leg)
    bodies += leg_bodies
    frames += leg_frames
    return TreeSpec(
        "small_biped", tuple(bodies), tuple(frames), tuple(contacts), tuple(sensors),
        floating_base=True,
        description="small floating-base biped: test tree of the robot descriptions "
                    "(not a thesis robot)",
    )
