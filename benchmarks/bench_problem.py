r"""The planner benchmark's problem: one 4-link balancing task shared by every planner.

The same problem for every planner (issue 3, "Experiments and benchmarks"): the 4-link balancer
``balancer4`` (joint order ankle, knee, hip, shoulder) after a push of ``F = 10 N s``,

- dynamics: semi-implicit Euler, ``dt = 10 ms``, ``T = 500`` steps (5 s);
  ``qd' = qd + dt qdd(q, qd, u)``, ``q' = q + dt qd'`` (crocoddyl's
  ``IntegratedActionModelEuler`` is the same scheme; the peer set-up checks that its next state
  and Jacobians equal ours to 1e-9);
- ``x_0 = [0, F [1.2e-2, -7.4e-2, 5.1e-2, -0.4e-2]]`` (Table 8.6 push velocities, our order);
- cost (our convention, no factor 1/2)

  .. math:: J = \sum_{t=0}^{T-1} (x_t^T Q x_t + u_t^T R u_t) + x_T^T Q_T x_T,

  ``Q = dt diag(1e3 [1/rad^2] on the angles, 10 [s^2/rad^2] on the velocities)``,
  ``R = dt 5e-6 I [1/(N m)^2]`` (``H_E`` of eq. (8.6)),
  ``Q_T = diag(1e4 on the angles, 1e3 on the velocities)`` (crocoddyl's weights follow in
  :mod:`crocoddyl_peer`);
- torque limits ``|u| <= (70, 500, 500, 250) N m``;
- the same initial guess for every planner: the infinite-horizon discrete LQR law at upright,
  clipped to the limits, rolled out from ``x_0`` (zero torques let the robot fall).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from numpy.typing import NDArray

from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.lq.lqr import dlqr
from ocskills.core.protocols import Dynamics
from ocskills.robots.catalog import robot_spec
from ocskills.symbolic.model import SymbolicModel
from ocskills.tasks.balance4 import TABLE_8_6_VELOCITY

FloatArray = NDArray[np.float64]

ROBOT = "balancer4"
#: Robots of the benchmark: the 4-link balancer (the default), the 2-link balancer and the
#: pendulum, all regulated to upright after a push.
ROBOTS = ("balancer4", "balancer2", "pendulum")
#: Joint velocities per unit push [rad/s per N s]: Table 8.6 for balancer4, its first two
#: entries for balancer2 (ankle, hip); for the pendulum 0.2 (Table 8.6's ankle entry, 0.012,
#: hardly saturates its 5 N m; 0.3 makes it fall).
PUSH_VELOCITY = {"balancer4": TABLE_8_6_VELOCITY, "balancer2": TABLE_8_6_VELOCITY[:2],
                 "pendulum": np.array([0.2])}


@dataclass(frozen=True)
class BenchConfig:
    """Size and budget of one benchmark run."""

    horizon: int = 500
    robot: str = ROBOT
    dt: float = 0.01  # [s]
    push: float = 10.0  # [N s]
    max_iter: int = 100
    repeats: int = 5
    warmup: bool = True
    angle_weight: float = 1e3  # [1/rad^2 per s]
    velocity_weight: float = 10.0  # [s^2/rad^2 per s]
    control_weight: float = 5e-6  # [1/(N m)^2 per s]
    final_angle_weight: float = 1e4
    final_velocity_weight: float = 1e3


QUICK = BenchConfig(horizon=20, max_iter=2, repeats=1, warmup=False)


@dataclass(frozen=True)
class BenchProblem:
    """The shared balancing problem (see the module docstring)."""

    config: BenchConfig
    dynamics: Dynamics
    cost: QuadraticCost
    x0: FloatArray
    u_limit: FloatArray  # [N m]
    X0: FloatArray  # initial guess (T + 1, n_x)
    U0: FloatArray  # initial guess (T, n_u)
    Q: FloatArray  # per-step state weight diagonal (n_x,), includes dt
    R: FloatArray  # per-step control weight diagonal (n_u,), includes dt
    Q_final: FloatArray  # final state weight diagonal (n_x,)


@dataclass
class Run:
    """One solve: solution, iteration count and seconds per phase."""

    X: FloatArray
    U: FloatArray
    iterations: int
    converged: bool
    native_cost: float
    cost_history: list[float]
    wall: float  # [s]
    phases: dict[str, float]  # [s]


def lqr_initial_guess(dynamics: Dynamics, Q: FloatArray, R: FloatArray, x0: FloatArray,
                      limit: FloatArray, horizon: int) -> tuple[FloatArray, FloatArray]:
    """Rollout ``(X (T+1, n_x), U (T, n_u))`` of the clipped upright LQR law from ``x0``."""
    n_x, n_u = int(dynamics.n_x), int(dynamics.n_u)
    A, B = dynamics.jacobians(np.zeros(n_x), np.zeros(n_u))
    gain = dlqr(A, B, np.diag(Q), np.diag(R)).feedback
    X = np.empty((horizon + 1, n_x))
    U = np.empty((horizon, n_u))
    X[0] = x0
    for t in range(horizon):
        U[t] = np.clip(gain @ X[t], -limit, limit)
        X[t + 1] = dynamics.step(X[t], U[t])
    return X, U


def build_problem(config: BenchConfig) -> BenchProblem:
    """Dynamics, cost, push state, limits and initial guess of the benchmark."""
    spec = robot_spec(config.robot)
    dynamics = SymbolicModel.from_spec(spec).discrete(config.dt, "semi_implicit_euler")
    n_q = len(spec.links)
    Q = config.dt * np.r_[[config.angle_weight] * n_q, [config.velocity_weight] * n_q]
    R = config.dt * np.full(n_q, config.control_weight)
    Q_final = np.r_[[config.final_angle_weight] * n_q, [config.final_velocity_weight] * n_q]
    cost = QuadraticCost(np.diag(Q), np.diag(R), config.horizon, Q_final=np.diag(Q_final))
    limit = np.array([link.effort for link in spec.links])
    x0 = np.r_[np.zeros(n_q), config.push * PUSH_VELOCITY[config.robot]]
    X0, U0 = lqr_initial_guess(dynamics, Q, R, x0, limit, config.horizon)
    return BenchProblem(config, dynamics, cost, x0, limit, X0, U0, Q, R, Q_final)


def evaluate(problem: BenchProblem, X: FloatArray, U: FloatArray) -> tuple[float, float, float]:
    """Common cost, dynamics defect and limit excess of a solution.

    Returns ``(J(X, clip(U)), max_t |x_{t+1} - f(x_t, clip(u_t))|, max(|u| - limit, 0))``.
    """
    lim = problem.u_limit
    Uc = np.clip(U, -lim, lim)
    nxt = np.asarray(problem.dynamics.step(X[:-1], Uc))
    defect = float(np.max(np.abs(nxt - X[1:])))
    excess = float(np.max(np.maximum(np.abs(U) - lim, 0.0)))
    return problem.cost.total(X, Uc), defect, excess
