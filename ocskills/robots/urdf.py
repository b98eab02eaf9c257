"""Parse URDF text into a plain kinematic-tree description (no CasADi, no file access).

Supported: trees of ``revolute``, ``continuous``, ``prismatic`` and ``fixed`` joints on a fixed
base (the single root link). Fixed joints are kept; they become frames of the rigid-body model.
Geometry (``<visual>``, ``<collision>``) and transmissions are ignored.

Conventions (URDF): a joint ``<origin xyz rpy>`` is the pose of the joint frame (= the child link
frame at ``q = 0``) in the parent link frame, with the rotation ``R = Rz(yaw) Ry(pitch) Rx(roll)``
about fixed axes; the joint ``<axis>`` is expressed in the joint frame. An ``<inertial><origin>``
places the center of mass and the axes of the given ``<inertia>`` tensor in the link frame.

Files are read by :func:`ocskills.robots.model_files.load_urdf_text`; this module parses text.
"""

from __future__ import annotations

import math
import xml.etree.ElementTree as ET
from dataclasses import dataclass

import numpy as np

from ocskills.core.exceptions import ModelError
from ocskills.core.shapes import FloatArray

#: Joint types this package models (URDF ``floating`` and ``planar`` are rejected).
JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")


@dataclass(frozen=True, eq=False)
class UrdfLink:
    """A link: its mass properties in the link frame.

    Attributes
    ----------
    name : str
        Link name.
    mass : float
        Mass [kg] (0 for a massless frame link).
    com : ndarray, shape (3,)
        Center of mass in the link frame [m].
    inertia : ndarray, shape (3, 3)
        Rotational inertia about the center of mass in link-frame axes [kg m^2]
        (``R I_urdf R^T`` with ``R`` the inertial origin's rotation).
    """

    name: str
    mass: float
    com: FloatArray
    inertia: FloatArray


@dataclass(frozen=True, eq=False)
class UrdfJoint:
    """A joint connecting ``parent`` to ``child``.

    Attributes
    ----------
    name, type, parent, child : str
        Joint name, type (one of :data:`JOINT_TYPES`) and the parent and child link names.
    xyz : ndarray, shape (3,)
        Origin of the joint frame in the parent link frame [m].
    rpy : ndarray, shape (3,)
        Roll, pitch, yaw of the joint frame in the parent link frame [rad].
    axis : ndarray, shape (3,)
        Unit joint axis in the joint frame (``(1, 0, 0)`` if not given).
    lower, upper : float
        Position limits [rad] or [m]; ``-inf``/``inf`` for continuous joints or missing limits.
    effort : float
        Effort (torque or force) limit [Nm] or [N]; 0 if not given.
    velocity : float
        Velocity limit [rad/s] or [m/s]; ``inf`` if not given.
    """

    name: str
    type: str
    parent: str
    child: str
    xyz: FloatArray
    rpy: FloatArray
    axis: FloatArray
    lower: float = -math.inf
    upper: float = math.inf
    effort: float = 0.0
    velocity: float = math.inf

    @property
    def moving(self) -> bool:
        """Whether the joint has a degree of freedom (not ``fixed``)."""
        return self.type != "fixed"


@dataclass(frozen=True, eq=False)
class UrdfTree:
    """A parsed URDF: links and joints of a tree rooted at ``root``.

    Attributes
    ----------
    name : str
        Robot name.
    root : str
        Name of the root (base) link, fixed to the world.
    links : dict of str to UrdfLink
        All links by name.
    joints : tuple of UrdfJoint
        All joints in depth-first order from the root (children in document order), so every
        joint comes after the joint that moves its parent link.
    """

    name: str
    root: str
    links: dict[str, UrdfLink]
    joints: tuple[UrdfJoint, ...]

    @property
    def moving_joints(self) -> tuple[UrdfJoint, ...]:
        """The non-fixed joints, in the order of the generalized coordinates ``q``."""
        return tuple(j for j in self.joints if j.moving)

    @property
    def joint_names(self) -> tuple[str, ...]:
        """Names of the moving joints (the order of ``q``)."""
        return tuple(j.name for j in self.moving_joints)


