"""The optimal-control problems the control experiments and the demo plan on.

Each builder returns a :class:`ControlProblem`: discrete dynamics of the symbolic model (semi-
implicit Euler, the integrator of MuJoCo's ``Euler``, so the twin reproduces the model), a
quadratic cost, the initial state, control (and joint) limits, and the robot spec for the twin.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.ilqg.info import ILQGInfo
from ocskills.control.ilqg.options import ILQGOptions
from ocskills.control.lq.lqr import dlqr
from ocskills.control.plan import Plan, TimeVaryingLinearPolicy
from ocskills.control.problem import OptimalControlProblem
from ocskills.control.solve import solve
from ocskills.core.rollout import simulate
from ocskills.core.types import FloatArray
from ocskills.robots.catalog import robot_spec
from ocskills.robots.chain_spec import PlanarChainSpec
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks.balance4 import TABLE_8_6_LOWER, TABLE_8_6_UPPER, TABLE_8_6_VELOCITY


@dataclass(frozen=True)
class ControlProblem:
    """A planning problem on a robot of ``ocskills.robots.catalog``."""

    name: str
    spec: PlanarChainSpec
    dynamics: OdeDynamics
    cost: QuadraticCost
    x0: FloatArray
    u_low: FloatArray
    u_high: FloatArray
    q_low: FloatArray | None = None
    q_high: FloatArray | None = None

    @property
    def dt(self) -> float:
        """Control step [s]."""
        return self.dynamics.dt

    @property
    def horizon(self) -> int:
        """Number of control steps."""
        return self.cost.horizon

    def optimal_control_problem(self, joint_limits: bool = False) -> OptimalControlProblem:
        """The problem with its torque limits and, if asked and known, its joint ranges."""
        x_bounds = None
        if joint_limits and self.q_low is not None and self.q_high is not None:
            n = self.spec.n_joints
            x_bounds = (np.r_[self.q_low, [-np.inf] * n], np.r_[self.q_high, [np.inf] * n])
        return OptimalControlProblem(self.dynamics, self.cost, self.x0,
                                     u_bounds=(self.u_low, self.u_high),
                                     x_bounds=(None, None) if x_bounds is None else x_bounds)


def swingup_problem(
    robot: str = "pendulum", horizon: int = 100, dt: float = 0.05
) -> ControlProblem:
    """Swing-up from hanging at rest to upright, torque-limited (pendulum: |u| <= 5 Nm).

    Cost ``sum_t dt (0.1 |q|^2 + 0.01 |qd|^2 + 0.01 |u|^2) + 100 |q_T|^2 + 10 |qd_T|^2``.
    """
    spec = robot_spec(robot)
    model = SymbolicModel.from_spec(spec)
    n = model.n_q
    cost = QuadraticCost(np.diag([0.1] * n + [0.01] * n) * dt, 0.01 * dt * np.eye(model.n_u),
                         horizon, Q_final=np.diag([100.0] * n + [10.0] * n))
    x0 = np.zeros(2 * n)
    x0[0] = np.pi
    lim = spec.torque_limits
    return ControlProblem(f"{robot}-swingup", spec, model.discrete(dt, "semi_implicit_euler"),
                          cost, x0, -lim, lim)


def balance4_push_problem(
    force: float = 10.0, horizon: int = 100, dt: float = 0.02
) -> ControlProblem:
    """4-link push recovery: Table 8.6 velocities for ``force`` [N s], regulation to upright.

    Cost ``sum_t dt (1e3 |q|^2 + 10 |qd|^2 + 1e-4 |u|^2) + 1e4 |q_T|^2 + 1e3 |qd_T|^2``; torque
    limits 70/500/500/250 Nm and the joint ranges of Table 8.6.
    """
    spec = robot_spec("balancer4")
    model = SymbolicModel.from_spec(spec)
    cost = QuadraticCost(np.diag([1e3] * 4 + [10.0] * 4) * dt, 1e-4 * dt * np.eye(4), horizon,
                         Q_final=np.diag([1e4] * 4 + [1e3] * 4))
    x0 = np.concatenate([np.zeros(4), force * TABLE_8_6_VELOCITY])
    lim = spec.torque_limits
    return ControlProblem(f"balance4-push-F{force:g}", spec,
                          model.discrete(dt, "semi_implicit_euler"), cost, x0, -lim, lim,
                          TABLE_8_6_LOWER.copy(), TABLE_8_6_UPPER.copy())


def clipped_lqr_controls(problem: ControlProblem) -> FloatArray:
    """Initial controls for a regulation problem: the clipped infinite-horizon LQR law.

    LQR (python-control ``dlqr``) at ``x = 0, u = 0`` with the problem's stage weights, rolled
    out on the model; iLQG started from ``u = 0`` falls into a poor local optimum on balancer4.
    """
    dyn, cost = problem.dynamics, problem.cost
    a, b = dyn.jacobians(np.zeros(dyn.n_x), np.zeros(dyn.n_u))
    gain = dlqr(a, b, cost.Q[0], cost.R[0]).feedback
    unbounded = np.full(dyn.n_u, np.inf)
    law = TimeVaryingLinearPolicy(gain[None], np.zeros((1, dyn.n_u)), -unbounded, unbounded)
    run = simulate(dyn, law, problem.x0, bounds=(problem.u_low, problem.u_high),
                   n_steps=problem.horizon, label="clipped LQR roll-out")
    return run.controls


def plan_ilqg(problem: ControlProblem, U0: FloatArray | None = None,
              max_iter: int = 400) -> Plan[ILQGInfo]:
    """Plan with iLQG within the problem's box limits (``U0`` default: 0.5 on every control)."""
    start = np.full((problem.horizon, problem.dynamics.n_u), 0.5) if U0 is None else U0
    return solve(problem.optimal_control_problem(), ILQGOptions(max_iter=max_iter), init=start)


def fallen(states: FloatArray, problem: ControlProblem) -> bool:
    """Whether a trajectory leaves the problem's joint ranges (``False`` without ranges)."""
    if problem.q_low is None or problem.q_high is None:
        return False
    q = states[:, : problem.spec.n_joints]
    return bool(np.any(q < problem.q_low) or np.any(q > problem.q_high))
