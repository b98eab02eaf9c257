r"""2-link push balancing of ch. 7.5.2 and ch. 10.5.1 (robot ``balancer2``: ankle, hip).

The robot stands upright (``q = 0``) and is pushed at the top of the torso (frame
``torso_tip``, the shoulder) by an impulse ``F`` [N s] towards +x. The push changes the joint
velocities instantly (the configuration does not move during the impact):

.. math:: M(q)\,\Delta\dot q = J_{top}(q)^\top [F, 0, 0]^\top \quad (\text{at } q = 0)

with ``M`` and the translational Jacobian ``J_top`` of ``torso_tip`` from the symbolic model.
The context is ``s^0 = [F]`` with ``F ~ U(push_range)`` (thesis: [0, 25] N s) unless ``push`` fixes
it. The robot has fallen when a joint leaves its range: ch. 7.5.2, ankle [-0.8, 0.4], hip
[-0.1, 1.5] rad (the URDF limits; default) or ch. 10.5.1, ``phi_1`` in [-0.4, 0.8], ``phi_2`` in
[-0.1, 1.6] rad (taken verbatim in our angle convention; positive = tilting forwards).
Torques: ``|u_ankle| <= 70``, ``|u_hip| <= 500`` Nm. ``T = 5 s``, ``dt = 10 ms``.

Costs (``cost`` option):

- ``"ch10.5.1"`` (default): the negative of the reward of ch. 10.5.1,
  ``C = 2000 (T_fall - 5)^2 + 0.01 sum_t a_t^T a_t`` with ``T_fall`` the time of the first
  fallen state (5 s if the robot stays up). Step cost ``0.01 |u|^2``; the fall term is the event
  cost of the falling step, so the summed step costs equal ``C``.
- ``"ch7.5.2"``: the quadratic reward of ch. 7.5, step cost ``dt (c1 (|q|^2 + w_v |qd|^2) +
  c2 |u|^2)`` (``c1 = 1``, ``w_v = 0.1``, ``c2 = 1e-4``: our choices), plus the fall penalty.

``fall_penalty`` (thesis ch. 7.5.2: 10000; default 0 with ``"ch10.5.1"`` and 10000 with
``"ch7.5.2"``) is added to the event cost of the falling step in either mode.
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.options import is_real
from ocskills.core.records import Trajectory
from ocskills.core.shapes import FloatArray
from ocskills.robots.catalog import robot_spec
from ocskills.tasks.options import check_interval, check_nonnegative, duration_steps
from ocskills.tasks.push import push_velocity_jump
from ocskills.tasks.rigid import PushBalanceTask

#: Joint ranges [rad] (ankle, hip) of the two chapters.
JOINT_RANGES = {
    "ch7.5.2": ((-0.8, 0.4), (-0.1, 1.5)),
    "ch10.5.1": ((-0.4, 0.8), (-0.1, 1.6)),
}
COST_MODES = ("ch10.5.1", "ch7.5.2")


#: Where the 2-link balancer is pushed (ch. 7.5.2 and 10.5.1 do not say): budget value -> frame
#: of ``balancer2`` (``"hip"``: the hip joint, 1 m high; ``"shoulder"``: the torso's top, 2 m).
PUSH_POINTS = {"hip": "hip", "shoulder": "torso_tip"}

@dataclass(eq=False)
class Balance2Push(PushBalanceTask):
    """2-link balancing after a push (ch. 7.5.2 / 10.5.1); see the module docstring.

    Parameters
    ----------
    push : float, optional
        Fixed push impulse [N s]; ``None`` draws ``F ~ U(push_range)``.
    push_range : tuple of float
        Range of the random push [N s] (thesis: (0, 25); ch. 10.5 noisy single force:
        (22.5, 25)).
    push_frame : str
        Frame the push acts on.
    ranges : str
        ``"ch7.5.2"`` or ``"ch10.5.1"`` joint ranges (the fall condition).
    cost : str
        ``"ch10.5.1"`` or ``"ch7.5.2"``.
    fall_penalty : float, optional
        Extra cost when the robot falls (default per ``cost``).
    c1, c2, velocity_weight : float
        Quadratic step-cost weights of the ``"ch7.5.2"`` mode.
    duration : float
        Episode length [s] (thesis: 5).
    dt : float
        Control step [s] (10 ms).
    noise_std : float
        Control noise [Nm] (0).
    integrator, substeps
        Symbolic integrator (see :mod:`ocskills.tasks.rigid`).
    """

    push: float | None = None
    push_range: tuple[float, float] = (0.0, 25.0)
    push_frame: str = "torso_tip"
    ranges: str = "ch7.5.2"
    cost: str = "ch10.5.1"
    fall_penalty: float | None = None
    c1: float = 1.0
    c2: float = 1e-4
    velocity_weight: float = 0.1
    duration: float = 5.0
    dt: float = 0.01
    noise_std: float = 0.0
    integrator: str = "rk4"
    substeps: int = 1
    name: str = field(default="balance2-push", init=False)
    penalty: float = field(init=False)
    #: ``duration / dt`` steps (500).
    horizon_steps: int = field(init=False)

    def __post_init__(self) -> None:
        if self.ranges not in JOINT_RANGES:
            raise ConfigError(
                f"ranges must be one of {', '.join(JOINT_RANGES)}, got {self.ranges!r}"
            )
        if self.cost not in COST_MODES:
            raise ConfigError(f"cost must be one of {', '.join(COST_MODES)}, got {self.cost!r}")
        check_interval("push_range", self.push_range)
        if self.push is not None and not (is_real(self.push) and np.isfinite(self.push)):
            raise ConfigError(f"push must be a finite number [N s] or None, got {self.push!r}")
        default = 0.0 if self.cost == "ch10.5.1" else 10000.0
        self.penalty = default if self.fall_penalty is None else float(self.fall_penalty)
        check_nonnegative(self, "c1", "c2", "velocity_weight", "noise_std", "penalty")
        self.horizon_steps = duration_steps("duration", self.duration, self.dt)
        self._build(robot_spec("balancer2"))
        if self.push_frame not in self.model.frame_names:
            raise ConfigError(
                f"unknown push frame {self.push_frame!r}; frames: "
                f"{', '.join(self.model.frame_names)}"
            )

    # -- Task protocol ---------------------------------------------------------------------
    @property
    def context_dim(self) -> int:
        """``s^0 = [F]``."""
        return 1

    @property
    def joint_ranges(self) -> tuple[FloatArray, FloatArray]:
        """Valid joint ranges (lower, upper) [rad] (the fall condition)."""
        (a_lo, a_hi), (h_lo, h_hi) = JOINT_RANGES[self.ranges]
        return np.array([a_lo, h_lo]), np.array([a_hi, h_hi])

    def sample_context(self, rng: np.random.Generator) -> FloatArray:
        """``[F]``: the fixed push or ``F ~ U(push_range)`` [N s]."""
        if self.push is not None:
            return np.array([float(self.push)])
        return np.array([rng.uniform(*self.push_range)])

    def push_velocity(self, impulse: float) -> FloatArray:
        """``Delta qd = M(0)^-1 J_top(0)^T [F, 0, 0]`` (2,) [rad/s]."""
        q = np.zeros(self.n_q)
        return push_velocity_jump(self.model, q, self.push_frame, [float(impulse), 0.0, 0.0])

    def initial_velocity(self, context: FloatArray) -> FloatArray:
        """The push's velocity jump for ``context = [F]``."""
        return self.push_velocity(float(context[0]))

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """``0.01 |u|^2`` (ch. 10.5.1) or the quadratic cost of ch. 7.5."""
        usq = float(np.sum(np.square(u)))
        if self.cost == "ch10.5.1":
            return 0.01 * usq
        n = self.n_q
        state = float(np.sum(x[:n] ** 2) + self.velocity_weight * np.sum(x[n:] ** 2))
        return self.dt * (self.c1 * state + self.c2 * usq)

    def event_cost(self, x: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        """At the fall: ``2000 (T_fall - 5)^2`` (ch. 10.5.1 mode) plus ``fall_penalty``."""
        if not self.fallen(x_next):
            return 0.0
        cost = self.penalty
        if self.cost == "ch10.5.1":
            cost += 2000.0 * ((t + 1) * self.dt - self.duration) ** 2
        return cost

    def extrinsic_cost(self, trajectory: Trajectory) -> float:
        """Summed step and event costs (= ``C`` of ch. 10.5.1 in that mode)."""
        return trajectory.total_step_cost


def balance2_reward_cost(
    trajectory: Trajectory, duration: float = 5.0, torque_weight: float = 0.01
) -> float:
    """``2000 (T_fall - duration)^2 + 0.01 sum a^T a`` of ch. 10.5.1 computed from a trajectory.

    ``T_fall`` is ``n_steps * dt`` for a terminated (fallen) episode, else ``duration``;
    ``torque_weight`` replaces the 0.01 (``0.01 dt``: the sum read as an integral).
    """
    t_fall = trajectory.duration if trajectory.terminated else duration
    return float(
        2000.0 * (t_fall - duration) ** 2
        + torque_weight * np.sum(np.square(trajectory.controls))
    )