def rpy_matrix(rpy: FloatArray) -> FloatArray:
    """Rotation matrix ``Rz(yaw) Ry(pitch) Rx(roll)`` (3, 3) of URDF roll-pitch-yaw angles."""
    r, p, y = (float(a) for a in rpy)
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), \
        math.sin(y)
    return np.array(
        [
            [cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr],
            [sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr],
            [-sp, cp * sr, cp * cr],
        ]
    )


def _where(elem: ET.Element, owner: str) -> str:
    return f"<{elem.tag}> of {owner}"


def _float(elem: ET.Element, attr: str, owner: str, default: float | None = None) -> float:
    raw = elem.get(attr)
    if raw is None:
        if default is None:
            raise ModelError(f"URDF {_where(elem, owner)} has no attribute {attr!r}")
        return default
    try:
        val = float(raw)
    except ValueError:
        raise ModelError(
            f"URDF {_where(elem, owner)}: attribute {attr}={raw!r} is not a number"
        ) from None
    if math.isnan(val):
        raise ModelError(f"URDF {_where(elem, owner)}: attribute {attr} is NaN")
    return val


def _vec3(elem: ET.Element | None, attr: str, owner: str, default: tuple[float, ...]) -> FloatArray:
    raw = None if elem is None else elem.get(attr)
    if raw is None:
        return np.array(default, dtype=float)
    parts = raw.split()
    try:
        vals = [float(p) for p in parts]
    except ValueError:
        vals = []
    if len(vals) != 3 or not all(math.isfinite(v) for v in vals):
        where = _where(elem, owner) if elem is not None else owner
        raise ModelError(f"URDF {where}: attribute {attr}={raw!r} must be three finite numbers")
    return np.array(vals, dtype=float)


def _parse_link(elem: ET.Element) -> UrdfLink:
    name = elem.get("name")
    if not name:
        raise ModelError("URDF <link> without a name attribute")
    owner = f"link {name!r}"
    inertial = elem.find("inertial")
    if inertial is None:
        return UrdfLink(name, 0.0, np.zeros(3), np.zeros((3, 3)))
    origin = inertial.find("origin")
    com = _vec3(origin, "xyz", owner, (0.0, 0.0, 0.0))
    rot = rpy_matrix(_vec3(origin, "rpy", owner, (0.0, 0.0, 0.0)))
    mass_el = inertial.find("mass")
    mass = 0.0 if mass_el is None else _float(mass_el, "value", owner)
    if not (math.isfinite(mass) and mass >= 0.0):
        raise ModelError(f"URDF link {name!r}: mass must be finite and >= 0, got {mass}")
    inertia = np.zeros((3, 3))
    in_el = inertial.find("inertia")
    if in_el is not None:
        c = {k: _float(in_el, k, owner, 0.0) for k in ("ixx", "ixy", "ixz", "iyy", "iyz", "izz")}
        local = np.array(
            [
                [c["ixx"], c["ixy"], c["ixz"]],
                [c["ixy"], c["iyy"], c["iyz"]],
                [c["ixz"], c["iyz"], c["izz"]],
            ]
        )
        if not np.all(np.isfinite(local)):
            raise ModelError(f"URDF link {name!r}: inertia entries must be finite")
        inertia = rot @ local @ rot.T
    return UrdfLink(name, mass, com, inertia)


