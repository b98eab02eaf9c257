"""iLQG on robots: planned on the symbolic model, executed in MuJoCo (swing-ups, push)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.ilqg.driver import ILQGOptions, ilqg
from ocskills.control.ilqg.info import ILQGInfo
from ocskills.control.plan import Plan
from ocskills.core.protocols import Dynamics
from ocskills.robots.catalog import robot_spec
from ocskills.sim.twin import MujocoTwin
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics

DT = 0.05  # [s]
CASES = {"pendulum": (5.0, 60), "double_pendulum": (10.0, 80)}  # |u| limit [Nm], horizon T
#: robot name, its swing-up plan, the planning cost and the initial state
Swingup = tuple[str, Plan[ILQGInfo], QuadraticCost, np.ndarray]


def _wrap(q: np.ndarray) -> np.ndarray:
    return (q + np.pi) % (2 * np.pi) - np.pi


def _problem(robot: str) -> tuple[OdeDynamics, QuadraticCost, np.ndarray, float, int]:
    limit, T = CASES[robot]
    model = SymbolicModel.from_spec(robot_spec(robot))
    # semi-implicit Euler at the control step: the same integrator as MuJoCo's Euler
    dyn = model.discrete(DT, "semi_implicit_euler")
    n = model.n_q
    Q = np.diag([1.0] * n + [0.1] * n) * DT
    cost = QuadraticCost(Q, 0.01 * DT * np.eye(dyn.n_u), T,
                         Q_final=np.diag([100.0] * n + [10.0] * n))
    x0 = np.zeros(2 * n)
    x0[0] = np.pi  # hanging down, at rest; the goal x = 0 is upright
    return dyn, cost, x0, limit, T


def _run_mujoco(robot: str, plan: Plan, x0: np.ndarray) -> tuple[np.ndarray, np.ndarray, int]:
    twin = MujocoTwin.from_spec(robot_spec(robot), DT, "euler")
    policy = plan.policy()
    twin.set_state(x0)
    X, U = [np.asarray(x0, float)], []
    for t in range(plan.horizon):
        u = policy.act(X[-1], t)
        U.append(u)
        X.append(twin.step(u))
    return np.array(X), np.array(U), twin.n_clamped


@pytest.fixture(scope="module", params=list(CASES))
def swingup(request: pytest.FixtureRequest) -> Swingup:
    robot = request.param
    dyn, cost, x0, limit, T = _problem(robot)
    plan = ilqg(dyn, cost, x0, np.zeros((T, dyn.n_u)), -limit, limit,
                options=ILQGOptions(max_iter=150))
    return robot, plan, cost, x0


def test_swingup_plan_reaches_upright_within_limits(swingup: Swingup) -> None:
    robot, plan, _, _ = swingup
    limit = CASES[robot][0]
    assert plan.converged, plan.info.stop_reason
    assert np.all(np.abs(plan.u) <= limit)  # limits hold exactly
    assert np.max(np.abs(plan.u)) == pytest.approx(limit)  # and are used: a real swing-up
    n = plan.x.shape[1] // 2
    # final state: angles within 0.02 rad of upright, velocities within 0.05 rad/s
    assert np.all(np.abs(_wrap(plan.x[-1, :n])) < 0.02)
    assert np.all(np.abs(plan.x[-1, n:]) < 0.05)
    # the cost decreases monotonically over the iterations (accepted steps only)
    assert np.all(np.diff(plan.cost_history) <= 1e-12 * plan.cost_history[0])
    timings = plan.info.timings
    assert timings.backward > 0 and timings.linearize > 0


def test_swingup_executed_in_mujoco(swingup: Swingup) -> None:
    robot, plan, cost, x0 = swingup
    limit = CASES[robot][0]
    X, U, n_clamped = _run_mujoco(robot, plan, x0)
    assert n_clamped == 0 and np.all(np.abs(U) <= limit)  # never commands beyond the limits
    n = X.shape[1] // 2
    assert np.all(np.abs(_wrap(X[-1, :n])) < 0.02) and np.all(np.abs(X[-1, n:]) < 0.05)
    mujoco_cost = cost.total(X, U)
    # MuJoCo's Euler step is the model's semi-implicit Euler map: the costs agree to round-off
    assert abs(mujoco_cost - plan.cost) < 1e-9 * plan.cost


def test_feedback_rejects_a_perturbed_start_in_mujoco(swingup: Swingup) -> None:
    robot, plan, _, x0 = swingup
    n = x0.shape[0] // 2
    start = x0 + np.concatenate([np.full(n, 0.03), np.zeros(n)])  # 0.03 rad off
    X_fb, _, _ = _run_mujoco(robot, plan, start)
    twin = MujocoTwin.from_spec(robot_spec(robot), DT, "euler")
    X_ol = twin.rollout(start, plan.u)  # the same controls without feedback
    err_fb = np.linalg.norm(_wrap(X_fb[-1, :n]))
    err_ol = np.linalg.norm(_wrap(X_ol[-1, :n]))
    assert err_fb < 0.1 and err_fb < 0.2 * err_ol  # the gains K do their job


def test_swingup_with_a_non_quadratic_casadi_cost() -> None:
    """A periodic CasADi cost (indefinite Hessian when hanging) needs the regularization."""
    import casadi as ca

    from ocskills.control.costs.casadi_cost import CasadiCost

    dyn, _, x0, limit, T = _problem("pendulum")
    x, u = ca.SX.sym("x", 2), ca.SX.sym("u", 1)
    stage = DT * (2.0 * (1.0 - ca.cos(x[0])) + 0.1 * x[1] ** 2 + 0.01 * u[0] ** 2)
    final = 200.0 * (1.0 - ca.cos(x[0])) + 10.0 * x[1] ** 2
    cost = CasadiCost.from_expressions(x, u, stage, final, T)
    # U0 = 0 would start on the saddle at the hanging equilibrium (zero gradient)
    plan = ilqg(dyn, cost, x0, np.full((T, 1), 1.0), -limit, limit,
                options=ILQGOptions(max_iter=150))
    assert plan.converged and max(plan.info.mu_history) > 0
    assert np.all(np.abs(plan.u) <= limit)
    assert abs(_wrap(plan.x[-1, :1])[0]) < 0.02 and abs(plan.x[-1, 1]) < 0.05  # upright
    X, U, n_clamped = _run_mujoco("pendulum", plan, x0)
    assert n_clamped == 0
    assert abs(cost.total(X, U) - plan.cost) < 1e-9 * plan.cost  # the same map: round-off


def test_balancer4_push_recovery_in_mujoco() -> None:
    """A 10 N s push (Table 8.6 velocities) recovered within the torque limits, in MuJoCo."""
    from ocskills.control.lq.lqr import dlqr
    from ocskills.tasks.balance4 import TABLE_8_6_VELOCITY

    spec = robot_spec("balancer4")
    dt, T = 0.01, 150  # [s], 1.5 s
    dyn = SymbolicModel.from_spec(spec).discrete(dt, "semi_implicit_euler")
    lim = np.array([link.effort for link in spec.links])
    Q = np.diag([100.0] * 4 + [1.0] * 4) * dt
    R = np.diag(1.0 / lim**2) * dt
    cost = QuadraticCost(Q, R, T, Q_final=np.diag([1000.0] * 4 + [100.0] * 4))
    x0 = np.concatenate([np.zeros(4), 10.0 * TABLE_8_6_VELOCITY])
    # initial controls: the clipped infinite-horizon LQR law at upright (u = 0 falls over)
    gain = dlqr(*dyn.jacobians(np.zeros(8), np.zeros(4)), Q, R).feedback
    x, U0 = x0.copy(), np.zeros((T, 4))
    for t in range(T):
        U0[t] = np.clip(gain @ x, -lim, lim)
        x = dyn.step(x, U0[t])
    plan = ilqg(dyn, cost, x0, U0, -lim, lim)
    assert plan.converged and plan.cost < cost.total(_rollout(dyn, x0, U0), U0)
    assert np.any(np.abs(plan.u) >= lim - 1e-9)  # the ankle limit is active
    twin = MujocoTwin.from_spec(spec, dt, "euler")
    policy = plan.policy()
    twin.set_state(x0)
    X, U = [x0], []
    for t in range(T):
        U.append(policy.act(X[-1], t))
        X.append(twin.step(U[-1]))
    Xa, Ua = np.array(X), np.array(U)
    assert twin.n_clamped == 0 and np.all(np.abs(Ua) <= lim)
    low, high = np.array([-0.8, -0.05, -2.0, -0.6]), np.array([0.8, 2.5, 0.1, 3.0])
    assert np.all(Xa[:, :4] >= low) and np.all(Xa[:, :4] <= high)  # never falls (Table 8.6)
    assert np.all(np.abs(Xa[-1]) < 0.01)  # back upright at rest, 0.01 rad and rad/s
    assert abs(cost.total(Xa, Ua) - plan.cost) < 1e-9 * plan.cost  # the same map: round-off


def _rollout(dyn: Dynamics, x0: np.ndarray, U: np.ndarray) -> np.ndarray:
    X = [x0]
    for u in U:
        X.append(dyn.step(X[-1], u))
    return np.array(X)
