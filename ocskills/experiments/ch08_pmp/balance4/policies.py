r"""Policies of the ``ch8-balance4`` experiment (thesis ch. 8.3.2): PMP and DMP on the balancer.

Joint order of our balancer: ankle, knee, hip, arm (the thesis lists arm, hip, knee, ankle;
:mod:`ocskills.tasks.balance4`). Every table is mapped to our order here.

PMP (ch. 8.2, Table 8.7)
    ``N = 2`` via-points, the second one the upright target ``g^{[2]} = [0, 0, 0, arm]`` (zero
    velocity); learned ``theta = [d^{[1]}, g^{[1]}, r^{[1]}, h^{[1]}, r^{[2]}, h^{[2]}]`` (29
    entries) within :func:`balance4_pmp_bounds`. AICO plans on a model with the planning step
    ``plan_dt`` (default 20 ms, i.e. ``T = 250`` planning steps for 5 s) with the torque limits
    and the joint ranges of Table 8.6 as AICO's limit terms; the plan's law ``u = k_i + K_i x``
    is held over ``plan_dt / dt`` control steps of the 10 ms task
    (:class:`~ocskills.control.policies.HeldPolicy`). A
    parameter vector whose plan fails (AICO's messages singular or diverging, which happens for
    the smallest control costs ``h`` of Table 8.7) is executed as *no* controller (zero torque
    commands plus the control noise): the robot falls within a few steps, and the search gets
    that cost (finite, so CMA-ES' ranking stays defined).
DMP (Pastor form, Table 8.5; parameters of Table 8.3)
    ``theta = [w (4 x 10), k_pos (4), k_vel (4)]``, desired trajectory from the upright start
    to the upright goal (start velocity zero), tracked by inverse dynamics eq. (5.1),
    ``u = M(q) (k_pos (y - q) + k_vel (yd - qd)) + n(q, qd)`` clipped to the torque limits
    (``tracker="id"``; :class:`~ocskills.control.tracking.controllers.InverseDynamicsPolicy`), or
    the
    torque-constrained QP (``tracker="qp"``,
    :class:`~ocskills.control.tracking.id_qp.ConstrainedInverseDynamicsPolicy`; about 10x slower).
    PI2 perturbs weights *and* gains at every step;
    :class:`~ocskills.control.policies.ScheduledInverseDynamics` is the same inverse dynamics law
    with per-step gains.
"""

from __future__ import annotations

from collections.abc import Callable, Mapping
from dataclasses import replace
from typing import Any

import numpy as np
from numpy.typing import ArrayLike

from ocskills.control.plan import Plan, TimeVaryingLinearPolicy
from ocskills.control.policies import HeldPolicy, ScheduledInverseDynamics, ZeroPolicy
from ocskills.control.tracking.controllers import DesiredTrajectory, InverseDynamicsPolicy
from ocskills.control.tracking.id_qp import ConstrainedInverseDynamicsPolicy
from ocskills.core.exceptions import ConfigError, UnknownNameError
from ocskills.core.protocols import Dynamics, Policy
from ocskills.core.shapes import FloatArray, check_array
from ocskills.movement import (
    BALANCE_DMP_CONFIG,
    BALANCE_PMP_BOUNDS,
    DmpConfig,
    DmpParameters,
    DmpPolicy,
    PlanningMovementPrimitive,
    PmpBounds,
    pmp_aico_options,
)
from ocskills.movement.pmp.failures import PLAN_FAILURES
from ocskills.tasks import make_task
from ocskills.tasks.balance4 import (
    SCALAR_PUSH_MODELS,
    TABLE_8_6_LOWER,
    TABLE_8_6_UPPER,
    Balance4Push,
)

N_Q = 4
N_BASIS = BALANCE_DMP_CONFIG.n_basis
#: Number of DMP parameters ``K D + 2 D`` (48).
DMP_DIM = N_Q * (N_BASIS + 2)
#: DMP trackers: inverse dynamics clipped to the torque limits, or the torque-constrained QP.
DMP_TRACKERS = ("id", "qp")


def balance4_pmp_bounds(duration: float = 5.0, plan_dt: float = 0.02) -> PmpBounds:
    """Table 8.7 in our joint order (:data:`~ocskills.movement.BALANCE_PMP_BOUNDS`).

    The upper bound of ``d^{[1]}`` (4.6 s) is capped at ``duration - 5 plan_dt`` for short
    smoke horizons.
    """
    d_hi = min(BALANCE_PMP_BOUNDS.duration[1], duration - 5.0 * plan_dt)
    d_lo = BALANCE_PMP_BOUNDS.duration[0]
    if d_hi <= d_lo:
        raise ConfigError(f"duration {duration} s is too short for a first phase >= {d_lo} s")
    return replace(BALANCE_PMP_BOUNDS, duration=(d_lo, d_hi))


