"""The parts of a kinematic tree: bodies, joints, mass properties, frames, contacts, sensors.

Plain frozen records, validated together by :class:`~ocskills.robots.tree_spec.TreeSpec`
(which names the item that is wrong). Conventions are those of the URDF (see
:mod:`ocskills.robots.tree_spec`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocskills.core.shapes import FloatArray

#: A 3-vector of numbers (position [m], angles [rad] or axis).
Vec3 = tuple[float, float, float]
#: Inertia entries in URDF order ``(ixx, ixy, ixz, iyy, iyz, izz)`` [kg m^2].
Inertia6 = tuple[float, float, float, float, float, float]

#: Sensor kinds: ``touch`` (sum of normal contact forces in a sphere around the frame [N]) and
#: ``force`` (3-axis force between the frame's body and its parent, in the frame's axes [N]).
SENSOR_KINDS = ("touch", "force")

ZERO3: Vec3 = (0, 0, 0)


@dataclass(frozen=True)
class InertialSpec:
    """Mass properties of a body.

    Attributes
    ----------
    mass : float
        Mass [kg], > 0.
    com : tuple of 3 floats
        Center of mass in the body frame [m].
    inertia : tuple of 6 floats
        Rotational inertia about the center of mass in body-frame axes, URDF order
        ``(ixx, ixy, ixz, iyy, iyz, izz)`` [kg m^2]; symmetric positive definite and satisfying
        the triangle inequality of principal moments.
    """

    mass: float
    com: Vec3
    inertia: Inertia6

    @property
    def matrix(self) -> FloatArray:
        """The inertia tensor (3, 3) [kg m^2]."""
        ixx, ixy, ixz, iyy, iyz, izz = (float(v) for v in self.inertia)
        return np.array([[ixx, ixy, ixz], [ixy, iyy, iyz], [ixz, iyz, izz]])


def box_inertial(mass: float, size: Vec3, com: Vec3 = ZERO3) -> InertialSpec:
    """Mass properties of a solid box of uniform density.

    ``I_xx = m (s_y^2 + s_z^2) / 12`` and cyclic, about the box center (= ``com``), box axes along
    the body axes.

    Parameters
    ----------
    mass : float
        Mass [kg].
    size : tuple of 3 floats
        Full edge lengths along x, y, z [m].
    com : tuple of 3 floats
        Box center in the body frame [m].
    """
    sx, sy, sz = (float(s) for s in size)
    k = float(mass) / 12.0
    return InertialSpec(
        mass, com, (k * (sy**2 + sz**2), 0, 0, k * (sx**2 + sz**2), 0, k * (sx**2 + sy**2))
    )


@dataclass(frozen=True)
class JointSpec:
    """A revolute joint that connects a body to its parent.

    Attributes
    ----------
    name : str
        Joint name.
    axis : tuple of 3 floats
        Rotation axis in the child body frame (non-zero; a unit vector keeps the URDF's numbers
        equal to the loaders').
    xyz, rpy : tuple of 3 floats
        Pose of the child frame at ``q = 0`` in the parent frame: position [m] and URDF
        roll-pitch-yaw [rad].
    lower, upper : float or None
        Position limits [rad]; ``None`` for both gives a ``continuous`` joint.
    effort : float
        Torque limit [Nm]; 0 for an unactuated joint.
    velocity : float
        Velocity limit [rad/s].
    """

    name: str
    axis: Vec3
    xyz: Vec3 = ZERO3
    rpy: Vec3 = ZERO3
    lower: float | None = None
    upper: float | None = None
    effort: float = 0.0
    velocity: float = 1000.0


@dataclass(frozen=True)
class BodySpec:
    """A rigid body (a URDF link) and the joint that moves it.

    Attributes
    ----------
    name : str
        Body name.
    parent : str or None
        Parent body; ``None`` for the root.
    joint : JointSpec or None
        Joint from the parent; ``None`` for the root.
    inertial : InertialSpec or None
        Mass properties; ``None`` only for a massless fixed root (a base frame).
    """

    name: str
    parent: str | None = None
    joint: JointSpec | None = None
    inertial: InertialSpec | None = None


@dataclass(frozen=True)
class FrameSpec:
    """A named massless frame fixed to a body (URDF: link ``name``, fixed joint ``{name}_fixed``).

    Attributes
    ----------
    name : str
        Frame name (e.g. ``left_foot``, ``left_sole_front_left``).
    parent : str
        Body the frame is fixed to.
    xyz, rpy : tuple of 3 floats
        Pose in the parent body frame [m], [rad].
    """

    name: str
    parent: str
    xyz: Vec3 = ZERO3
    rpy: Vec3 = ZERO3


@dataclass(frozen=True)
class ContactBoxSpec:
    """A box-shaped contact surface (e.g. a sole) attached to a body or frame.

    Attributes
    ----------
    name : str
        Name of the contact geometry.
    frame : str
        Body or frame the box is fixed to.
    size : tuple of 3 floats
        Full edge lengths [m], > 0.
    xyz, rpy : tuple of 3 floats
        Pose of the box center in that frame [m], [rad].
    friction : float
        Sliding friction coefficient, > 0.
    """

    name: str
    frame: str
    size: Vec3
    xyz: Vec3 = ZERO3
    rpy: Vec3 = ZERO3
    friction: float = 1.0


@dataclass(frozen=True)
class SensorSpec:
    """A force or touch sensor at a frame (e.g. a pressure sensor at a sole corner).

    Attributes
    ----------
    name : str
        Sensor name.
    frame : str
        Frame (or body) the sensor sits at.
    kind : {"touch", "force"}
        See :data:`SENSOR_KINDS`.
    radius : float
        Radius of the sensing sphere of a touch sensor [m], > 0.
    """

    name: str
    frame: str
    kind: str = "touch"
    radius: float = 0.01