def _parse_joint(elem: ET.Element, links: dict[str, UrdfLink]) -> UrdfJoint:
    name = elem.get("name")
    if not name:
        raise ModelError("URDF <joint> without a name attribute")
    owner = f"joint {name!r}"
    jtype = elem.get("type")
    if jtype not in JOINT_TYPES:
        raise ModelError(
            f"URDF joint {name!r} has type {jtype!r}; supported joint types: "
            f"{', '.join(JOINT_TYPES)} (floating and planar joints are not supported)"
        )
    ends = {}
    for role in ("parent", "child"):
        sub = elem.find(role)
        ref = None if sub is None else sub.get("link")
        if not ref:
            raise ModelError(f"URDF joint {name!r} has no <{role} link=...>")
        if ref not in links:
            raise ModelError(
                f"URDF joint {name!r}: {role} link {ref!r} does not exist; "
                f"links: {', '.join(links)}"
            )
        ends[role] = ref
    if ends["parent"] == ends["child"]:
        raise ModelError(f"URDF joint {name!r} connects link {ends['parent']!r} to itself")
    origin = elem.find("origin")
    xyz = _vec3(origin, "xyz", owner, (0.0, 0.0, 0.0))
    rpy = _vec3(origin, "rpy", owner, (0.0, 0.0, 0.0))
    axis = _vec3(elem.find("axis"), "xyz", owner, (1.0, 0.0, 0.0))
    norm = float(np.linalg.norm(axis))
    if jtype != "fixed" and norm < 1e-12:
        raise ModelError(f"URDF joint {name!r}: the axis must not be zero")
    axis = axis / norm if norm > 0 else axis
    lower, upper, effort, velocity = -math.inf, math.inf, 0.0, math.inf
    limit = elem.find("limit")
    if limit is not None:
        effort = _float(limit, "effort", owner, 0.0)
        velocity = _float(limit, "velocity", owner, math.inf)
        if jtype in ("revolute", "prismatic"):
            lower = _float(limit, "lower", owner, -math.inf)
            upper = _float(limit, "upper", owner, math.inf)
    if lower > upper:
        raise ModelError(f"URDF joint {name!r}: lower limit {lower} > upper limit {upper}")
    if effort < 0 or velocity < 0:
        raise ModelError(f"URDF joint {name!r}: effort and velocity limits must be >= 0")
    return UrdfJoint(
        name, jtype, ends["parent"], ends["child"], xyz, rpy, axis, lower, upper, effort, velocity
    )


def parse_urdf(text: str) -> UrdfTree:
    """Parse URDF text into a :class:`UrdfTree`.

    Parameters
    ----------
    text : str
        The URDF document.

    Returns
    -------
    UrdfTree
        Links and joints, joints in depth-first order from the root link.

    Raises
    ------
    ModelError
        For malformed XML, a root element other than ``<robot>``, missing or duplicate names,
        a joint naming an unknown link, a link with two parents, a cycle, more than one root
        (a disconnected model), an unsupported joint type, or a non-numeric attribute; the
        message names the offending element.
    """
    if not isinstance(text, str):
        raise ModelError(f"URDF text must be a str, got {type(text).__name__}")
    try:
        robot = ET.fromstring(text)
    except ET.ParseError as exc:
        raise ModelError(f"malformed URDF XML: {exc}") from exc
    if robot.tag != "robot":
        raise ModelError(f"URDF root element must be <robot>, got <{robot.tag}>")
    links: dict[str, UrdfLink] = {}
    for elem in robot.findall("link"):
        link = _parse_link(elem)
        if link.name in links:
            raise ModelError(f"URDF link {link.name!r} is defined twice")
        links[link.name] = link
    if not links:
        raise ModelError("URDF <robot> has no <link>")
    joints: list[UrdfJoint] = []
    parent_of: dict[str, UrdfJoint] = {}
    for elem in robot.findall("joint"):
        joint = _parse_joint(elem, links)
        if any(j.name == joint.name for j in joints):
            raise ModelError(f"URDF joint {joint.name!r} is defined twice")
        if joint.child in parent_of:
            raise ModelError(
                f"URDF link {joint.child!r} has two parents: joint {parent_of[joint.child].name!r}"
                f" and joint {joint.name!r}"
            )
        parent_of[joint.child] = joint
        joints.append(joint)
    roots = [name for name in links if name not in parent_of]
    if not roots:
        raise ModelError("URDF joints form a cycle: every link has a parent, so there is no root")
    if len(roots) > 1:
        raise ModelError(
            f"URDF model is not one tree: links {', '.join(map(repr, roots))} have no parent "
            "(exactly one root link is required)"
        )
    children: dict[str, list[UrdfJoint]] = {name: [] for name in links}
    for joint in joints:
        children[joint.parent].append(joint)
    ordered: list[UrdfJoint] = []
    stack = list(reversed(children[roots[0]]))
    while stack:
        joint = stack.pop()
        ordered.append(joint)
        stack.extend(reversed(children[joint.child]))
    if len(ordered) != len(joints):
        unreached = sorted({j.name for j in joints} - {j.name for j in ordered})
        raise ModelError(
            f"URDF joints form a cycle: joints {', '.join(map(repr, unreached))} cannot be "
            f"reached from the root link {roots[0]!r}"
        )
    return UrdfTree(robot.get("name", ""), roots[0], links, tuple(ordered))
