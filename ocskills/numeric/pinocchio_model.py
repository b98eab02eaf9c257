r"""Numeric rigid-body model of a robot with Pinocchio, built from the robot's URDF.

Notation (shared with the CasADi and MuJoCo models): ``q`` (n,) joint angles [rad] in URDF joint
order from the base outwards, ``qd`` (n,) joint velocities [rad/s], ``tau`` (n,) joint torques
[Nm]; the equations of motion are

.. math:: M(q)\,\ddot q + b(q, \dot q) = \tau, \qquad \tau = S u,

with mass matrix ``M``, bias forces ``b`` (Coriolis, centrifugal and gravity) and the actuation
matrix ``S`` (n, n_u) that maps the torques ``u`` of the actuated joints to joint torques.

With a floating base (``floating_base=True``, Pinocchio's ``JointModelFreeFlyer`` added as the
root joint) the configuration is ``q = [p, x, y, z, w, q_j]`` (nq = 7 + n) and the velocity
``v = [v_b, omega_b, qd_j]`` (nv = 6 + n) with the base's linear and angular velocity in body
axes (:mod:`ocskills.robots.floating_base` converts from MuJoCo's); Pinocchio orders the joints
of a tree depth-first with siblings sorted by joint name (:attr:`PinocchioModel.joint_names`).
"""

from __future__ import annotations

import xml.etree.ElementTree as ET
from collections.abc import Sequence

import numpy as np
import pinocchio as pin
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ModelError, UnknownNameError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.robots.model_files import urdf_joint_efforts, validate_urdf_text
from ocskills.robots.tree_spec import TreeSpec

#: Joint limit [rad] given to continuous URDF joints rewritten as revolute joints.
CONTINUOUS_LIMIT = 1.0e9


def revolute_urdf_text(text: str) -> str:
    """Rewrite every ``continuous`` joint of a URDF as ``revolute`` with very large limits.

    Pinocchio represents a continuous joint by ``(cos q, sin q)`` (``nq = 2``, ``nv = 1``); as a
    revolute joint with limits ``+-CONTINUOUS_LIMIT`` it has ``nq = nv = 1`` and identical
    dynamics, so ``q`` is the plain joint angle.

    Raises
    ------
    ModelError
        If the text is not a valid URDF (see :func:`validate_urdf_text`).
    """
    root = validate_urdf_text(text)
    for joint in root.findall("joint"):
        if joint.get("type") != "continuous":
            continue
        joint.set("type", "revolute")
        limit = joint.find("limit")
        if limit is None:
            limit = ET.SubElement(joint, "limit", {"effort": "0.0", "velocity": "1000.0"})
        limit.set("lower", repr(-CONTINUOUS_LIMIT))
        limit.set("upper", repr(CONTINUOUS_LIMIT))
    return ET.tostring(root, encoding="unicode")