def check_name(kind: str, name: object, valid: tuple[str, ...]) -> str:
    """``name`` if it is one of ``valid``, else :class:`UnknownNameError` naming the ``kind``."""
    if name not in valid:
        raise UnknownNameError(kind, str(name), valid)
    return str(name)


def make_balance_task(config: Mapping[str, Any], arm_target: float = 0.0,
                      push_model: str | None = None) -> Balance4Push:
    """The task of ch. 8.3.2 (``F = 25 N s``, ``sigma = 10 Nm``, ``dt = 10 ms``) of a budget.

    ``push_model`` (default: the config's ``push_model``, else ``"table"``) is Table 8.6
    (``"table"``) or the same push as an impulse at the shoulder of our model (``"shoulder"``);
    :mod:`ocskills.tasks.balance4`.
    """
    model = check_name("push model", config.get("push_model", "table")
                       if push_model is None else push_model, SCALAR_PUSH_MODELS)
    task: Balance4Push = make_task(
        "balance4-push", push=float(config.get("push", 25.0)), push_model=model,
        noise_std=float(config.get("noise_std", 10.0)),
        duration=float(config.get("duration", 5.0)), dt=float(config.get("dt", 0.01)),
        arm_target=float(arm_target))
    return task


def target_posture(arm_target: float = 0.0) -> FloatArray:
    """Upright posture ``[0, 0, 0, arm]`` (our order)."""
    return np.array([0.0, 0.0, 0.0, float(arm_target)])


class Balance4Pmp:
    """PMP of the balancing task: ``theta -> AICO plan -> held feedback law`` (module docstring).

    Parameters
    ----------
    task : Balance4Push
        The task (its ``arm_target`` sets ``g^{[2]}``).
    plan_dt : float
        Planning step [s] (a multiple of ``task.dt``).
    aico_iterations : int
        AICO's ``max_iter`` (sweeps per plan).
    dynamics : Dynamics, optional
        Planning model (default: the task's rigid-body model discretized at ``plan_dt``, RK4);
        e.g. a learned :class:`~ocskills.learn.model_learning.LwrDynamics`.
    joint_limits : bool
        Give AICO the joint ranges of Table 8.6 as state limits.
    running_state_cost : bool
        Eq. (8.3)'s state cost at every step of a phase (default) or at the via-points only
        (:mod:`ocskills.movement.pmp.viapoint_cost`).
    """

    def __init__(self, task: Balance4Push, plan_dt: float = 0.02, aico_iterations: int = 15,
                 dynamics: Dynamics | None = None, joint_limits: bool = True,
                 running_state_cost: bool = True) -> None:
        ratio = plan_dt / task.dt
        if abs(ratio - round(ratio)) > 1e-9 or round(ratio) < 1:
            raise ConfigError(f"plan_dt ({plan_dt} s) must be a multiple of dt ({task.dt} s)")
        self.task, self.plan_dt, self.ratio = task, float(plan_dt), int(round(ratio))
        self.horizon = int(round(task.duration / plan_dt))
        dyn = task.model.discrete(plan_dt, "rk4", 1) if dynamics is None else dynamics
        self.bounds = balance4_pmp_bounds(task.duration, plan_dt)
        lo, hi = task.control_bounds
        # guard="on_failure": a plan whose plain Algorithm 2 iteration diverges (frequent at
        # Table 8.7's smallest control costs) is re-run with the proximal damping of
        # ocskills.control.aico.driver instead of counting as "no controller"; working plans are
        # bit-identical to the unguarded ones.
        opts = pmp_aico_options(max_iter=int(aico_iterations), tol=1e-4,
                                compute_beliefs=False, guard="on_failure")
        x_low = x_high = None
        if joint_limits:
            x_low = np.concatenate([TABLE_8_6_LOWER, np.full(N_Q, -np.inf)])
            x_high = np.concatenate([TABLE_8_6_UPPER, np.full(N_Q, np.inf)])
        self.x0 = task.initial_state(np.random.default_rng(0))  # deterministic (table push)
        self.primitive = PlanningMovementPrimitive(
            dyn, self.x0, target_posture(task.arm_target), horizon=self.horizon, dt=plan_dt,
            bounds=self.bounds, u_low=lo, u_high=hi, x_low=x_low, x_high=x_high, options=opts,
            running_state_cost=running_state_cost)

    @property
    def dim(self) -> int:
        """Length of ``theta`` (29)."""
        return self.primitive.theta_size

    @property
    def lower(self) -> FloatArray:
        """Lower bounds of ``theta`` (durations, via-points, log factors)."""
        return self.primitive.lower

    @property
    def upper(self) -> FloatArray:
        """Upper bounds of ``theta``."""
        return self.primitive.upper

    def plan(self, theta: ArrayLike) -> Plan | None:
        """AICO's plan, or ``None`` when the planner fails numerically.

        Raises
        ------
        ShapeError, BoundsError, ConfigError
            A bad ``theta`` or configuration (only the failures of
            :data:`~ocskills.movement.pmp.failures.PLAN_FAILURES` give ``None``).
        """
        try:
            with np.errstate(all="ignore"):
                return self.primitive.plan(theta)
        except PLAN_FAILURES:
            return None

    def policy(self, theta: ArrayLike) -> tuple[Policy, bool]:
        """``(policy, planned)``: the held plan law, or :class:`ZeroPolicy` if planning failed."""
        plan = self.plan(theta)
        if plan is None:
            return ZeroPolicy(self.task.n_u), False
        law: TimeVaryingLinearPolicy = plan.policy()
        return HeldPolicy(law, self.ratio), True

    def with_dynamics(self, dynamics: Dynamics) -> Balance4Pmp:
        """The same primitive planning on other dynamics (same bounds and options)."""
        other = object.__new__(Balance4Pmp)
        other.__dict__.update(self.__dict__)
        other.primitive = self.primitive.with_dynamics(dynamics)
        return other

    def with_target(self, task: Balance4Push) -> Balance4Pmp:
        """The same primitive for a task with another arm target (``g^{[2]}`` moves)."""
        other = object.__new__(Balance4Pmp)
        other.__dict__.update(self.__dict__)
        other.task = task
        other.primitive = self.primitive.with_target(target_posture(task.arm_target))
        return other

    def via_point(self, theta: ArrayLike) -> tuple[float, FloatArray]:
        """``(d^{[1]} [s], g^{[1]} (4,))`` of ``theta``."""
        f = self.primitive.factors(theta)
        return float(f["durations"][0]), np.asarray(f["goals"][0])


