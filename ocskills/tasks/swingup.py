r"""Swing-up tasks: pendulum (ch. 4.5.1, 7.5.1.1), acrobot (ch. 4.5.2), 2-link pendulum (7.5.1.2).

Each starts hanging down (``q_1 = pi``, other joints 0, at rest) and must reach the upright goal
``s_G = 0`` (``q = 0`` is upright for all three robots). Immediate reward of ch. 4.5 / 7.5,
``r = -c_1 |s - s_G|^2 - c_2 |a|^2``, as a cost per step:

.. math:: c(x, u) = dt\,\big(c_1 \sum_i w_i\,\operatorname{wrap}(q_i)^2
          + c_1 \sum_i w_{v}\,\dot q_i^2 + c_2 |u|^2\big)

with the angles wrapped to ``(-pi, pi]``. The thesis gives ``c_2`` (0.005, 0.025, 0.075 for the
pendulum) but not ``c_1`` nor the weights: we use ``c_1 = 1``, angle weights 1 and velocity
weight ``w_v = 0.1`` (a swing-up must pass ~9 rad/s; a unit velocity weight would make the
velocity term dominate the angle error), and the factor ``dt`` makes the cost a time integral,
which puts the episode costs in the range of the thesis' reported rewards (tens). ``time_scaled
= False`` drops the ``dt``.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.robots.catalog import robot_spec
from ocskills.tasks.options import check_nonnegative, check_steps
from ocskills.tasks.rigid import RigidBodyTask, wrap_angle


@dataclass(eq=False)
class SwingUpTask(RigidBodyTask):
    """A swing-up task on ``robot`` (see the module docstring for the cost).

    Parameters
    ----------
    robot : str
        ``"pendulum"``, ``"acrobot"`` or ``"double_pendulum"``.
    dt : float
        Control time step [s].
    horizon_steps : int
        Steps per episode.
    c1, c2 : float
        State and control weights of ``r = -c1 |s - s_G|^2 - c2 |a|^2``.
    velocity_weight : float
        Weight of the joint velocities in ``|s - s_G|^2`` (angles have weight 1).
    time_scaled : bool
        Multiply the step cost by ``dt``.
    noise_std : float
        Control noise [Nm] (the thesis explores in the policy: 0).
    random_start : bool
        Start at rest at uniformly random angles in ``[-pi, pi)`` (the thesis' data collection
        also uses episodes "starting from a random position") instead of hanging down.
    integrator : str
        ``"rk4"``, ``"semi_implicit_euler"`` or ``"euler"`` (symbolic backend).
    substeps : int
        Integrator steps per control step.
    """

    robot: str = "pendulum"
    dt: float = 0.05
    horizon_steps: int = 150
    c1: float = 1.0
    c2: float = 0.005
    velocity_weight: float = 0.1
    time_scaled: bool = True
    noise_std: float = 0.0
    random_start: bool = False
    integrator: str = "rk4"
    substeps: int = 1
    name: str = field(default="", init=False)

    def __post_init__(self) -> None:
        if self.robot not in ("pendulum", "acrobot", "double_pendulum"):
            raise ConfigError(
                f"swing-up robot must be pendulum, acrobot or double_pendulum, got {self.robot!r}"
            )
        if not self.name:
            self.name = f"{self.robot.replace('_', '-')}-swingup"
        check_nonnegative(self, "c1", "c2", "velocity_weight", "noise_std")
        check_steps("horizon_steps", self.horizon_steps)
        self._build(robot_spec(self.robot))

    @property
    def goal_state(self) -> FloatArray:
        """Upright at rest: ``s_G = 0``."""
        return np.zeros(self.n_x)

    def initial_state(
        self, rng: np.random.Generator, context: FloatArray | None = None
    ) -> FloatArray:
        """Hanging down at rest, ``q = [pi, 0, ..]``, ``qd = 0`` (or random angles at rest)."""
        x = np.zeros(self.n_x)
        if self.random_start:
            x[: self.n_q] = rng.uniform(-np.pi, np.pi, self.n_q)
        else:
            x[0] = np.pi
        return x

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """``dt (c1 (|wrap(q)|^2 + w_v |qd|^2) + c2 |u|^2)`` (module docstring)."""
        n = self.n_q
        err_q = wrap_angle(x[:n])
        state = float(np.sum(err_q**2) + self.velocity_weight * np.sum(np.square(x[n:])))
        cost = self.c1 * state + self.c2 * float(np.sum(np.square(u)))
        return cost * self.dt if self.time_scaled else cost


@dataclass(eq=False)
class PendulumSwingUp(SwingUpTask):
    """Pendulum swing-up of ch. 4.5.1: dt = 0.05 s, |u| <= 5 Nm, 150 steps, c2 = 0.005.

    The thesis' experiments use ``c2`` in {0.005, 0.025} (ch. 4.5.1) and {0.005, 0.025, 0.075}
    (ch. 7.5.1.1).
    """

    robot: str = field(default="pendulum", init=False)


@dataclass(eq=False)
class AcrobotSwingUp(SwingUpTask):
    """Acrobot swing-up of ch. 4.5.2: dt = 0.1 s, |u_elbow| <= 5 Nm, 100 steps.

    RK4 with 4 substeps (25 ms) keeps the integration accurate at the thesis' 0.1 s step;
    ``c2 = 0.01`` is our choice (not given).
    """

    robot: str = field(default="acrobot", init=False)
    dt: float = 0.1
    horizon_steps: int = 100
    c2: float = 0.01
    substeps: int = 4


@dataclass(eq=False)
class DoublePendulumSwingUp(SwingUpTask):
    """2-link pendulum swing-up of ch. 7.5.1.2: dt = 0.05 s, |u_i| <= 10 Nm, 200 steps (10 s).

    ``c2 = 0.025`` (the value of the 1-link experiments' evaluations) and the 10 s episode are
    our choices; RK4 with 2 substeps.
    """

    robot: str = field(default="double_pendulum", init=False)
    horizon_steps: int = 200
    c2: float = 0.025
    substeps: int = 2
