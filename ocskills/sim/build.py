"""Build the MuJoCo model of a robot from the SAME URDF text as the symbolic and Pinocchio models.

``build_mjspec`` loads the URDF with ``mujoco.MjSpec.from_string`` (after inserting the
``<mujoco><compiler .../></mujoco>`` block that keeps massless frames and the URDF inertias
unchanged) and then adds in code what a URDF cannot say:

- options: time step, gravity ``(0, 0, -g)``, integrator (``"euler"``: MuJoCo's semi-implicit
  Euler ``qd' = qd + dt qdd, q' = q + dt qd'``; ``"rk4"``: classic Runge-Kutta 4;
  ``"implicitfast"``: Euler with the velocity derivatives of actuators and damping taken
  implicitly, for stiff position servos);
- a floor plane and capsules along the links, **for display only**: every geom has
  ``contype = conaffinity = 0`` and zero mass, so there are no contacts and the dynamics are
  exactly those of the URDF (the thesis' models have no contacts);
- one motor per actuated joint (``tau = u``, gear 1) with ``ctrlrange = forcerange = +-effort``;
  MuJoCo clamps controls outside ``ctrlrange``;
- joint limits: a URDF ``<limit lower=.. upper=..>`` becomes the joint's ``range``, and by
  default a limit constraint (MuJoCo's soft "mechanical stop"; the compiler's ``autolimits``
  marks a joint with a range as limited). ``joint_limits=False`` keeps the ranges in the model
  but marks every joint ``limited = false``, so no limit force ever acts: use it where a range is
  a task condition (the balancing tasks' "fallen", an episode end) rather than a stop, so that
  the twin has the same dynamics as the symbolic model, which has no limit forces;
- sensors: ``jointpos`` and ``jointvel`` of every joint (named ``{joint}_pos`` / ``{joint}_vel``),
  ``subtreecom`` of the first moving body (``com``; the base is massless, so it is the robot's
  center of mass) and ``framepos`` of a site at every ``{link}_tip`` body (``{link}_tip_pos``).

Armature, damping and friction loss of the joints are zero (checked), so no term outside the
rigid-body equations ``M qdd + b = tau`` enters MuJoCo's dynamics.
"""

from __future__ import annotations

import re

import mujoco
import numpy as np

from ocskills.core.exceptions import ConfigError, ModelError
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.robots.model_files import urdf_joint_efforts, validate_urdf_text

#: Compiler block inserted into the URDF so that massless frames survive and inertias are kept.
MUJOCO_URDF_BLOCK = (
    '<mujoco><compiler discardvisual="true" fusestatic="false" balanceinertia="false"/>'
    "</mujoco>"
)

INTEGRATORS = {"euler": mujoco.mjtIntegrator.mjINT_EULER, "rk4": mujoco.mjtIntegrator.mjINT_RK4,
               "implicitfast": mujoco.mjtIntegrator.mjINT_IMPLICITFAST}

#: Radius [m] of the display capsules.
LINK_RADIUS = 0.03


def mujoco_urdf_text(urdf: str) -> str:
    """Insert :data:`MUJOCO_URDF_BLOCK` right after the ``<robot ...>`` tag of a URDF."""
    validate_urdf_text(urdf)
    if "<mujoco>" in urdf:
        return urdf
    text, count = re.subn(r"(<robot\b[^>]*>)", r"\1\n  " + MUJOCO_URDF_BLOCK, urdf, count=1)
    if count != 1:
        raise ModelError("URDF has no <robot> start tag")
    return text


def _urdf_and_gravity(
    spec_or_urdf: PlanarChainSpec | str, gravity: float | None
) -> tuple[str, float]:
    if isinstance(spec_or_urdf, PlanarChainSpec):
        g = spec_or_urdf.gravity if gravity is None else gravity
        return spec_or_urdf.to_urdf(), float(g)
    if isinstance(spec_or_urdf, str):
        return spec_or_urdf, 9.81 if gravity is None else float(gravity)
    raise ConfigError(
        f"expected a PlanarChainSpec or URDF text, got {type(spec_or_urdf).__name__}"
    )