class PinocchioModel:
    """Mass matrix, bias forces, forward/inverse dynamics and kinematics of a robot.

    Build with :meth:`from_spec` or :meth:`from_urdf`. All methods take ``q`` of shape (nq,) and
    velocities of shape (nv,) (``nq = nv = n`` on a fixed base) and raise
    :class:`~ocskills.core.exceptions.ShapeError` /
    :class:`~ocskills.core.exceptions.NonFiniteError` for bad inputs.

    Parameters
    ----------
    urdf : str
        URDF text (continuous joints allowed).
    gravity : float
        Gravitational acceleration [m/s^2] along -z.
    actuated : sequence of str, optional
        Names of the actuated joints; by default the joints with a positive URDF effort limit.
    floating_base : bool
        Add a free-flyer root joint (6 DoF) above the URDF's root link.
    """

    def __init__(
        self,
        urdf: str,
        gravity: float = 9.81,
        actuated: Sequence[str] | None = None,
        *,
        floating_base: bool = False,
    ) -> None:
        text = revolute_urdf_text(urdf)
        try:
            if floating_base:
                self.model = pin.buildModelFromXML(text, pin.JointModelFreeFlyer())
            else:
                self.model = pin.buildModelFromXML(text)
        except (RuntimeError, ValueError) as exc:
            raise ModelError(f"Pinocchio cannot build the model from the URDF: {exc}") from exc
        self.floating_base = floating_base
        #: Velocity coordinates of the free-flyer (6) or 0 on a fixed base.
        self.base_nv = 6 if floating_base else 0
        if self.model.nq - self.model.nv != (1 if floating_base else 0):
            raise ModelError(
                f"only 1-DoF revolute/prismatic joints are supported (nq={self.model.nq}, "
                f"nv={self.model.nv})"
            )
        self.model.gravity.linear = np.array([0.0, 0.0, -float(gravity)])
        self.data = self.model.createData()
        self.joint_names: tuple[str, ...] = tuple(self.model.names[2 if floating_base else 1:])
        efforts = urdf_joint_efforts(urdf)
        if actuated is None:
            actuated = [j for j in self.joint_names if efforts.get(j, 0.0) > 0.0]
        for j in actuated:
            if j not in self.joint_names:
                raise UnknownNameError("joint", j, self.joint_names)
        self.actuated_joints: tuple[int, ...] = tuple(
            i for i, j in enumerate(self.joint_names) if j in set(actuated)
        )
        self.torque_limits: FloatArray = np.array(
            [efforts.get(self.joint_names[i], 0.0) for i in self.actuated_joints]
        )
        self.frame_names: tuple[str, ...] = tuple(f.name for f in self.model.frames)

    # -- constructors -------------------------------------------------------------------
    @classmethod
    def from_spec(cls, spec: PlanarChainSpec | TreeSpec) -> PinocchioModel:
        """Model of a spec, built from ``spec.to_urdf()`` with ``spec.gravity``.

        A :class:`~ocskills.robots.tree_spec.TreeSpec` with ``floating_base`` gets the
        free-flyer; its actuated joints are those with a positive effort.
        """
        if isinstance(spec, TreeSpec):
            model = cls(spec.to_urdf(), gravity=spec.gravity, floating_base=spec.floating_base)
            if sorted(model.joint_names) != sorted(spec.joint_names):
                raise ModelError(
                    f"Pinocchio joints {model.joint_names} differ from the spec's "
                    f"{spec.joint_names}"
                )
            return model
        names = [spec.joint_names[i] for i in spec.actuated_joints]
        model = cls(spec.to_urdf(), gravity=spec.gravity, actuated=names)
        if model.joint_names != spec.joint_names:
            raise ModelError(
                f"Pinocchio joint order {model.joint_names} differs from the spec's "
                f"{spec.joint_names}"
            )
        return model

    @classmethod
    def from_urdf(
        cls,
        text: str,
        actuated: Sequence[str] | None = None,
        gravity: float = 9.81,
        *,
        floating_base: bool = False,
    ) -> PinocchioModel:
        """Model from URDF text; ``actuated`` defaults to joints with a positive effort."""
        return cls(text, gravity=gravity, actuated=actuated, floating_base=floating_base)

    # -- sizes ----------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """Number of joints ``n`` (the free-flyer not counted)."""
        return len(self.joint_names)

    @property
    def nq(self) -> int:
        """Size of the configuration ``q`` (``7 + n`` with a floating base)."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of the velocity ``v`` (``6 + n`` with a floating base)."""
        return int(self.model.nv)

    @property
    def n_u(self) -> int:
        """Number of actuated joints."""
        return len(self.actuated_joints)

    @property
    def actuation_matrix(self) -> FloatArray:
        """``S`` (nv, n_u) with ``tau = S u`` (zero rows for the free-flyer)."""
        s = np.zeros((self.nv, self.n_u))
        for col, i in enumerate(self.actuated_joints):
            s[self.base_nv + i, col] = 1.0
        return s

    # -- checks ---------------------------------------------------------------------------
    def _vec(self, name: str, value: ArrayLike) -> FloatArray:
        """A velocity-sized vector (nv,) (velocities, accelerations, torques)."""
        return np.ascontiguousarray(check_array(name, value, (self.nv,)))

    def _q(self, value: ArrayLike) -> FloatArray:
        """A configuration (nq,)."""
        return np.ascontiguousarray(check_array("q", value, (self.nq,)))

    def _frame_id(self, name: str) -> int:
        if name not in self.frame_names or name == "universe":
            raise UnknownNameError("frame", name, [f for f in self.frame_names if f != "universe"])
        return int(self.model.getFrameId(name))

    # -- dynamics -------------------------------------------------------------------------
    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space mass matrix ``M(q)`` (n, n) [kg m^2], symmetric.

        ``pin.crba`` fills only the upper triangle; it is mirrored here.
        """
        qv = self._q(q)
        m = np.array(pin.crba(self.model, self.data, qv)).reshape(self.nv, self.nv)
        return np.triu(m) + np.triu(m, 1).T

    def bias(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Bias forces ``b(q, qd) = C(q, qd) qd + g(q)`` (n,) [Nm] (``pin.nonLinearEffects``)."""
        qv, vv = self._q(q), self._vec("qd", qd)
        return np.array(pin.nonLinearEffects(self.model, self.data, qv, vv))

    def gravity_torque(self, q: ArrayLike) -> FloatArray:
        """Gravity part ``g(q)`` of the bias forces (n,) [Nm]."""
        qv = self._q(q)
        return np.array(pin.computeGeneralizedGravity(self.model, self.data, qv))

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Joint accelerations ``qdd = M^-1 (tau - b)`` (n,) [rad/s^2] (``pin.aba``).

        ``tau`` are joint torques (n,) [Nm]; use ``actuation_matrix @ u`` for actuator torques.
        """
        qv, vv, tv = self._q(q), self._vec("qd", qd), self._vec("tau", tau)
        return np.array(pin.aba(self.model, self.data, qv, vv, tv))

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> FloatArray:
        """Joint torques ``tau = M qdd + b`` (n,) [Nm] (``pin.rnea``)."""
        qv, vv, av = self._q(q), self._vec("qd", qd), self._vec("qdd", qdd)
        return np.array(pin.rnea(self.model, self.data, qv, vv, av))

    def state_derivative(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """``xdot = [qd, qdd]`` (2n,) for the state ``x = [q, qd]`` and actuator torques ``u``.

        Raises
        ------
        ModelError
            With a floating base (``qdot`` is not ``v`` there: integrate with ``pin.integrate``).
        """
        if self.floating_base:
            raise ModelError("state_derivative is for fixed-base models; this one floats")
        n = self.n_joints
        xv = check_array("x", x, (2 * n,))
        uv = check_array("u", u, (self.n_u,))
        qdd = self.forward_dynamics(xv[:n], xv[n:], self.actuation_matrix @ uv)
        return np.concatenate([xv[n:], qdd])

    # -- kinematics -----------------------------------------------------------------------
    def com(self, q: ArrayLike) -> FloatArray:
        """Center of mass of the whole robot in the world frame (3,) [m]."""
        qv = self._q(q)
        return np.array(pin.centerOfMass(self.model, self.data, qv))

    def com_jacobian(self, q: ArrayLike) -> FloatArray:
        """Jacobian of the center of mass (3, nv): ``dc/dt = J_c v`` [m/rad] or [m/m]."""
        qv = self._q(q)
        jac = pin.jacobianCenterOfMass(self.model, self.data, qv)
        return np.array(jac).reshape(3, self.nv)

    def frame_position(self, name: str, q: ArrayLike) -> FloatArray:
        """World position of a frame (a link, ``{link}_tip``, a joint) (3,) [m].

        Raises
        ------
        UnknownNameError
            For a frame name the model does not have; the message lists the frames.
        """
        return self.frame_placement(name, q)[:3, 3]

    def frame_placement(self, name: str, q: ArrayLike) -> FloatArray:
        """World pose of a frame as a homogeneous transform ``[[R, p], [0, 1]]`` (4, 4) [m].

        Raises
        ------
        UnknownNameError
            For a frame name the model does not have; the message lists the frames.
        """
        fid = self._frame_id(name)
        qv = self._q(q)
        pin.framesForwardKinematics(self.model, self.data, qv)
        return np.array(self.data.oMf[fid].homogeneous)

    def frame_jacobian(self, name: str, q: ArrayLike) -> FloatArray:
        """Translational Jacobian of a frame's origin in world axes, ``dp/dt = J v`` (3, nv).

        The linear rows of Pinocchio's ``LOCAL_WORLD_ALIGNED`` frame Jacobian.
        """
        fid = self._frame_id(name)
        qv = self._q(q)
        jac = pin.computeFrameJacobian(
            self.model, self.data, qv, fid, pin.ReferenceFrame.LOCAL_WORLD_ALIGNED
        )
        # Pinocchio returns an (m, 1) matrix as a 1-D array: restore the shape.
        return np.array(jac).reshape(6, self.nv)[:3, :]