def dmp_tracker_factory(task: Balance4Push, tracker: str = "id") -> Callable[..., Policy]:
    """``tracker(desired, k_pos, k_vel) -> Policy`` for :class:`~ocskills.movement.DmpPolicy`."""
    check_name("DMP tracker", tracker, DMP_TRACKERS)
    lo, hi = task.control_bounds
    model = task.model
    if tracker == "id":
        def make_id(traj: DesiredTrajectory, k_pos: FloatArray, k_vel: FloatArray) -> Policy:
            return InverseDynamicsPolicy(model, traj, k_pos, k_vel, feedforward=False,
                                         u_low=lo, u_high=hi)
        return make_id

    def make_qp(traj: DesiredTrajectory, k_pos: FloatArray, k_vel: FloatArray) -> Policy:
        return ConstrainedInverseDynamicsPolicy(model, traj, k_pos, k_vel, lo, hi,
                                                feedforward=False)
    return make_qp


def balance_dmp_config(config: Mapping[str, Any] | None = None) -> DmpConfig:
    """Table 8.5 with the budget's basis spacing ``dmp_spacing`` (``"phase"`` or ``"time"``).

    As for the via-point task (:mod:`ocskills.experiments.ch08_pmp.viapoint.experiment`) the budgets
    space the centers equally in time; ``"phase"`` is the appendix's literal text.
    """
    spacing = "phase" if config is None else str(config.get("dmp_spacing", "phase"))
    return replace(BALANCE_DMP_CONFIG, spacing=spacing)  # DmpConfig checks the name


def make_dmp_policy(task: Balance4Push, theta: ArrayLike, tracker: str = "id",
                    arm_target: float | None = None,
                    dmp_config: DmpConfig = BALANCE_DMP_CONFIG) -> DmpPolicy:
    """The DMP policy of ``theta`` (48,) from upright rest to the upright goal (Table 8.5)."""
    goal = target_posture(task.arm_target if arm_target is None else arm_target)
    return DmpPolicy.from_vector(theta, dmp_config, N_Q, np.zeros(N_Q), goal, task.dt,
                                 n_steps=task.horizon, tracker=dmp_tracker_factory(task, tracker))


def make_pi2_dmp_policy(task: Balance4Push, step_params: ArrayLike,
                        dmp_config: DmpConfig = BALANCE_DMP_CONFIG) -> Policy:
    """DMP policy with per-step parameters (T, 48): weights and gains of step ``t`` at ``t``."""
    sp = check_array("step_params", step_params, (task.horizon, DMP_DIM))
    n_w = N_Q * N_BASIS
    base = DmpParameters.from_vector(sp[0], N_Q, N_BASIS, check_bounds=False)
    noise = (sp[:, :n_w] - sp[0, :n_w]).reshape(task.horizon, N_Q, N_BASIS)
    lo, hi = task.control_bounds
    k_pos, k_vel = sp[:, n_w:n_w + N_Q], sp[:, n_w + N_Q:]

    def tracker(traj: DesiredTrajectory, _kp: FloatArray, _kv: FloatArray) -> Policy:
        return ScheduledInverseDynamics(task.model, traj, k_pos, k_vel, lo, hi)

    return DmpPolicy(dmp_config, base, np.zeros(N_Q), target_posture(task.arm_target),
                     task.dt, n_steps=task.horizon, tracker=tracker, weight_noise=noise)
