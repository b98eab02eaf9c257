"""The MuJoCo twin of a robot: the simulator that checks what was planned on the model.

A :class:`MujocoTwin` is a thin class over a compiled ``MjModel`` built by
:func:`ocskills.sim.build.build_mjspec` from the robot's URDF. It exposes the same quantities
as :class:`ocskills.numeric.pinocchio_model.PinocchioModel` (``mass_matrix``, ``bias``,
``forward_dynamics``, ``com``, ``com_jacobian``, ``frame_position``) so the two can be compared,
plus stepping and rollouts. State ``x = [q, qd]`` (2n,), control ``u`` (n_u,) = motor torques [Nm].

Model queries (``mass_matrix(q)`` etc.) use a scratch ``MjData`` and never change the simulation
state held in :attr:`data`.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import UnknownNameError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.sim import rollout as _rollout
from ocskills.sim.build import build_mjspec, compile_mjspec


class MujocoTwin:
    """MuJoCo simulation of a planar chain, loaded from the same URDF as the other models.

    Parameters
    ----------
    mjspec : mujoco.MjSpec
        Spec from :func:`~ocskills.sim.build.build_mjspec` (compiled here).

    Notes
    -----
    By default the URDF joint ranges are MuJoCo limit constraints (soft stops);
    ``from_spec(..., joint_limits=False)`` builds a twin without them (:attr:`limited_joints`
    tells which joints are limited).

    Controls outside ``ctrlrange = [-effort, effort]`` are clamped by MuJoCo before they act;
    :meth:`clamp_control` gives the torques that are really applied and :attr:`n_clamped` counts
    the steps in which clamping happened.
    """

    def __init__(self, mjspec: mujoco.MjSpec) -> None:
        self.mjspec = mjspec
        self.model: mujoco.MjModel = compile_mjspec(mjspec)
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        self.joint_names: tuple[str, ...] = tuple(
            self.model.joint(j).name for j in range(self.model.njnt)
        )
        self.actuated_joints: tuple[int, ...] = tuple(
            int(self.model.jnt_dofadr[self.model.actuator_trnid[a, 0]])
            for a in range(self.model.nu)
        )
        self.ctrl_range: tuple[FloatArray, FloatArray] = (
            np.array(self.model.actuator_ctrlrange[:, 0]),
            np.array(self.model.actuator_ctrlrange[:, 1]),
        )
        self.n_clamped = 0
        #: Steps taken since the last :meth:`set_state`.
        self.step_count = 0

    @classmethod
    def from_spec(
        cls,
        spec: PlanarChainSpec,
        dt: float,
        integrator: str = "euler",
        *,
        joint_limits: bool = True,
    ) -> MujocoTwin:
        """Twin of a robot spec (built from ``spec.to_urdf()``).

        Parameters
        ----------
        spec : PlanarChainSpec
            The robot.
        dt : float
            MuJoCo time step [s].
        integrator : {"euler", "rk4"}
            MuJoCo integrator.
        joint_limits : bool
            Whether the joint ranges are limit constraints (mechanical stops, the default) or
            only recorded in the model (``False``: no limit force, the same dynamics as the
            symbolic model everywhere; for tasks in which a range is a fall condition). See
            :func:`~ocskills.sim.build.build_mjspec`.
        """
        actuated = [spec.joint_names[i] for i in spec.actuated_joints]
        return cls(build_mjspec(spec, dt, integrator, actuated=actuated,
                                joint_limits=joint_limits))

    @classmethod
    def from_urdf(
        cls,
        text: str,
        dt: float,
        integrator: str = "euler",
        *,
        actuated: Sequence[str] | None = None,
        gravity: float = 9.81,
        joint_limits: bool = True,
    ) -> MujocoTwin:
        """Twin from URDF text; ``actuated`` defaults to joints with a positive effort.

        ``joint_limits`` as in :meth:`from_spec`.
        """
        names = None if actuated is None else list(actuated)
        return cls(build_mjspec(text, dt, integrator, actuated=names, gravity=gravity,
                                joint_limits=joint_limits))

    # -- sizes ----------------------------------------------------------------------------
    @property
    def n_joints(self) -> int:
        """Number of joints ``n``."""
        return int(self.model.nv)

    @property
    def n_u(self) -> int:
        """Number of motors."""
        return int(self.model.nu)

    @property
    def dt(self) -> float:
        """Time step [s]."""
        return float(self.model.opt.timestep)

    @property
    def limited_joints(self) -> tuple[str, ...]:
        """Joints whose range acts as a limit constraint (empty with ``joint_limits=False``)."""
        return tuple(
            name for name, lim in zip(self.joint_names, self.model.jnt_limited, strict=True)
            if lim
        )

    @property
    def actuation_matrix(self) -> FloatArray:
        """``S`` (n, n_u) with joint torques ``tau = S u``."""
        s = np.zeros((self.n_joints, self.n_u))
        for col, i in enumerate(self.actuated_joints):
            s[i, col] = float(self.model.actuator_gear[col, 0])
        return s

    # -- simulation state -----------------------------------------------------------------
    def _x(self, x: ArrayLike) -> FloatArray:
        return check_array("x", x, (2 * self.n_joints,))

    def _u(self, u: ArrayLike) -> FloatArray:
        return check_array("u", u, (self.n_u,))

    def set_state(self, x: ArrayLike) -> None:
        """Reset the simulation to ``x = [q, qd]`` (2n,) at time 0."""
        _rollout.set_state(self.model, self.data, self._x(x))
        self.step_count = 0

    def get_state(self) -> FloatArray:
        """Current state ``[q, qd]`` (2n,)."""
        return np.concatenate([self.data.qpos, self.data.qvel])

    def clamp_control(self, u: ArrayLike) -> tuple[FloatArray, np.ndarray]:
        """Torques MuJoCo applies for ``u`` (clamped to ``ctrlrange``) and which were clamped."""
        uv = self._u(u)
        lo, hi = self.ctrl_range
        applied = np.clip(uv, lo, hi)
        return applied, applied != uv

    def step(self, u: ArrayLike) -> FloatArray:
        """Advance one ``mj_step`` with ``ctrl = u`` and return the next state (2n,).

        Raises
        ------
        DivergenceError
            If MuJoCo reports an instability or the state becomes non-finite; the message
            names the step (counted from the last :meth:`set_state`).
        """
        uv = self._u(u)
        if np.any(self.clamp_control(uv)[1]):
            self.n_clamped += 1
        before = _rollout.warning_counts(self.data)
        self.data.ctrl[:] = uv
        mujoco.mj_step(self.model, self.data)
        _rollout.check_step(self.data, before, self.step_count)
        self.step_count += 1
        return self.get_state()

    def rollout(self, x0: ArrayLike, controls: ArrayLike) -> FloatArray:
        """States (T + 1, 2n) of the open-loop sequence ``controls`` (T, n_u) from ``x0``.

        Leaves the simulation in the final state.
        """
        states = _rollout.rollout_loop(self.model, self.data, x0, controls)
        self.step_count = states.shape[0] - 1
        return states

    def batch_rollout(self, x0: ArrayLike, controls: ArrayLike) -> FloatArray:
        """States (B, T + 1, 2n) of many rollouts with ``mujoco.rollout``.

        See :func:`ocskills.sim.rollout.batch_rollout`.
        """
        return _rollout.batch_rollout(self.model, self._scratch, x0, controls)

    def sensors(self) -> dict[str, FloatArray]:
        """Sensor readings at the current state (after ``mj_forward``), by sensor name."""
        return _rollout.sensor_readings(self.model, self.data)

    # -- model queries (scratch data) -----------------------------------------------------
    def _forward(
        self, q: ArrayLike, qd: ArrayLike | None = None, tau: ArrayLike | None = None
    ) -> mujoco.MjData:
        n = self.n_joints
        d = self._scratch
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = check_array("q", q, (n,))
        if qd is not None:
            d.qvel[:] = check_array("qd", qd, (n,))
        if tau is not None:
            d.qfrc_applied[:] = check_array("tau", tau, (n,))
        mujoco.mj_forward(self.model, d)
        return d

    def mass_matrix(self, q: ArrayLike) -> FloatArray:
        """Joint-space mass matrix ``M(q)`` (n, n) [kg m^2] (``mj_fullM``)."""
        d = self._forward(q)
        m = np.zeros((self.n_joints, self.n_joints))
        mujoco.mj_fullM(self.model, d, m)
        return m

    def bias(self, q: ArrayLike, qd: ArrayLike) -> FloatArray:
        """Bias forces ``b(q, qd)`` (n,) [Nm] (``qfrc_bias``: Coriolis, centrifugal, gravity)."""
        return np.array(self._forward(q, qd).qfrc_bias)

    def forward_dynamics(self, q: ArrayLike, qd: ArrayLike, tau: ArrayLike) -> FloatArray:
        """Joint accelerations ``qdd`` (n,) [rad/s^2] for joint torques ``tau`` (n,) [Nm].

        MuJoCo's ``qacc``: inside the joint ranges (or on a twin without joint limits) this is
        ``M^-1 (tau - b)``; beyond a limit it includes the (soft) joint-limit constraint force.
        """
        return np.array(self._forward(q, qd, tau).qacc)

    def com(self, q: ArrayLike) -> FloatArray:
        """Center of mass of the robot (3,) [m] (``subtree_com`` of the world body)."""
        return np.array(self._forward(q).subtree_com[0])

    def com_jacobian(self, q: ArrayLike) -> FloatArray:
        """``d com / d q`` (3, n) [m/rad] (``mj_jacSubtreeCom`` of the world body)."""
        d = self._forward(q)
        jac = np.zeros((3, self.n_joints))
        mujoco.mj_jacSubtreeCom(self.model, d, jac, 0)
        return jac

    def _frame(self, name: str) -> tuple[mujoco.mjtObj, int]:
        for obj in (mujoco.mjtObj.mjOBJ_SITE, mujoco.mjtObj.mjOBJ_BODY):
            idx = mujoco.mj_name2id(self.model, obj, name)
            if idx >= 0:
                return obj, idx
        names = {self.model.site(i).name for i in range(self.model.nsite)}
        names |= {self.model.body(i).name for i in range(1, self.model.nbody)}
        raise UnknownNameError("frame", name, names)

    def frame_position(self, name: str, q: ArrayLike) -> FloatArray:
        """World position (3,) [m] of a site (``{link}_tip``) or body origin (a link frame)."""
        obj, idx = self._frame(name)
        d = self._forward(q)
        return np.array(d.site_xpos[idx] if obj == mujoco.mjtObj.mjOBJ_SITE else d.xpos[idx])

    def frame_jacobian(self, name: str, q: ArrayLike) -> FloatArray:
        """Translational Jacobian (3, n) [m/rad] of a site or body origin (``mj_jac``)."""
        obj, idx = self._frame(name)
        d = self._forward(q)
        jac = np.zeros((3, self.n_joints))
        if obj == mujoco.mjtObj.mjOBJ_SITE:
            mujoco.mj_jacSite(self.model, d, jac, None, idx)
        else:
            mujoco.mj_jacBody(self.model, d, jac, None, idx)
        return jac

    def xml_text(self) -> str:
        """The MJCF text of the model (``MjSpec.to_xml``), for inspection."""
        return str(self.mjspec.to_xml())
