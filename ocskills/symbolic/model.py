r"""The symbolic (CasADi) rigid-body model of a robot, built from its URDF.

Notation (shared with :class:`~ocskills.numeric.pinocchio_model.PinocchioModel` and the MuJoCo
twin): ``q`` (n_q,) joint positions [rad or m] in the order of the URDF's moving joints
(depth-first from the base), ``qd`` (n_q,) velocities, ``tau`` (n_q,) joint torques [Nm],
``u`` (n_u,) torques of the actuated joints with ``tau = S u``, state ``x = [q, qd]``:

.. math:: M(q)\,\ddot q + n(q, \dot q) = S u, \qquad \dot x = [\dot q;\; M^{-1}(S u - n)].

The expressions come from :mod:`ocskills.symbolic.rigid_body`; every ``casadi.Function`` is built
once per model on first use (SX, so derivatives are exact and evaluation is fast).

For serial chains (all built-in robots) the joint order equals Pinocchio's and MuJoCo's. In a
branched tree sibling branches follow the document order of the URDF, whereas Pinocchio
(through urdfdom) visits them in the order of their joint names: compare by ``joint_names``.
"""

from __future__ import annotations

import re
from collections.abc import Sequence
from functools import cached_property

import casadi as ca
import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError, ModelError, UnknownNameError
from ocskills.core.options import is_real
from ocskills.core.shapes import FloatArray, check_array
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.robots.urdf import UrdfTree, parse_urdf
from ocskills.symbolic import rigid_body as rb
from ocskills.symbolic.ode import OdeDynamics


def _ident(text: str) -> str:
    """``text`` turned into a valid CasADi function name (letters, digits, single ``_``)."""
    parts = [p for p in re.split(r"[^A-Za-z0-9]+", text) if p]
    out = "_".join(parts) or "model"
    return out if out[0].isalpha() else f"m_{out}"


