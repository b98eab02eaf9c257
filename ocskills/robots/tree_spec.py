"""A kinematic tree with an optional floating base: the robot description beyond planar chains.

A :class:`TreeSpec` (its parts in :mod:`ocskills.robots.tree_elements`) is the one source of
truth of a robot that is not a planar chain: its URDF is written by
:func:`ocskills.robots.urdf_writer.tree_to_urdf`, and Pinocchio, placo and MuJoCo load that URDF.
A floating base is not a URDF joint: the URDF describes the tree, and the loaders add the
free-flyer (Pinocchio ``JointModelFreeFlyer``, placo's floating base, a MuJoCo free joint).
Contact surfaces and sensors have no URDF element; they are carried here and added by the MuJoCo
builder (:func:`ocskills.sim.tree_build.build_tree_mjspec`).

Conventions (URDF, see ``models/README.md``): a joint's ``xyz``/``rpy`` is the pose of the child
body frame at ``q = 0`` in the parent body frame, rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)``; the
axis is expressed in the child frame. Inertias are about the center of mass, in body-frame axes.
Numbers given as ``int`` are written to the URDF as integers, all others with ``repr(float(v))``
(the shortest text that reads back to the same double).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from dataclasses import dataclass
from typing import NoReturn

import numpy as np

from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.shapes import FloatArray
from ocskills.robots.tree_elements import (
    SENSOR_KINDS,
    BodySpec,
    ContactBoxSpec,
    FrameSpec,
    InertialSpec,
    JointSpec,
    SensorSpec,
)
from ocskills.robots.urdf_writer import tree_to_urdf


def _finite(values: Iterable[float]) -> bool:
    return all(isinstance(v, int | float) and math.isfinite(v) for v in values)


def _check_vec3(where: str, attr: str, value: tuple[float, ...]) -> None:
    if len(value) != 3 or not _finite(value):
        raise ConfigError(f"{where}: {attr} must be three finite numbers, got {value!r}")


def _check_inertial(where: str, inertial: InertialSpec) -> None:
    if not (_finite([inertial.mass]) and inertial.mass > 0):
        raise ConfigError(f"{where}: mass must be finite and > 0 [kg], got {inertial.mass!r}")
    _check_vec3(where, "com", inertial.com)
    if len(inertial.inertia) != 6 or not _finite(inertial.inertia):
        raise ConfigError(
            f"{where}: inertia must be six finite numbers (ixx, ixy, ixz, iyy, iyz, izz), "
            f"got {inertial.inertia!r}"
        )
    moments = np.linalg.eigvalsh(inertial.matrix)
    if moments[0] <= 0.0:
        raise ConfigError(
            f"{where}: inertia must be symmetric positive definite, principal moments "
            f"{moments.tolist()}"
        )
    if moments[0] + moments[1] < moments[2] * (1.0 - 1e-12):
        raise ConfigError(
            f"{where}: principal moments {moments.tolist()} violate the triangle inequality "
            "(no rigid body has them)"
        )


def _check_joint(where: str, joint: JointSpec) -> None:
    _check_vec3(where, "axis", joint.axis)
    _check_vec3(where, "xyz", joint.xyz)
    _check_vec3(where, "rpy", joint.rpy)
    if math.hypot(*(float(a) for a in joint.axis)) < 1e-12:
        raise ConfigError(f"{where}: the axis must not be zero")
    if (joint.lower is None) != (joint.upper is None):
        raise ConfigError(f"{where}: give both position limits or neither (continuous joint)")
    if joint.lower is not None and joint.upper is not None:
        if not _finite([joint.lower, joint.upper]):
            raise ConfigError(f"{where}: position limits must be finite numbers")
        if joint.lower > joint.upper:
            raise ConfigError(
                f"{where}: lower position limit {joint.lower} > upper limit {joint.upper}"
            )
    if not (_finite([joint.effort]) and joint.effort >= 0):
        raise ConfigError(f"{where}: effort must be finite and >= 0 [Nm], got {joint.effort!r}")
    if not (_finite([joint.velocity]) and joint.velocity > 0):
        raise ConfigError(
            f"{where}: velocity limit must be finite and > 0 [rad/s], got {joint.velocity!r}"
        )


def _unknown(where: str, what: str, name: str, valid: Iterable[str]) -> NoReturn:
    raise ConfigError(f"{where}: unknown {what} {name!r}; valid: {', '.join(valid) or 'none'}")


def _unique(robot: str, kind: str, names: Iterable[str]) -> None:
    seen: set[str] = set()
    for name in names:
        if not name:
            raise ConfigError(f"robot {robot!r}: a {kind} has an empty name")
        if name in seen:
            raise ConfigError(f"robot {robot!r}: duplicate {kind} name {name!r}")
        seen.add(name)


@dataclass(frozen=True)
class TreeSpec:
    """A kinematic tree of rigid bodies on a fixed or floating base.

    Validated at construction: a :class:`~ocskills.core.exceptions.ConfigError` names the body,
    joint, frame, contact or sensor that is wrong (unknown parent, duplicate name, non-positive
    mass, inertia not positive definite, lower > upper limit, ...).

    Attributes
    ----------
    name : str
        Robot name, also the URDF robot name.
    bodies : tuple of BodySpec
        The root first (``parent=None``), then every body after its parent.
    frames : tuple of FrameSpec
        Named massless frames.
    contacts : tuple of ContactBoxSpec
        Contact surfaces (MuJoCo only).
    sensors : tuple of SensorSpec
        Touch/force sensors at frames (MuJoCo only).
    floating_base : bool
        Whether the root moves freely (6 DoF added by the loaders) or is fixed to the world.
    gravity : float
        Gravitational acceleration [m/s^2] along -z.
    description : str
        One line on the robot and its source.
    """

    name: str
    bodies: tuple[BodySpec, ...]
    frames: tuple[FrameSpec, ...] = ()
    contacts: tuple[ContactBoxSpec, ...] = ()
    sensors: tuple[SensorSpec, ...] = ()
    floating_base: bool = False
    gravity: float = 9.81
    description: str = ""

    def __post_init__(self) -> None:
        robot = self.name
        if not self.bodies:
            raise ConfigError(f"robot {robot!r} has no bodies")
        root = self.bodies[0]
        if root.parent is not None or root.joint is not None:
            raise ConfigError(
                f"robot {robot!r}: the first body {root.name!r} must be the root "
                "(no parent, no joint)"
            )
        if self.floating_base and root.inertial is None:
            raise ConfigError(
                f"robot {robot!r}: the floating root body {root.name!r} needs an inertial"
            )
        _unique(robot, "body/frame", [b.name for b in self.bodies] + [f.name for f in self.frames])
        _unique(
            robot, "joint",
            [b.joint.name for b in self.bodies if b.joint is not None]
            + [f"{f.name}_fixed" for f in self.frames],
        )
        _unique(robot, "contact/sensor", [c.name for c in self.contacts]
                + [s.name for s in self.sensors])
        known: list[str] = []
        for body in self.bodies:
            where = f"robot {robot!r}, body {body.name!r}"
            if body is not root:
                if body.parent is None or body.joint is None:
                    raise ConfigError(f"{where}: only the first body may lack a parent and joint")
                if body.parent not in known:
                    _unknown(where, "parent body", body.parent, known)
                _check_joint(f"{where}, joint {body.joint.name!r}", body.joint)
                if body.inertial is None:
                    raise ConfigError(f"{where}: a moving body needs an inertial (mass > 0)")
            if body.inertial is not None:
                _check_inertial(where, body.inertial)
            known.append(body.name)
        for frame in self.frames:
            where = f"robot {robot!r}, frame {frame.name!r}"
            if frame.parent not in known:
                _unknown(where, "parent body", frame.parent, known)
            _check_vec3(where, "xyz", frame.xyz)
            _check_vec3(where, "rpy", frame.rpy)
        places = known + [f.name for f in self.frames]
        for contact in self.contacts:
            where = f"robot {robot!r}, contact {contact.name!r}"
            if contact.frame not in places:
                _unknown(where, "frame", contact.frame, places)
            _check_vec3(where, "size", contact.size)
            _check_vec3(where, "xyz", contact.xyz)
            _check_vec3(where, "rpy", contact.rpy)
            if min(contact.size) <= 0:
                raise ConfigError(f"{where}: size must be > 0 [m], got {contact.size!r}")
            if not (_finite([contact.friction]) and contact.friction > 0):
                raise ConfigError(f"{where}: friction must be > 0, got {contact.friction!r}")
        for sensor in self.sensors:
            where = f"robot {robot!r}, sensor {sensor.name!r}"
            if sensor.frame not in places:
                _unknown(where, "frame", sensor.frame, places)
            if sensor.kind not in SENSOR_KINDS:
                _unknown(where, "sensor kind", sensor.kind, SENSOR_KINDS)
            if not (_finite([sensor.radius]) and sensor.radius > 0):
                raise ConfigError(f"{where}: radius must be > 0 [m], got {sensor.radius!r}")

    # -- derived quantities -------------------------------------------------------------
    @property
    def root(self) -> BodySpec:
        """The root body (the floating base if :attr:`floating_base`)."""
        return self.bodies[0]

    @property
    def moving_bodies(self) -> tuple[BodySpec, ...]:
        """Bodies with a joint, in the order of the joint coordinates (see :attr:`joint_names`)."""
        children: dict[str, list[BodySpec]] = {b.name: [] for b in self.bodies}
        for body in self.bodies[1:]:
            children[str(body.parent)].append(body)
        ordered: list[BodySpec] = []
        stack = list(reversed(children[self.root.name]))
        while stack:
            body = stack.pop()
            ordered.append(body)
            stack.extend(reversed(children[body.name]))
        return tuple(ordered)

    @property
    def joints(self) -> tuple[JointSpec, ...]:
        """The joints in depth-first order from the root (children in spec order)."""
        return tuple(b.joint for b in self.moving_bodies if b.joint is not None)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Joint names in the order of ``q`` (after the 7 free-flyer coordinates, if floating)."""
        return tuple(j.name for j in self.joints)

    @property
    def n_joints(self) -> int:
        """Number of revolute joints (the free-flyer not counted)."""
        return len(self.joints)

    @property
    def frame_names(self) -> tuple[str, ...]:
        """Names of the massless frames."""
        return tuple(f.name for f in self.frames)

    @property
    def joint_limits(self) -> tuple[FloatArray, FloatArray]:
        """Lower and upper position limits [rad] (n_joints,) each; +-inf for continuous joints."""
        lo = np.array([-np.inf if j.lower is None else float(j.lower) for j in self.joints])
        hi = np.array([np.inf if j.upper is None else float(j.upper) for j in self.joints])
        return lo, hi

    @property
    def total_mass(self) -> float:
        """Mass of all bodies [kg]."""
        return float(sum(b.inertial.mass for b in self.bodies if b.inertial is not None))

    def frame(self, name: str) -> FrameSpec:
        """The frame called ``name``.

        Raises
        ------
        UnknownNameError
            If there is no such frame; the message lists the frames.
        """
        for frame in self.frames:
            if frame.name == name:
                return frame
        raise UnknownNameError("frame", name, self.frame_names)

    def to_urdf(self) -> str:
        """The URDF text of the tree (no floating joint: the loaders add it)."""
        return tree_to_urdf(self)
