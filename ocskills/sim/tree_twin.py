"""MuJoCo twin of a kinematic tree with contacts: model queries and stepping.

A :class:`TreeTwin` is a thin class over the ``MjModel`` of
:func:`ocskills.sim.tree_build.build_tree_mjspec`. Its quantities are in MuJoCo's coordinates
(``qpos`` (nq,), ``qvel`` (nv,); with a floating base the free joint comes first, see
:mod:`ocskills.robots.floating_base`); joints in the order of :attr:`TreeTwin.joint_names`
(the spec's depth-first order). Model queries use a scratch ``MjData``.
"""

from __future__ import annotations

import mujoco
import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import UnknownNameError
from ocskills.core.shapes import FloatArray, check_array
from ocskills.robots.tree_spec import TreeSpec
from ocskills.sim import rollout as _rollout
from ocskills.sim.build import compile_mjspec
from ocskills.sim.tree_build import FREE_JOINT, build_tree_mjspec


class TreeTwin:
    """MuJoCo simulation of a :class:`~ocskills.robots.tree_spec.TreeSpec`.

    Parameters
    ----------
    spec : TreeSpec
        The robot.
    mjspec : mujoco.MjSpec
        Its MuJoCo spec (from :func:`~ocskills.sim.tree_build.build_tree_mjspec`), compiled here.
    """

    def __init__(self, spec: TreeSpec, mjspec: mujoco.MjSpec) -> None:
        self.spec = spec
        self.model: mujoco.MjModel = compile_mjspec(mjspec)
        self.data = mujoco.MjData(self.model)
        self._scratch = mujoco.MjData(self.model)
        self.joint_names: tuple[str, ...] = tuple(
            self.model.joint(j).name for j in range(self.model.njnt)
            if self.model.joint(j).name != FREE_JOINT
        )
        self.root_id = int(self.model.body(spec.root.name).id)
        #: Steps taken since the last :meth:`set_state`.
        self.step_count = 0

    @classmethod
    def from_spec(cls, spec: TreeSpec, dt: float = 0.002, integrator: str = "euler", *,
                  servo_kp: float | None = None, servo_kv: float = 0.0) -> TreeTwin:
        """Twin of ``spec``; arguments as in :func:`~ocskills.sim.tree_build.build_tree_mjspec`."""
        return cls(spec, build_tree_mjspec(spec, dt, integrator, servo_kp=servo_kp,
                                           servo_kv=servo_kv))

    # -- sizes ----------------------------------------------------------------------------
    @property
    def nq(self) -> int:
        """Size of ``qpos``."""
        return int(self.model.nq)

    @property
    def nv(self) -> int:
        """Size of ``qvel``."""
        return int(self.model.nv)

    def neutral(self) -> FloatArray:
        """``qpos`` with the base at the world origin, upright, and all joints at 0."""
        return np.array(self.model.qpos0)

    # -- model queries (scratch data) -----------------------------------------------------
    def _position(self, qpos: ArrayLike) -> mujoco.MjData:
        d = self._scratch
        mujoco.mj_resetData(self.model, d)
        d.qpos[:] = check_array("qpos", qpos, (self.nq,))
        mujoco.mj_fwdPosition(self.model, d)
        return d

    def mass_matrix(self, qpos: ArrayLike) -> FloatArray:
        """Mass matrix (nv, nv) in MuJoCo's velocity coordinates (``mj_fullM``)."""
        d = self._position(qpos)
        m = np.zeros((self.nv, self.nv))
        mujoco.mj_fullM(self.model, d, m)
        return m

    def com(self, qpos: ArrayLike) -> FloatArray:
        """Center of mass of the robot (3,) [m] (``subtree_com`` of the root body)."""
        return np.array(self._position(qpos).subtree_com[self.root_id])

    def com_jacobian(self, qpos: ArrayLike) -> FloatArray:
        """CoM Jacobian (3, nv): ``dc/dt = J qvel`` (``mj_jacSubtreeCom`` of the root body)."""
        d = self._position(qpos)
        jac = np.zeros((3, self.nv))
        mujoco.mj_jacSubtreeCom(self.model, d, jac, self.root_id)
        return jac

    def frame_placement(self, name: str, qpos: ArrayLike) -> FloatArray:
        """World pose ``[[R, p], [0, 1]]`` (4, 4) of a frame's site [m].

        Raises
        ------
        UnknownNameError
            If ``name`` is not a frame of the spec.
        """
        if name not in self.spec.frame_names:
            raise UnknownNameError("frame", name, self.spec.frame_names)
        d = self._position(qpos)
        site = d.site(name)
        pose = np.eye(4)
        pose[:3, :3] = np.array(site.xmat).reshape(3, 3)
        pose[:3, 3] = site.xpos
        return pose

    # -- simulation -----------------------------------------------------------------------
    def set_state(self, qpos: ArrayLike, qvel: ArrayLike | None = None) -> None:
        """Reset the simulation to ``(qpos, qvel)`` (zero velocity by default) at time 0."""
        qv = np.zeros(self.nv) if qvel is None else check_array("qvel", qvel, (self.nv,))
        x = np.concatenate([check_array("qpos", qpos, (self.nq,)), qv])
        _rollout.set_state(self.model, self.data, x)
        mujoco.mj_forward(self.model, self.data)
        self.step_count = 0

    def step(self, ctrl: ArrayLike) -> None:
        """Advance one ``mj_step`` with ``ctrl`` (nu,) (torques, or servo targets [rad]).

        Raises
        ------
        DivergenceError
            If MuJoCo reports an instability or the state becomes non-finite.
        """
        self.data.ctrl[:] = check_array("ctrl", ctrl, (int(self.model.nu),))
        before = _rollout.warning_counts(self.data)
        mujoco.mj_step(self.model, self.data)
        _rollout.check_step(self.data, before, self.step_count)
        self.step_count += 1

    def sensors(self) -> dict[str, FloatArray]:
        """Sensor readings at the current state (after ``mj_forward``), by sensor name."""
        return _rollout.sensor_readings(self.model, self.data)
