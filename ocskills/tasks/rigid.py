"""Shared machinery of the rigid-body tasks: symbolic model, MuJoCo twin, angle wrapping.

A rigid-body task runs on two backends with the same controls and noise:

- ``"symbolic"``: :meth:`SymbolicModel.discrete` with the task's integrator and substeps;
- ``"mujoco"``: the :class:`~ocskills.sim.twin.MujocoTwin` of the same URDF, stepped
  ``substeps`` times per control step with time step ``dt / substeps``.

Integrator pairs: ``"semi_implicit_euler"`` <-> MuJoCo ``"euler"`` (MuJoCo's Euler is
semi-implicit: ``qd' = qd + h qdd``, ``q' = q + h qd'``), ``"rk4"`` <-> MuJoCo ``"rk4"``; both
pairs compute the same map up to round-off. Explicit ``"euler"`` has no MuJoCo counterpart.
The twin is built without joint limits (``MujocoTwin.from_spec(..., joint_limits=False)``):
in these tasks a joint range is a fall condition (an episode end), not a mechanical stop, and
the symbolic model has no limit forces either.

:class:`PushBalanceTask` is the common part of the push-balancing tasks: the robot starts
upright with the joint velocities of a push and has fallen when a joint leaves its range.
"""

from __future__ import annotations

from abc import abstractmethod
from typing import ClassVar

import numpy as np
from numpy.typing import ArrayLike

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.sim.stepping import TwinStepper
from ocskills.sim.twin import MujocoTwin
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks.base import EpisodicTask, symmetric_bounds
from ocskills.tasks.options import check_positive, check_steps

#: Symbolic integrator -> MuJoCo integrator of the twin.
MUJOCO_INTEGRATOR = {"semi_implicit_euler": "euler", "rk4": "rk4"}
SYMBOLIC_INTEGRATORS = ("rk4", "semi_implicit_euler", "euler")


def wrap_angle(a: ArrayLike) -> FloatArray:
    """Angles wrapped to ``(-pi, pi]`` [rad]."""
    return np.asarray(np.pi - np.mod(np.pi - np.asarray(a, dtype=float), 2.0 * np.pi))


class TwinSimulator(TwinStepper):
    """The MuJoCo twin of a robot spec, stepped ``substeps`` times per control step.

    The twin has the time step ``dt / substeps`` and the MuJoCo integrator paired with the
    symbolic ``integrator`` (``Simulator`` protocol, :class:`~ocskills.sim.stepping.TwinStepper`).
    """

    def __init__(self, spec: PlanarChainSpec, dt: float, integrator: str, substeps: int) -> None:
        if integrator not in MUJOCO_INTEGRATOR:
            raise ConfigError(
                f"integrator {integrator!r} has no MuJoCo counterpart; use one of "
                f"{', '.join(MUJOCO_INTEGRATOR)} for backend='mujoco'"
            )
        # The URDF joint ranges are task-level fall conditions, not mechanical stops: the
        # symbolic model has no joint-limit forces, so the twin must not have them either
        # (MuJoCo would otherwise apply limit constraints, e.g. inside the RK4 stages of the
        # step in which a balancer falls).
        twin = MujocoTwin.from_spec(
            spec, dt / substeps, MUJOCO_INTEGRATOR[integrator], joint_limits=False
        )
        super().__init__(twin, int(substeps))


class RigidBodyTask(EpisodicTask):
    """Base of the tasks on a robot of :mod:`ocskills.robots.catalog`.

    Subclasses are dataclasses with the fields ``dt``, ``integrator`` and ``substeps`` and call
    :meth:`_build` with the robot spec in ``__post_init__`` (it validates these three fields
    and sets the symbolic model).
    """

    backends: ClassVar[tuple[str, ...]] = ("symbolic", "mujoco")
    dt: float
    integrator: str
    substeps: int
    spec: PlanarChainSpec
    model: SymbolicModel
    _dyn: OdeDynamics
    _sim: TwinSimulator | None

    def _build(self, spec: PlanarChainSpec) -> None:
        if self.integrator not in SYMBOLIC_INTEGRATORS:
            raise ConfigError(
                f"unknown integrator {self.integrator!r}; valid: {', '.join(SYMBOLIC_INTEGRATORS)}"
            )
        check_steps("substeps", self.substeps)
        check_positive(self, "dt")
        self.spec = spec
        self.model = SymbolicModel.from_spec(spec)
        self._dyn = self.model.discrete(self.dt, self.integrator, int(self.substeps))
        self._sim = None

    @property
    def dynamics(self) -> OdeDynamics:
        """Symbolic rigid-body dynamics on ``x = [q, qd]``."""
        return self._dyn

    @property
    def n_q(self) -> int:
        """Number of joints."""
        return int(self.model.n_q)

    @property
    def control_bounds(self) -> tuple[FloatArray, FloatArray]:
        """Torque limits of the robot ``|u_i| <= effort_i`` [Nm]."""
        return symmetric_bounds(self.spec.torque_limits)

    def simulator(self) -> TwinSimulator:
        """The MuJoCo twin (built once per task)."""
        if self._sim is None:
            self._sim = TwinSimulator(self.spec, self.dt, self.integrator, int(self.substeps))
        return self._sim


class PushBalanceTask(RigidBodyTask):
    """Base of the push-balancing tasks (ch. 7.5.2, 8.3.2, 10.5.1).

    The episode starts upright (``q = 0``) with the joint velocities that the push of the
    context gives, :meth:`initial_velocity`, and ends when the robot has fallen: a joint
    outside its range ``joint_ranges`` (the range is a fall condition, not a stop; the MuJoCo
    twin has no joint limits). Subclasses are dataclasses with a ``duration`` field [s] and set
    ``horizon_steps = duration_steps("duration", duration, dt)`` in ``__post_init__``.
    """

    duration: float

    @property
    @abstractmethod
    def joint_ranges(self) -> tuple[FloatArray, FloatArray]:
        """Valid joint ranges (lower, upper), each (n_q,) [rad] (the fall condition)."""

    @abstractmethod
    def initial_velocity(self, context: FloatArray) -> FloatArray:
        """Joint velocities (n_q,) [rad/s] right after the push of ``context``."""

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """Upright, ``q = 0``, with the push's velocities ``qd = initial_velocity(context)``."""
        ctx = self.sample_context(rng) if context is None else context
        if ctx is None:
            raise ConfigError(f"task {self.name!r} needs a push context")
        return np.concatenate([np.zeros(self.n_q), self.initial_velocity(ctx)])

    def fallen(self, x: FloatArray) -> bool:
        """A joint outside its range."""
        lo, hi = self.joint_ranges
        q = x[: self.n_q]
        return bool(np.any(q < lo) or np.any(q > hi))

    def terminated(self, x: FloatArray) -> bool:
        """Fallen."""
        return self.fallen(x)
