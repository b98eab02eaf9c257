r"""4-link push balancing of ch. 8.3.2 (and the 4-D force vector of ch. 10.5.1).

Robot ``balancer4``; our joint order is ankle, knee, hip, shoulder (arm), from the base outwards,
``x = [q_ankle, q_knee, q_hip, q_arm, qd_ankle, .., qd_arm]``. The thesis lists arm, hip, knee,
ankle; every table below is mapped to our order.

Push (``push_model``):

- ``"table"`` (default, ch. 8.3.2): the robot stands upright and the push ``F`` at the shoulder
  gives the initial velocities of Table 8.6: arm ``-0.4e-2 F``, hip ``+5.1e-2 F``, knee
  ``-7.4e-2 F``, ankle ``+1.2e-2 F`` [rad/s], i.e. in our order
  ``qd_0 = F [1.2e-2, -7.4e-2, 5.1e-2, -0.4e-2]``. Context ``s^0 = [F]``, thesis ``F = 25 N s``.
- ``"shoulder"``: the same push ``F`` [N s] applied as what the thesis says it is, a horizontal
  impulse at the shoulder of *our* model (the trunk's tip frame):
  ``qd_0 = M(0)^-1 J_shoulder(0)^T [F, 0, 0]``, for ``F = 25 N s``
  ``qd_0 = [0.028, -0.153, -1.236, -0.233]`` rad/s (mostly hip flexion). Table 8.6 was computed
  on Atkeson and Stephens' model, whose parameters the thesis does not give; on our Winter model
  its velocities carry 37 N s of momentum instead of 25 and drive the knee and the hip towards
  their -0.05 / 0.1 rad limits (README, "Movement primitives"). Context ``s^0 = [F]``.
- ``"physical"`` (ch. 10.5.1): ``s^0 = f`` (4,) are horizontal impulses [N s] on the shank,
  thigh, trunk and arm, each applied at the link's center of mass ``c_i``, and
  ``qd_0 = M^-1 sum_i J_{c_i}^T [f_i, 0, 0]``. ``c_i`` lies on the segment from the link's joint
  frame to its tip frame at the fraction ``s_i = com_i / length_i``, so
  ``J_{c_i} = (1 - s_i) J_{joint_i} + s_i J_{tip_i}`` exactly. Sampled vectors have a uniformly
  random direction and ``|f| = 25 N s`` (ch. 10.5.1 normalizes the force vector); a given
  context is used as it is (so an experiment may add its +-2.5 N s noise after normalizing).

Sign check: a physical forward push of 25 N s at the trunk's center of mass gives, in our model,
``qd_0 = [0.27, -1.46, 0.99, -0.89]`` rad/s: the signs of Table 8.6 (the magnitudes differ;
the thesis' model is Atkeson and Stephens'). Note that with the table's knee velocity
(-1.85 rad/s for 25 N s) the knee starts towards its -0.05 rad limit, so without immediate knee
torque the robot counts as fallen after a few steps.

The robot has fallen when a joint leaves the ranges of Table 8.6 (ankle [-0.8, 0.8], knee
[-0.05, 2.5], hip [-2, 0.1], arm [-0.6, 3] rad). Torque limits ankle/knee/hip/arm
70/500/500/250 Nm, control noise ``sigma = 10 Nm``, ``T = 5 s``, ``dt = 10 ms``.

Extrinsic cost, eq. (8.6):

.. math:: C(\tau) = 2\cdot 10^3 (t_s - T)^2 + (x_{t_s} - x_r)^\top R_E (x_{t_s} - x_r)
          + \sum_{t=0}^{t_s} u_t^\top H_E u_t

``t_s`` is the last time the robot has not fallen and ``x_{t_s}`` the last valid state, ``R_E``
diagonal with 1e3 on the angles and 10 on the velocities, ``H_E = 5e-6 I``; ``x_r`` is upright
at rest with the arm at ``arm_target`` (generalization experiments: 3, 2.5, .., -0.6 rad). The
sum runs over all executed controls. As step costs: ``u^T H_E u`` per step, the final term at
the end of a full episode (:meth:`Balance4Push.final_cost`), and at a fall the event cost
``2e3 (t_s - T)^2 + (x_{t_s} - x_r)^T R_E (x_{t_s} - x_r)`` with ``x_{t_s} = x_t`` the state before
the falling step; the summed costs equal eq. (8.6).
"""

from __future__ import annotations

from dataclasses import dataclass, field

import numpy as np

from ocskills.core.exceptions import ConfigError
from ocskills.core.options import is_real
from ocskills.core.records import Trajectory
from ocskills.core.shapes import FloatArray, check_array
from ocskills.robots.catalog import robot_spec
from ocskills.tasks.options import check_interval, check_nonnegative, duration_steps
from ocskills.tasks.rigid import PushBalanceTask