def load_urdf_mjspec(urdf: str, dt: float, integrator: str, gravity: float) -> mujoco.MjSpec:
    """``MjSpec`` of URDF text with the time step, gravity ``(0, 0, -g)`` and integrator set.

    Raises
    ------
    ConfigError
        Bad ``dt`` or integrator name.
    ModelError
        Malformed URDF, or MuJoCo cannot load it.
    """
    if not (np.isfinite(dt) and dt > 0):
        raise ConfigError(f"dt must be a positive finite time step [s], got {dt}")
    if integrator not in INTEGRATORS:
        raise ConfigError(f"unknown integrator {integrator!r}; valid: {', '.join(INTEGRATORS)}")
    try:
        spec = mujoco.MjSpec.from_string(mujoco_urdf_text(urdf))
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot load the URDF: {exc}") from exc
    # The URDF's own visuals were discarded on loading; keep the geoms added in code
    # (MuJoCo would discard contact-free display geoms as "visual").
    spec.compiler.discardvisual = False
    spec.option.timestep = float(dt)
    spec.option.gravity = np.array([0.0, 0.0, -gravity])
    spec.option.integrator = INTEGRATORS[integrator]
    return spec


def prepare_joints(spec: mujoco.MjSpec, joint_limits: bool) -> None:
    """Check that no joint has armature, damping or friction loss; set the limit flags.

    Actuator force limits come from the actuators, not from the joints; ``joint_limits=False``
    marks every joint unlimited (its range is kept for reference).

    Raises
    ------
    ModelError
        For a joint with non-zero armature, damping or friction loss.
    """
    for joint in spec.joints:
        extra = [np.asarray(joint.armature), np.asarray(joint.damping),
                 np.asarray(joint.frictionloss)]
        if any(np.any(v != 0.0) for v in extra):
            raise ModelError(
                f"joint {joint.name!r}: armature, damping and frictionloss must be zero"
            )
        joint.actfrclimited = mujoco.mjtLimited.mjLIMITED_FALSE
        if not joint_limits:
            joint.limited = mujoco.mjtLimited.mjLIMITED_FALSE


def add_motor(spec: mujoco.MjSpec, joint: str, effort: float) -> mujoco.MjsActuator:
    """A torque motor on ``joint`` (``tau = u``, gear 1), ``ctrlrange = forcerange = +-effort``."""
    act = spec.add_actuator()
    act.set_to_motor()
    act.name = joint
    act.target = joint
    act.trntype = mujoco.mjtTrn.mjTRN_JOINT
    act.gear = np.array([1.0, 0, 0, 0, 0, 0])
    act.ctrllimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.ctrlrange = np.array([-effort, effort])
    act.forcelimited = mujoco.mjtLimited.mjLIMITED_TRUE
    act.forcerange = np.array([-effort, effort])
    return act


def add_floor(spec: mujoco.MjSpec) -> mujoco.MjsGeom:
    """A floor plane ``floor`` at z = 0 (10 m x 10 m); its contact flags are left to the caller."""
    floor = spec.worldbody.add_geom()
    floor.name = "floor"
    floor.type = mujoco.mjtGeom.mjGEOM_PLANE
    floor.size = np.array([5.0, 5.0, 0.1])
    floor.rgba = np.array([0.8, 0.8, 0.8, 1.0])
    return floor


def _add_visuals(spec: mujoco.MjSpec) -> None:
    """Capsules from each moving body's origin to its child bodies, and a floor plane."""
    add_floor(spec)
    for geom_body in spec.bodies:
        if not geom_body.joints:
            continue
        children = list(geom_body.bodies)
        tips = [c for c in children if c.name.endswith("_tip")]
        for child in tips or children:
            end = np.asarray(child.pos, dtype=float)
            geom = geom_body.add_geom()
            geom.name = f"{child.name}_capsule"
            if np.linalg.norm(end) > 1e-9:
                geom.type = mujoco.mjtGeom.mjGEOM_CAPSULE
                geom.fromto = np.concatenate([np.zeros(3), end])
                geom.size = np.array([LINK_RADIUS, 0.0, 0.0])
            else:
                geom.type = mujoco.mjtGeom.mjGEOM_SPHERE
                geom.size = np.array([LINK_RADIUS, 0.0, 0.0])
            geom.rgba = np.array([0.2, 0.4, 0.8, 1.0])
    for geom in spec.geoms:
        geom.contype = 0
        geom.conaffinity = 0
        geom.mass = 0.0
        geom.density = 0.0
        geom.group = 1


