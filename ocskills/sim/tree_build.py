"""MuJoCo model of a kinematic tree (:class:`~ocskills.robots.tree_spec.TreeSpec`) from its URDF.

``build_tree_mjspec`` loads ``spec.to_urdf()`` like :func:`ocskills.sim.build.build_mjspec`
(massless frames kept as bodies, URDF inertias unchanged, no armature, damping or friction loss)
and adds what the URDF does not say:

- a free joint ``root`` on the root body if ``spec.floating_base``: ``qpos = [p, w, x, y, z,
  q_j]``, ``qvel = [pdot (world axes), omega (body axes), qd_j]`` (see
  :mod:`ocskills.robots.floating_base`);
- a floor plane at z = 0 and one box geom per :class:`~ocskills.robots.tree_spec.ContactBoxSpec`,
  both colliding (``contype = conaffinity = 1``), the box on the rigid body that carries its frame;
- a site at every frame (named after the frame) and one per sensor (named after the sensor, on
  the rigid body that carries its frame): ``touch`` sensors sum the normal forces of the contacts
  of that body inside a sphere of ``radius``; ``force`` sensors give the 3-axis force that the
  body receives from its parent, in the frame's axes;
- a ``subtreecom`` sensor ``com`` of the root body;
- per actuated joint (effort > 0) a torque motor (``tau = u``, ``ctrlrange = +-effort``), or with
  ``servo_kp`` a position servo ``tau = kp (u - q) - kv qd`` with ``ctrlrange`` = the joint range
  and ``forcerange = +-effort``.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.robots.tree_elements import Vec3
from ocskills.robots.tree_spec import TreeSpec
from ocskills.robots.urdf import rpy_matrix
from ocskills.sim.build import add_floor, add_motor, load_urdf_mjspec, prepare_joints

#: Name of the free joint of a floating base.
FREE_JOINT = "root"
#: Radius of the frame sites [m] (display only).
FRAME_SITE_SIZE = 0.005


def _quat(rot: FloatArray) -> FloatArray:
    """MuJoCo quaternion ``(w, x, y, z)`` of a rotation matrix."""
    quat = np.zeros(4)
    mujoco.mju_mat2Quat(quat, np.ascontiguousarray(rot).reshape(9))
    return quat


def anchor(spec: TreeSpec, name: str, xyz: Vec3 = (0, 0, 0),
           rpy: Vec3 = (0, 0, 0)) -> tuple[str, FloatArray, FloatArray]:
    """The rigid body that carries the body or frame ``name``, and a pose in ``name``'s frame.

    Returns ``(body, position (3,) [m], rotation (3, 3))``: the pose ``(xyz, rpy)`` given in the
    frame ``name``, expressed in the frame of the body that carries it.
    """
    rot, pos = np.eye(3), np.zeros(3)
    body = name
    if name in spec.frame_names:
        frame = spec.frame(name)
        body, rot, pos = frame.parent, rpy_matrix(np.array(frame.rpy, dtype=float)), \
            np.array(frame.xyz, dtype=float)
    local = rpy_matrix(np.array(rpy, dtype=float))
    return body, pos + rot @ np.array(xyz, dtype=float), rot @ local


def _add_contacts(mjspec: mujoco.MjSpec, spec: TreeSpec) -> None:
    add_floor(mjspec)
    for contact in spec.contacts:
        body, pos, rot = anchor(spec, contact.frame, contact.xyz, contact.rpy)
        geom = mjspec.body(body).add_geom()
        geom.name = contact.name
        geom.type = mujoco.mjtGeom.mjGEOM_BOX
        geom.size = np.array(contact.size, dtype=float) / 2.0
        geom.pos = pos
        geom.quat = _quat(rot)
        geom.friction = np.array([float(contact.friction), 0.005, 0.0001])
        geom.rgba = np.array([0.2, 0.4, 0.8, 1.0])
    for geom in mjspec.geoms:
        geom.contype = 1
        geom.conaffinity = 1
        geom.mass = 0.0
        geom.density = 0.0


def _add_sites_and_sensors(mjspec: mujoco.MjSpec, spec: TreeSpec) -> None:
    for frame in spec.frames:
        site = mjspec.body(frame.name).add_site()
        site.name = frame.name
        site.size = np.array([FRAME_SITE_SIZE, 0.0, 0.0])
        site.group = 1
    for sensor in spec.sensors:
        body, pos, rot = anchor(spec, sensor.frame)
        site = mjspec.body(body).add_site()
        site.name = sensor.name
        site.type = mujoco.mjtGeom.mjGEOM_SPHERE
        site.size = np.array([float(sensor.radius), 0.0, 0.0])
        site.pos = pos
        site.quat = _quat(rot)
        site.group = 2
        out = mjspec.add_sensor()
        out.name = sensor.name
        out.type = (mujoco.mjtSensor.mjSENS_TOUCH if sensor.kind == "touch"
                    else mujoco.mjtSensor.mjSENS_FORCE)
        out.objtype = mujoco.mjtObj.mjOBJ_SITE
        out.objname = sensor.name
    com = mjspec.add_sensor()
    com.name = "com"
    com.type = mujoco.mjtSensor.mjSENS_SUBTREECOM
    com.objtype = mujoco.mjtObj.mjOBJ_BODY
    com.objname = spec.root.name


def _add_actuators(mjspec: mujoco.MjSpec, spec: TreeSpec, servo_kp: float | None,
                   servo_kv: float) -> None:
    for joint in spec.joints:
        if joint.effort <= 0:
            continue
        if servo_kp is None:
            add_motor(mjspec, joint.name, float(joint.effort))
            continue
        act = mjspec.add_actuator()
        act.set_to_position(kp=servo_kp, kv=servo_kv)
        act.name = joint.name
        act.target = joint.name
        act.trntype = mujoco.mjtTrn.mjTRN_JOINT
        lo, hi = (-np.pi, np.pi) if joint.lower is None else (joint.lower, joint.upper)
        act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.ctrlrange = np.array([lo, hi], dtype=float)
        act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
        act.forcerange = np.array([-joint.effort, joint.effort], dtype=float)


def build_tree_mjspec(
    spec: TreeSpec,
    dt: float,
    integrator: str = "euler",
    *,
    servo_kp: float | None = None,
    servo_kv: float = 0.0,
    joint_limits: bool = True,
) -> mujoco.MjSpec:
    """MuJoCo spec of a kinematic tree: URDF plus free joint, floor, contacts, sensors, actuators.

    Parameters
    ----------
    spec : TreeSpec
        The robot.
    dt : float
        Time step [s], > 0.
    integrator : {"euler", "rk4", "implicitfast"}
        MuJoCo integrator.
    servo_kp : float, optional
        Position gain [Nm/rad] of position-servo actuators; ``None`` gives torque motors.
    servo_kv : float
        Velocity gain [Nm s/rad] of the servos, >= 0.
    joint_limits : bool
        Whether the joint ranges are limit constraints (see
        :func:`~ocskills.sim.build.build_mjspec`).

    Returns
    -------
    mujoco.MjSpec
        Not yet compiled.

    Raises
    ------
    ConfigError
        Bad ``dt``, integrator or servo gains.
    ModelError
        MuJoCo cannot load the URDF.
    """
    if servo_kp is not None and not (np.isfinite(servo_kp) and servo_kp > 0):
        raise ConfigError(f"servo_kp must be a positive gain [Nm/rad], got {servo_kp}")
    if not (np.isfinite(servo_kv) and servo_kv >= 0):
        raise ConfigError(f"servo_kv must be a gain >= 0 [Nm s/rad], got {servo_kv}")
    mjspec = load_urdf_mjspec(spec.to_urdf(), dt, integrator, float(spec.gravity))
    prepare_joints(mjspec, joint_limits)
    if spec.floating_base:
        free = mjspec.body(spec.root.name).add_freejoint()
        free.name = FREE_JOINT
    _add_contacts(mjspec, spec)
    _add_sites_and_sensors(mjspec, spec)
    _add_actuators(mjspec, spec, servo_kp, servo_kv)
    return mjspec