class SymbolicModel:
    """CasADi dynamics and kinematics of a fixed-base robot described by a URDF.

    Build with :meth:`from_spec` or :meth:`from_urdf`.

    Parameters
    ----------
    urdf : UrdfTree
        The parsed URDF (:func:`ocskills.robots.urdf.parse_urdf`).
    actuated : sequence of str, optional
        Names of the actuated joints; by default the joints with a positive effort limit.
    gravity : float
        Gravitational acceleration [m/s^2], acting along -z.
    name : str, optional
        Model name (defaults to the robot name of the URDF).

    Attributes
    ----------
    n_q, n_u : int
        Number of joints and of actuated joints.
    joint_names : tuple of str
        Moving joints in the order of ``q``.
    actuated_joints : tuple of int
        Indices of the actuated joints in ``q``.
    torque_limits : ndarray, shape (n_u,)
        Effort limits of the actuated joints [Nm].
    joint_limits : (ndarray, ndarray), each shape (n_q,)
        Lower and upper position limits (``-inf``/``inf`` for continuous joints).
    actuation_matrix : ndarray, shape (n_q, n_u)
        ``S`` with ``tau = S u``.
    frame_names : tuple of str
        Every link and joint name (a joint's frame is its child link's frame).
    """

    def __init__(
        self,
        urdf: UrdfTree,
        actuated: Sequence[str] | None = None,
        gravity: float = 9.81,
        name: str | None = None,
    ) -> None:
        if not np.isfinite(gravity):
            raise ModelError(f"gravity must be a finite acceleration [m/s^2], got {gravity}")
        self.urdf = urdf
        self.tree = rb.body_tree(urdf)
        self.name = name or urdf.name or "robot"
        self.gravity = float(gravity)
        self.gravity_vector: FloatArray = np.array([0.0, 0.0, -self.gravity])
        self.joint_names: tuple[str, ...] = self.tree.joint_names
        joints = {j.name: j for j in urdf.moving_joints}
        if actuated is None:
            actuated = [j for j in self.joint_names if joints[j].effort > 0.0]
        chosen = set(actuated)
        for j in chosen:
            if j not in joints:
                raise UnknownNameError("joint", j, self.joint_names)
        self.actuated_joints: tuple[int, ...] = tuple(
            i for i, j in enumerate(self.joint_names) if j in chosen
        )
        self.torque_limits: FloatArray = np.array(
            [joints[self.joint_names[i]].effort for i in self.actuated_joints]
        )
        self.joint_limits: tuple[FloatArray, FloatArray] = (
            np.array([joints[j].lower for j in self.joint_names]),
            np.array([joints[j].upper for j in self.joint_names]),
        )
        s = np.zeros((self.n_q, self.n_u))
        for col, i in enumerate(self.actuated_joints):
            s[i, col] = 1.0
        self.actuation_matrix: FloatArray = s
        self.frame_names: tuple[str, ...] = tuple(self.tree.frames)
        self._frame_fns: dict[tuple[str, str], ca.Function] = {}
        self._discrete: dict[tuple[float, str, int], OdeDynamics] = {}
        n = self.n_q
        self._q, self._qd = ca.SX.sym("q", n), ca.SX.sym("qd", n)

    # -- constructors -------------------------------------------------------------------
    @classmethod
    def from_spec(cls, spec: PlanarChainSpec) -> SymbolicModel:
        """Model of a spec, built from ``spec.to_urdf()`` with ``spec.gravity``."""
        names = [spec.joint_names[i] for i in spec.actuated_joints]
        return cls(parse_urdf(spec.to_urdf()), actuated=names, gravity=spec.gravity,
                   name=spec.name)

    @classmethod
    def from_urdf(
        cls, text: str, actuated: Sequence[str] | None = None, gravity: float = 9.81
    ) -> SymbolicModel:
        """Model from URDF text; ``actuated`` defaults to the joints with a positive effort.

        Raises
        ------
        ModelError
            If the URDF is malformed or not supported (see :func:`parse_urdf`).
        UnknownNameError
            If ``actuated`` names a joint the URDF does not have.
        """
        return cls(parse_urdf(text), actuated=actuated, gravity=gravity)

    # -- sizes ----------------------------------------------------------------------------
    @property
    def n_q(self) -> int:
        """Number of joints."""
        return self.tree.n

    @property
    def n_joints(self) -> int:
        """Number of joints (same as :attr:`n_q`)."""
        return self.tree.n

    @property
    def n_u(self) -> int:
        """Number of actuated joints."""
        return len(self.actuated_joints)

    @property
    def n_x(self) -> int:
        """State dimension ``2 n_q``."""
        return 2 * self.tree.n

    @property
    def total_mass(self) -> float:
        """Mass of the moving bodies [kg]."""
        return self.tree.total_mass

    # -- compiled CasADi functions (built once, on first use) ----------------------------
    def _fn(self, name: str, inputs: list[ca.SX], outputs: list[ca.SX],
            in_names: list[str], out_names: list[str]) -> ca.Function:
        fn = ca.Function(_ident(f"{self.name}_{name}"), inputs, outputs, in_names, out_names)
        return fn.expand()

    @cached_property
    def mass_matrix_fn(self) -> ca.Function:
        """``q -> M(q)`` (n_q, n_q) (CRBA)."""
        return self._fn("M", [self._q], [rb.mass_matrix(self.tree, self._q)], ["q"], ["M"])

    @cached_property
    def bias_fn(self) -> ca.Function:
        """``(q, qd) -> n(q, qd) = C(q, qd) qd + g(q)`` (n_q,) (RNEA with ``qdd = 0``)."""
        expr = rb.bias_forces(self.tree, self._q, self._qd, self.gravity_vector)
        return self._fn("bias", [self._q, self._qd], [expr], ["q", "qd"], ["n"])

    @cached_property
    def gravity_fn(self) -> ca.Function:
        """``q -> g(q) = n(q, 0)`` (n_q,)."""
        expr = rb.bias_forces(self.tree, self._q, ca.SX.zeros(self.n_q), self.gravity_vector)
        return self._fn("gravity", [self._q], [expr], ["q"], ["g"])

    @cached_property
    def inverse_dynamics_fn(self) -> ca.Function:
        """``(q, qd, qdd) -> tau`` (n_q,) (RNEA)."""
        qdd = ca.SX.sym("qdd", self.n_q)
        expr = rb.rnea(self.tree, self._q, self._qd, qdd, self.gravity_vector)
        return self._fn("rnea", [self._q, self._qd, qdd], [expr], ["q", "qd", "qdd"], ["tau"])

    @cached_property
    def joint_forward_dynamics_fn(self) -> ca.Function:
        """``(q, qd, tau) -> qdd = M^-1 (tau - n)`` (n_q,) for torques on all joints (ABA)."""
        tau = ca.SX.sym("tau", self.n_q)
        expr = rb.aba(self.tree, self._q, self._qd, tau, self.gravity_vector)
        return self._fn("aba", [self._q, self._qd, tau], [expr], ["q", "qd", "tau"], ["qdd"])

    @cached_property
    def forward_dynamics_fn(self) -> ca.Function:
        """``(x, u) -> xdot = [qd; M^-1 (S u - n)]`` (2 n_q,) with ``x = [q, qd]``."""
        n = self.n_q
        x, u = ca.SX.sym("x", 2 * n), ca.SX.sym("u", self.n_u)
        tau = ca.SX(self.actuation_matrix) @ u
        qdd = rb.aba(self.tree, x[:n], x[n:], tau, self.gravity_vector)
        return self._fn("xdot", [x, u], [ca.vertcat(x[n:], qdd)], ["x", "u"], ["xdot"])

    @cached_property
    def com_fn(self) -> ca.Function:
        """``q -> c(q)`` (3,): center of mass of the moving bodies in the world frame [m]."""
        return self._fn("com", [self._q], [self._com_expr], ["q"], ["com"])

    @cached_property
    def com_jacobian_fn(self) -> ca.Function:
        """``q -> dc/dq`` (3, n_q) [m/rad]."""
        jac = ca.jacobian(self._com_expr, self._q)
        return self._fn("com_jac", [self._q], [jac], ["q"], ["J"])

    @cached_property
    def energy_fn(self) -> ca.Function:
        """``(q, qd) -> (T, V)``: kinetic ``1/2 sum v_i^T I_i v_i`` and potential energy [J]."""
        kin = rb.kinetic_energy(self.tree, self._q, self._qd)
        pot = rb.potential_energy(self.tree, self._q, self.gravity_vector)
        return self._fn("energy", [self._q, self._qd], [kin, pot], ["q", "qd"], ["T", "V"])

    @cached_property
    def _com_expr(self) -> ca.SX:
        if self.tree.total_mass <= 0.0:
            raise ModelError(f"model {self.name!r} has no moving mass: no center of mass")
        return rb.center_of_mass(self.tree, self._q)

    def _check_frame(self, name: str) -> None:
        if name not in self.tree.frames:
            raise UnknownNameError("frame", name, self.frame_names)

    def frame_position_fn(self, name: str) -> ca.Function:
        """``q -> p(q)`` (3,): world position of the origin of frame ``name`` [m].

        Raises
        ------
        UnknownNameError
            If the model has no such link or joint frame.
        """
        return self._frame("pos", name)

    def frame_jacobian_fn(self, name: str) -> ca.Function:
        """``q -> dp/dq`` (3, n_q): translational Jacobian of frame ``name`` in world axes."""
        return self._frame("jac", name)

    def _frame(self, kind: str, name: str) -> ca.Function:
        self._check_frame(name)
        fn = self._frame_fns.get((kind, name))
        if fn is None:
            pos = rb.frame_pose(self.tree, name, self._q)[1]
            out = pos if kind == "pos" else ca.jacobian(pos, self._q)
            fn = self._fn(f"{name}_{kind}", [self._q], [out], ["q"], ["p" if kind == "pos"
                                                                           else "J"])
            self._frame_fns[(kind, name)] = fn
        return fn

    # -- numpy convenience ----------------------------------------------------------------
    def _vec(self, name: str, value: ArrayLike, size: int | None = None) -> FloatArray:
        return check_array(name, value, (self.n_q if size is None else size,))

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space mass matrix ``M(q)`` (n_q, n_q) [kg m^2], symmetric positive definite."""
        return np.asarray(self.mass_matrix_fn(self._vec("q", q)).full())

    def bias(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Bias forces ``n(q, qd) = C(q, qd) qd + g(q)`` (n_q,) [Nm]."""
        out = self.bias_fn(self._vec("q", q), self._vec("qd", qd))
        return np.asarray(out.full()).ravel()

    def gravity_torque(self, q: ArrayLike) -> FloatArray:
        """Gravity part ``g(q)`` of the bias forces (n_q,) [Nm]."""
        return np.asarray(self.gravity_fn(self._vec("q", q)).full()).ravel()

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> FloatArray:
        """``qdd = M^-1 (tau - n)`` (n_q,) [rad/s^2] for torques ``tau`` on ALL joints (n_q,)."""
        out = self.joint_forward_dynamics_fn(
            self._vec("q", q), self._vec("qd", qd), self._vec("tau", tau)
        )
        return np.asarray(out.full()).ravel()

    def inverse_dynamics(self, q: ArrayLike, qd: ArrayLike, qdd: ArrayLike) -> FloatArray:
        """Joint torques ``tau = M qdd + n`` (n_q,) [Nm]."""
        out = self.inverse_dynamics_fn(
            self._vec("q", q), self._vec("qd", qd), self._vec("qdd", qdd)
        )
        return np.asarray(out.full()).ravel()

    def state_derivative(self, x: ArrayLike, u: ArrayLike) -> FloatArray:
        """``xdot = [qd, qdd]`` (2 n_q,) for ``x = [q, qd]`` and actuator torques ``u`` (n_u,)."""
        out = self.forward_dynamics_fn(self._vec("x", x, self.n_x), self._vec("u", u, self.n_u))
        return np.asarray(out.full()).ravel()

    def com(self, q: ArrayLike) -> FloatArray:
        """Center of mass of the moving bodies in the world frame (3,) [m]."""
        return np.asarray(self.com_fn(self._vec("q", q)).full()).ravel()

    def com_jacobian(self, q: ArrayLike) -> FloatArray:
        """Jacobian ``d com / d q`` (3, n_q) [m/rad]."""
        return np.asarray(self.com_jacobian_fn(self._vec("q", q)).full())

    def frame_position(self, name: str, q: ArrayLike) -> FloatArray:
        """World position of frame ``name`` (a link, ``{link}_tip``, a joint) (3,) [m]."""
        fn = self.frame_position_fn(name)
        return np.asarray(fn(self._vec("q", q)).full()).ravel()

    def frame_jacobian(self, name: str, q: ArrayLike) -> FloatArray:
        """Translational Jacobian of a frame's origin in world axes ``dp/dq`` (3, n_q)."""
        fn = self.frame_jacobian_fn(name)
        return np.asarray(fn(self._vec("q", q)).full())

    def kinetic_energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """Kinetic energy ``T = 1/2 qd^T M(q) qd`` [J] (computed from the body velocities)."""
        return float(self.energy_fn(self._vec("q", q), self._vec("qd", qd))[0])

    def potential_energy(self, q: ArrayLike) -> float:
        """Potential energy ``V = sum_i m_i g z_i`` [J] (zero at ``z = 0``)."""
        return float(self.energy_fn(self._vec("q", q), np.zeros(self.n_q))[1])

    def energy(self, q: ArrayLike, qd: ArrayLike) -> float:
        """Total mechanical energy ``T + V`` [J]."""
        kin, pot = self.energy_fn(self._vec("q", q), self._vec("qd", qd))
        return float(kin) + float(pot)

    # -- discrete dynamics -----------------------------------------------------------------
    def discrete(self, dt: float, integrator: str = "rk4", substeps: int = 1) -> OdeDynamics:
        """Discrete dynamics ``x_{t+1} = Phi(x_t, u_t)`` on ``x = [q, qd]``, ``u`` (n_u,).

        Parameters
        ----------
        dt : float
            Control time step [s] (``u`` is held constant over it).
        integrator : str
            ``"rk4"``, ``"semi_implicit_euler"`` or ``"euler"``.
        substeps : int
            Integrator steps per control step.

        Returns
        -------
        OdeDynamics
            Implements the ``Dynamics`` protocol, with exact Jacobians and batching; cached
            per ``(dt, integrator, substeps)``.

        Raises
        ------
        UnknownNameError
            For an unknown integrator.
        ConfigError
            For ``dt <= 0`` or ``substeps < 1``.
        """
        if not is_real(dt) or not is_real(substeps):
            raise ConfigError(
                f"dt must be a positive number [s] and substeps an integer >= 1, got dt={dt!r}, "
                f"substeps={substeps!r}"
            )
        key = (float(dt), integrator, int(substeps))
        dyn = self._discrete.get(key)
        if dyn is None:
            dyn = OdeDynamics(
                self.forward_dynamics_fn, self.n_x, self.n_u, dt, integrator=integrator,
                n_q=self.n_q, substeps=substeps, name=_ident(self.name),
            )
            self._discrete[key] = dyn
        return dyn

    def __repr__(self) -> str:
        return (
            f"SymbolicModel({self.name!r}, n_q={self.n_q}, n_u={self.n_u}, "
            f"joints={list(self.joint_names)})"
        )