def build_mjspec(
    spec_or_urdf: PlanarChainSpec | str,
    dt: float,
    integrator: str = "euler",
    *,
    actuated: list[str] | None = None,
    gravity: float | None = None,
    joint_limits: bool = True,
) -> mujoco.MjSpec:
    """MuJoCo spec of a robot, loaded from its URDF text and completed in code.

    Parameters
    ----------
    spec_or_urdf : PlanarChainSpec or str
        A robot spec (its ``to_urdf()`` is used) or URDF text.
    dt : float
        Time step [s], > 0.
    integrator : {"euler", "rk4", "implicitfast"}
        MuJoCo integrator.
    actuated : list of str, optional
        Joints that get a motor; by default those with a positive URDF effort limit.
    gravity : float, optional
        Gravitational acceleration [m/s^2] along -z; default ``spec.gravity`` (9.81 for text).
    joint_limits : bool
        ``True``: the URDF joint ranges are limit constraints (a joint stops at its range, up
        to the softness of MuJoCo's constraint). ``False``: every joint is unlimited (its
        ``range`` is kept for reference), so the dynamics are ``M qdd + b = tau`` everywhere.

    Returns
    -------
    mujoco.MjSpec
        Not yet compiled; ``.compile()`` gives the ``MjModel``.

    Raises
    ------
    ModelError
        Malformed URDF, or MuJoCo cannot load it.
    ConfigError
        Bad ``dt`` or integrator name.
    """
    urdf, g = _urdf_and_gravity(spec_or_urdf, gravity)
    spec = load_urdf_mjspec(urdf, dt, integrator, g)
    efforts = urdf_joint_efforts(urdf)
    joint_names = [j.name for j in spec.joints]
    if actuated is None:
        actuated = [j for j in joint_names if efforts.get(j, 0.0) > 0.0]
    prepare_joints(spec, joint_limits)

    _add_visuals(spec)

    for name in actuated:
        if name not in joint_names:
            raise ModelError(f"actuated joint {name!r} not in the model; joints: {joint_names}")
        effort = efforts.get(name, 0.0)
        if effort <= 0:
            raise ModelError(f"actuated joint {name!r} needs a positive URDF effort limit")
        add_motor(spec, name, effort)

    for name in joint_names:
        for stype, suffix in ((mujoco.mjtSensor.mjSENS_JOINTPOS, "pos"),
                              (mujoco.mjtSensor.mjSENS_JOINTVEL, "vel")):
            sensor = spec.add_sensor()
            sensor.name = f"{name}_{suffix}"
            sensor.type = stype
            sensor.objtype = mujoco.mjtObj.mjOBJ_JOINT
            sensor.objname = name
    moving = [b for b in spec.bodies if b.joints]
    if not moving:
        raise ModelError("the URDF has no moving joint")
    com = spec.add_sensor()
    com.name = "com"
    com.type = mujoco.mjtSensor.mjSENS_SUBTREECOM
    com.objtype = mujoco.mjtObj.mjOBJ_BODY
    com.objname = moving[0].name
    for body in spec.bodies:
        if body.name.endswith("_tip"):
            site = body.add_site()
            site.name = body.name
            site.size = np.array([0.01, 0.0, 0.0])
            site.group = 1
            sensor = spec.add_sensor()
            sensor.name = f"{body.name}_pos"
            sensor.type = mujoco.mjtSensor.mjSENS_FRAMEPOS
            sensor.objtype = mujoco.mjtObj.mjOBJ_SITE
            sensor.objname = body.name
    return spec


def compile_mjspec(spec: mujoco.MjSpec) -> mujoco.MjModel:
    """Compile a spec, re-raising MuJoCo's error as :class:`ModelError`."""
    try:
        return spec.compile()
    except ValueError as exc:
        raise ModelError(f"MuJoCo cannot compile the model: {exc}") from exc