#: Table 8.6 initial velocity per unit push [rad/s / (N s)] in our joint order
#: (ankle, knee, hip, arm).
TABLE_8_6_VELOCITY = np.array([1.2e-2, -7.4e-2, 5.1e-2, -0.4e-2])
#: Table 8.6 joint ranges [rad] in our order.
TABLE_8_6_LOWER = np.array([-0.8, -0.05, -2.0, -0.6])
TABLE_8_6_UPPER = np.array([0.8, 2.5, 0.1, 3.0])
#: Links that the per-body impulses of the physical push act on (at their centers of mass).
PUSH_LINKS = ("shank", "thigh", "trunk", "arm")
PUSH_MODELS = ("table", "shoulder", "physical")
#: Push models whose context is the scalar ``[F]``.
SCALAR_PUSH_MODELS = ("table", "shoulder")


@dataclass(eq=False)
class Balance4Push(PushBalanceTask):
    """4-link humanoid balancing after a push (ch. 8.3.2); see the module docstring.

    Parameters
    ----------
    push : float or tuple of float, optional
        Fixed context: ``F`` [N s] (``"table"``/``"shoulder"``, default 25) or the impulse
        vector ``f`` (4,) (``"physical"``, default: sampled).
    push_model : str
        ``"table"``, ``"shoulder"`` or ``"physical"`` (module docstring).
    push_range : tuple of float, optional
        ``"table"``/``"shoulder"`` only: draw ``F ~ U(push_range)`` instead of the fixed push.
    push_norm : float
        ``"physical"``: sampled impulse vectors are normalized to this norm [N s] (25).
    arm_target : float
        Final arm angle of ``x_r`` [rad] (0).
    fall_weight, angle_weight, velocity_weight, control_weight : float
        ``2e3``, ``R_E`` entries ``1e3`` / ``10`` and ``H_E = 5e-6 I`` of eq. (8.6).
    duration : float
        ``T`` [s] (5).
    dt : float
        Control step [s] (0.01).
    noise_std : float
        Control noise ``sigma`` [Nm] (10).
    integrator, substeps
        Symbolic integrator (see :mod:`ocskills.tasks.rigid`).
    """

    push: float | tuple[float, ...] | None = None
    push_model: str = "table"
    push_range: tuple[float, float] | None = None
    push_norm: float = 25.0
    arm_target: float = 0.0
    fall_weight: float = 2e3
    angle_weight: float = 1e3
    velocity_weight: float = 10.0
    control_weight: float = 5e-6
    duration: float = 5.0
    dt: float = 0.01
    noise_std: float = 10.0
    integrator: str = "rk4"
    substeps: int = 1
    name: str = field(default="balance4-push", init=False)
    #: ``T / dt`` steps (500).
    horizon_steps: int = field(init=False)

    def __post_init__(self) -> None:
        if self.push_model not in PUSH_MODELS:
            raise ConfigError(
                f"push_model must be one of {', '.join(PUSH_MODELS)}, got {self.push_model!r}"
            )
        if self.push_model in SCALAR_PUSH_MODELS:
            if self.push is None:
                self.push = 25.0
            # numpy scalars are numbers too (np.arange, np.int64); a bool is not a push
            if not (is_real(self.push) and np.isfinite(self.push)):
                raise ConfigError(
                    f"push_model={self.push_model!r} needs a scalar push F [N s], got {self.push}"
                )
        else:
            if self.push is not None:
                check_array("push", self.push, (4,))
            if self.push_range is not None:
                raise ConfigError(
                    "push_range applies to push_model='table' or 'shoulder' only, not 'physical'"
                )
        if self.push_range is not None:
            check_interval("push_range", self.push_range)
        check_nonnegative(self, "push_norm", "fall_weight", "angle_weight", "velocity_weight",
                          "control_weight", "noise_std")
        if not (TABLE_8_6_LOWER[3] <= self.arm_target <= TABLE_8_6_UPPER[3]):
            raise ConfigError(
                f"arm_target must lie in the arm range [-0.6, 3.0] rad, got {self.arm_target}"
            )
        self.horizon_steps = duration_steps("duration", self.duration, self.dt)
        self._build(robot_spec("balancer4"))

    # -- Task protocol ---------------------------------------------------------------------
    @property
    def joint_ranges(self) -> tuple[FloatArray, FloatArray]:
        """The joint ranges of Table 8.6 (lower, upper) [rad] (the fall condition)."""
        return TABLE_8_6_LOWER.copy(), TABLE_8_6_UPPER.copy()

    @property
    def context_dim(self) -> int:
        """1 (``[F]``, table or shoulder push) or 4 (``f``, physical push)."""
        return 1 if self.push_model in SCALAR_PUSH_MODELS else 4

    @property
    def reference_state(self) -> FloatArray:
        """``x_r``: upright at rest, arm at ``arm_target``."""
        x = np.zeros(self.n_x)
        x[3] = self.arm_target
        return x

    @property
    def R_E(self) -> FloatArray:  # noqa: N802 - the thesis' symbol
        """Diagonal of ``R_E`` (8,)."""
        return np.concatenate([np.full(4, self.angle_weight), np.full(4, self.velocity_weight)])

    def sample_context(self, rng: np.random.Generator) -> FloatArray:
        """``[F]`` (fixed or ``U(push_range)``) or ``f`` (fixed or uniform direction, |f| = 25)."""
        if self.push_model in SCALAR_PUSH_MODELS:
            if self.push_range is not None:
                return np.array([rng.uniform(*self.push_range)])
            return np.array([float(self.push)])  # type: ignore[arg-type]
        if self.push is not None:
            return np.asarray(self.push, dtype=float).copy()
        g = rng.standard_normal(4)
        return self.push_norm * g / np.linalg.norm(g)

    def push_velocity(self, context: FloatArray) -> FloatArray:
        """Initial joint velocities (4,) [rad/s] of the push (module docstring)."""
        if self.push_model == "table":
            return TABLE_8_6_VELOCITY * float(context[0])
        q = np.zeros(self.n_q)
        impulse = np.zeros(self.n_q)
        if self.push_model == "shoulder":
            jac = self.model.frame_jacobian("trunk_tip", q)
            impulse += jac.T @ np.array([float(context[0]), 0.0, 0.0])
        else:
            for name, f in zip(PUSH_LINKS, context, strict=True):
                impulse += self.com_jacobian_of_link(name, q).T @ np.array([float(f), 0.0, 0.0])
        return np.asarray(np.linalg.solve(self.model.mass_matrix(q), impulse))

    def com_jacobian_of_link(self, link: str, q: FloatArray) -> FloatArray:
        """Translational Jacobian (3, 4) of a link's center of mass (module docstring)."""
        spec = next(k for k in self.spec.links if k.name == link)
        s = spec.com / spec.length
        j_joint = self.model.frame_jacobian(link, q)
        j_tip = self.model.frame_jacobian(f"{link}_tip", q)
        return np.asarray((1.0 - s) * j_joint + s * j_tip)

    def initial_velocity(self, context: FloatArray) -> FloatArray:
        """The push velocities :meth:`push_velocity` of ``context``."""
        return self.push_velocity(context)

    def state_cost(self, x: FloatArray) -> float:
        """``(x - x_r)^T R_E (x - x_r)``."""
        err = x - self.reference_state
        return float(np.sum(self.R_E * err**2))

    def step_cost(self, x: FloatArray, u: FloatArray, t: int) -> float:
        """``u^T H_E u``."""
        return self.control_weight * float(np.sum(np.square(u)))

    def final_cost(self, x: FloatArray) -> float:
        """``(x_T - x_r)^T R_E (x_T - x_r)`` (the robot stood for ``T``)."""
        return self.state_cost(x)

    def event_cost(self, x: FloatArray, u: FloatArray, x_next: FloatArray, t: int) -> float:
        """At the fall: ``2e3 (t_s - T)^2 + (x_t - x_r)^T R_E (x_t - x_r)`` with ``t_s = t dt``."""
        if not self.fallen(x_next):
            return 0.0
        return self.fall_weight * (t * self.dt - self.duration) ** 2 + self.state_cost(x)

    def extrinsic_cost(self, trajectory: Trajectory) -> float:
        """Eq. (8.6) (see :func:`balance4_cost`)."""
        return balance4_cost(self, trajectory)


def balance4_cost(task: Balance4Push, trajectory: Trajectory) -> float:
    """Eq. (8.6) computed directly from a trajectory.

    For a fallen episode of ``k`` steps the last valid state is ``x_{k-1}`` at
    ``t_s = (k - 1) dt``; otherwise ``x_{t_s} = x_k`` at ``t_s = k dt``.
    """
    k = trajectory.n_steps
    if trajectory.terminated and k > 0:
        idx = k - 1
    else:
        idx = k
    t_s = idx * trajectory.dt
    return float(
        task.fall_weight * (t_s - task.duration) ** 2
        + task.state_cost(trajectory.states[idx])
        + task.control_weight * np.sum(np.square(trajectory.controls))
    )
