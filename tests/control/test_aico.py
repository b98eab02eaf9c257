"""AICO with torque limits (ch. 8 appendix, Algorithm 2): exactness, limits, robots, errors."""

from __future__ import annotations

from typing import Any, Literal

import numpy as np
import pytest

from ocskills.control.aico.driver import aico, message_sweep, straight_path
from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.dynamics.linear_dynamics import LinearDynamics
from ocskills.control.dynamics.linearize import linearize_trajectory
from ocskills.control.lq.riccati import lq_model, solve_tvlqr
from ocskills.core.exceptions import (
    BoundsError,
    ConfigError,
    DivergenceError,
    ShapeError,
    SolverError,
)


def rel(a: np.ndarray, b: np.ndarray) -> float:
    return float(np.abs(a - b).max() / max(np.abs(b).max(), 1e-300))


def lq_problem(seed: int, unstable: bool, T: int = 40) -> tuple[LinearDynamics, QuadraticCost,
                                                              np.ndarray]:
    rng = np.random.default_rng(seed)
    n, m = 4, 2
    A = np.eye(n) + 0.2 * rng.standard_normal((n, n))
    rho = np.abs(np.linalg.eigvals(A)).max()
    A *= (1.15 if unstable else 0.9) / rho  # spectral radius 1.15 or 0.9
    dyn = LinearDynamics(A, rng.standard_normal((n, m)), 0.1 * rng.standard_normal(n))
    Q = np.stack([np.diag(rng.uniform(0.1, 2.0, n)) for _ in range(T + 1)])
    Q[T // 2] *= 1e4  # via-point-like: large precision at one step
    R = np.stack([np.diag(rng.uniform(0.1, 1.0, m)) for _ in range(T)])
    cost = QuadraticCost(Q, R, T, x_ref=rng.standard_normal((T + 1, n)))
    return dyn, cost, rng.standard_normal(n)


def riccati_reference(dyn: LinearDynamics, model: QuadraticModel, x0: np.ndarray, T: int) -> Any:
    lin = linearize_trajectory(dyn, np.zeros((T + 1, dyn.n_x)), np.zeros((T, dyn.n_u)))
    return solve_tvlqr(lin.A, lin.B, lin.c, model, x0)


# -- exactness ------------------------------------------------------------------------------


def test_message_sweep_equals_the_dense_joint_posterior() -> None:
    """Beliefs b_t and P(u_t | x_t) of one sweep equal those of the explicit joint Gaussian.

    Short chain (T = 4) with Q > 0, a non-zero control linear term h_t and S_0 = 10 I; the joint
    over (x_0..x_T, u_0..u_{T-1}) is built in canonical form and inverted densely. 1e-9 rel.
    """
    rng = np.random.default_rng(11)
    n, m, T = 3, 2, 4
    A = np.eye(n) + 0.3 * rng.standard_normal((T, n, n))
    B = rng.standard_normal((T, n, m))
    a = rng.standard_normal((T, n))
    G = rng.standard_normal((T + 1, n, 2))
    R = G @ np.swapaxes(G, 1, 2)  # rank-2 task precisions
    r = rng.standard_normal((T + 1, n))
    Hg = rng.standard_normal((T, m, m))
    H = Hg @ np.swapaxes(Hg, 1, 2) + 0.5 * np.eye(m)
    h = rng.standard_normal((T, m))
    Qg = rng.standard_normal((T, n, n))
    Q = 0.1 * Qg @ np.swapaxes(Qg, 1, 2) + 0.05 * np.eye(n)
    x0 = rng.standard_normal(n)
    S0 = 10.0
    sw = message_sweep(A, a, B, R, r, H, h, Q, x0, prior_precision=S0)

    N = (T + 1) * n + T * m
    Lam, eta = np.zeros((N, N)), np.zeros(N)

    def xi(t: int) -> slice:
        return slice(t * n, (t + 1) * n)

    def ui(t: int) -> slice:
        return slice((T + 1) * n + t * m, (T + 1) * n + (t + 1) * m)

    Lam[xi(0), xi(0)] += S0 * np.eye(n)
    eta[xi(0)] += S0 * x0
    for t in range(T + 1):
        Lam[xi(t), xi(t)] += R[t]
        eta[xi(t)] += r[t]
    for t in range(T):
        Lam[ui(t), ui(t)] += H[t]
        eta[ui(t)] += h[t]
        idx = np.r_[np.arange(N)[xi(t)], np.arange(N)[ui(t)], np.arange(N)[xi(t + 1)]]
        Gt = np.hstack([-A[t], -B[t], np.eye(n)])  # residual Gt z - a_t ~ N(0, Q_t)
        Qi = np.linalg.inv(Q[t])
        Lam[np.ix_(idx, idx)] += Gt.T @ Qi @ Gt
        eta[idx] += Gt.T @ Qi @ a[t]
    cov = np.linalg.inv(Lam)
    mean = cov @ eta
    assert sw.belief_mean is not None and sw.belief_cov is not None
    for t in range(T + 1):
        assert rel(sw.belief_mean[t], mean[xi(t)]) < 1e-9
        assert rel(sw.belief_cov[t], cov[xi(t), xi(t)]) < 1e-9
    for t in range(T):
        Cxx, Cux = cov[xi(t), xi(t)], cov[ui(t), xi(t)]
        O_bf = Cux @ np.linalg.inv(Cxx)
        o_bf = mean[ui(t)] - O_bf @ mean[xi(t)]
        assert rel(sw.O[t], O_bf) < 1e-9
        assert rel(sw.o[t], o_bf) < 1e-9


@pytest.mark.parametrize("unstable", [False, True])
@pytest.mark.parametrize("noise", [0.0, 1e-12])
def test_lq_problem_reproduces_riccati(unstable: bool, noise: float) -> None:
    """Gains, trajectory and cost equal time-varying LQR within 1e-6 relative (Q -> 0)."""
    dyn, cost, x0 = lq_problem(3 if unstable else 4, unstable)
    T = cost.horizon
    ref = riccati_reference(dyn, cost.quadratize(np.zeros((T + 1, 4)), np.zeros((T, 2))), x0, T)
    plan = aico(dyn, cost, x0, process_noise=noise)
    assert plan.converged and plan.iterations == 2  # one sweep is exact; the second confirms
    assert rel(plan.K, ref.K) < 1e-6
    assert rel(plan.k, ref.k) < 1e-6
    assert rel(plan.x, ref.x) < 1e-6
    assert rel(plan.u, ref.u) < 1e-6
    assert abs(plan.cost - ref.cost) < 1e-6 * abs(ref.cost)
    assert plan.info.dynamics_defect < 1e-9 * np.abs(plan.x).max()


def test_lq_trajectory_equals_the_dense_least_squares_optimum() -> None:
    """Independent of Riccati: condense x = F x0 + G u + g and solve the normal equations. 1e-6."""
    dyn, cost, x0 = lq_problem(12, True, T=25)
    T, n, m = cost.horizon, 4, 2
    F = np.zeros(((T + 1) * n, n))
    G = np.zeros(((T + 1) * n, T * m))
    g = np.zeros((T + 1) * n)
    F[:n] = np.eye(n)
    for t in range(T):
        rows, prev = slice((t + 1) * n, (t + 2) * n), slice(t * n, (t + 1) * n)
        F[rows] = dyn.A @ F[prev]
        G[rows] = dyn.A @ G[prev]
        G[rows, t * m:(t + 1) * m] += dyn.B
        g[rows] = dyn.A @ g[prev] + dyn.c
    Wx = np.zeros(((T + 1) * n, (T + 1) * n))
    for t in range(T + 1):
        Wx[t * n:(t + 1) * n, t * n:(t + 1) * n] = cost.Q[t]
    Wu = np.zeros((T * m, T * m))
    for t in range(T):
        Wu[t * m:(t + 1) * m, t * m:(t + 1) * m] = cost.R[t]
    d = F @ x0 + g - cost.x_ref.ravel()
    u_opt = np.linalg.solve(G.T @ Wx @ G + Wu, -G.T @ Wx @ d)
    x_opt = (F @ x0 + g + G @ u_opt).reshape(T + 1, n)
    plan = aico(dyn, cost, x0, process_noise=0.0)
    assert rel(plan.u, u_opt.reshape(T, m)) < 1e-6
    assert rel(plan.x, x_opt) < 1e-6
    J = cost.total(x_opt, u_opt.reshape(T, m))
    assert abs(plan.cost - J) < 1e-6 * J


def test_beliefs_concentrate_on_the_plan() -> None:
    """Belief means b_t (eq. (8.8)) equal the planned states for tiny Q.

    Tolerance 1e-5 relative: with S_0 = 1e10 I (Algorithm 2) the forward messages have
    condition numbers ~1e10, which limits their accuracy to ~1e-6.
    """
    dyn, cost, x0 = lq_problem(2, True)
    plan = aico(dyn, cost, x0, process_noise=1e-9)
    sweep = plan.info.sweep
    assert sweep is not None and sweep.belief_mean is not None and sweep.belief_cov is not None
    assert rel(sweep.belief_mean, plan.x) < 1e-5
    assert np.all(np.linalg.eigvalsh(sweep.belief_cov) > 0)


def test_process_noise_changes_the_posterior_controller() -> None:
    """With Q = 1e-2 I the posterior controller is not the LQR one (the tests above can fail)."""
    dyn, cost, x0 = lq_problem(5, False)
    T = cost.horizon
    ref = riccati_reference(dyn, cost.quadratize(np.zeros((T + 1, 4)), np.zeros((T, 2))), x0, T)
    plan = aico(dyn, cost, x0, process_noise=1e-2)
    assert rel(plan.K, ref.K) > 1e-3


def test_nonlinear_simulation_option_agrees_on_lq() -> None:
    dyn, cost, x0 = lq_problem(6, True)
    lin = aico(dyn, cost, x0, process_noise=0.0)
    nl = aico(dyn, cost, x0, process_noise=0.0, simulate="nonlinear")
    assert rel(nl.x, lin.x) < 1e-10 and rel(nl.K, lin.K) < 1e-10


# -- limits ---------------------------------------------------------------------------------


def double_integrator(T: int) -> tuple[LinearDynamics, QuadraticCost]:
    dt = 0.1
    dyn = LinearDynamics(np.array([[1.0, dt], [0.0, 1.0]]), np.array([[0.5 * dt**2], [dt]]))
    Q = np.zeros((T + 1, 2, 2))
    Q[T] = np.diag([1e3, 1e2])
    return dyn, QuadraticCost(Q, 1e-3 * np.eye(1), T, x_ref=np.array([1.0, 0.0]))


def test_torque_limits_give_the_penalised_lq_optimum() -> None:
    """Reach x = 1 in 2 s with |u| <= 1 (unconstrained optimum needs |u| ~ 1.5).

    The plan stays within the limits up to the penalty's tolerance (weight 1e6: 1e-3), its
    policy never commands outside them, and the converged plan is the Riccati optimum of the
    cost plus the active penalty terms (1e-6 relative).
    """
    T, w = 20, 1e6
    dyn, cost = double_integrator(T)
    x0 = np.zeros(2)
    free = aico(dyn, cost, x0, process_noise=0.0)
    assert np.abs(free.u).max() > 1.3
    plan = aico(dyn, cost, x0, u_low=[-1.0], u_high=[1.0], torque_limit_weight=w,
                process_noise=0.0)
    assert plan.converged
    assert np.abs(plan.u).max() <= 1.0 + 1e-3
    assert plan.info.u_limit_active > 0
    # executing the policy from perturbed starts never leaves the limits (the policy clips)
    rng = np.random.default_rng(0)
    pol = plan.policy()
    for _ in range(5):
        x = x0 + 0.5 * rng.standard_normal(2)
        for t in range(T):
            u = pol.act(x, t)
            assert -1.0 <= u[0] <= 1.0
            x = dyn.step(x, u)
    # penalised LQ problem with the converged active set
    up, lo = plan.u[:, 0] > 1.0, plan.u[:, 0] < -1.0
    wdiag = np.where(up | lo, w, 0.0)
    bound = np.where(up, 1.0, np.where(lo, -1.0, 0.0))
    qm = cost.quadratize(np.zeros((T + 1, 2)), np.zeros((T, 1)))
    pen = lq_model(np.zeros((2, 2)), wdiag[:, None, None], T, r=(-2.0 * wdiag * bound)[:, None])
    model = QuadraticModel(qm.value, qm.lx, qm.lu + pen.lu, qm.lxx, qm.luu + pen.luu, qm.lux)
    ref = riccati_reference(dyn, model, x0, T)
    assert rel(plan.K, ref.K) < 1e-6
    assert rel(plan.k, ref.k) < 1e-6
    assert rel(plan.x, ref.x) < 1e-6


def test_joint_limit_cost_keeps_the_state_inside() -> None:
    """Overshooting reach: without limits x_0 exceeds 1.02; with x <= 1.02 (weight 1e6) not."""
    T = 20
    dyn, _ = double_integrator(T)
    Q = np.zeros((T + 1, 2, 2))
    Q[T // 2] = np.diag([1e3, 0.0])  # be at 1 at mid-time ...
    Q[T] = np.diag([1e3, 1e3])  # ... and at rest at 1 at the end
    cost = QuadraticCost(Q, 1e-3 * np.eye(1), T, x_ref=np.array([1.0, 0.0]))
    x0 = np.array([0.0, 0.0])
    free = aico(dyn, cost, x0, process_noise=0.0)
    assert free.x[:, 0].max() > 1.04
    plan = aico(dyn, cost, x0, x_high=[1.02, np.inf], state_limit_weight=1e6, process_noise=0.0)
    assert plan.converged
    assert plan.x[:, 0].max() <= 1.02 + 1e-3  # penalty tolerance at weight 1e6


# -- robots, validated in MuJoCo ------------------------------------------------------------


def run_in_mujoco(spec: Any, dt: float, plan: Any, x0: np.ndarray) -> tuple[np.ndarray,
                                                                            np.ndarray]:
    from ocskills.sim.twin import MujocoTwin

    twin = MujocoTwin.from_spec(spec, dt, "euler")
    pol = plan.policy()
    twin.set_state(x0)
    X, U = [x0], []
    for t in range(plan.horizon):
        u = pol.act(X[-1], t)
        U.append(u)
        X.append(twin.step(u))
    return np.array(X), np.array(U)


@pytest.mark.parametrize("simulate", ["linear", "nonlinear"])
def test_pendulum_swing_up_in_mujoco(simulate: Literal["linear", "nonlinear"]) -> None:
    """|u| <= 5 Nm < m g l: swing-up from th = pi in 5 s (dt 0.05), from x_0 held constant, eta 1.

    Executed in MuJoCo (same URDF, Euler = semi-implicit Euler) the cost matches the plan's
    prediction within 2 %, the pendulum ends within 0.05 rad of the top, torques stay in limits.
    """
    from ocskills.robots.catalog import robot_spec
    from ocskills.symbolic.model import SymbolicModel

    spec = robot_spec("pendulum")
    dt, T = 0.05, 100
    dyn = SymbolicModel.from_spec(spec).discrete(dt, "semi_implicit_euler")
    x0 = np.array([np.pi, 0.0])
    Q = np.repeat(np.diag([0.1, 0.01])[None] * dt, T + 1, axis=0)
    Q[T] = np.diag([100.0, 10.0])
    cost = QuadraticCost(Q, 0.01 * dt * np.eye(1), T)
    plan = aico(dyn, cost, x0, u_low=[-5.0], u_high=[5.0], simulate=simulate,
                compute_beliefs=False)
    assert plan.converged
    assert np.abs(plan.x[-1]).max() < 0.05
    assert np.abs(plan.u).max() <= 5.0 * (1 + 1e-5)  # penalty tolerance at weight 1e4
    assert np.abs(plan.u).max() > 4.9  # the limit is active: a pump is needed
    X, U = run_in_mujoco(spec, dt, plan, x0)
    assert np.abs(U).max() <= 5.0
    assert np.abs(X[-1]).max() < 0.05
    mj_cost = cost.total(X, U)
    assert abs(mj_cost - plan.info.task_cost) <= 0.02 * plan.info.task_cost


def test_balancer4_push_recovery_in_mujoco() -> None:
    """F = 10 Ns push (Table 8.6 velocities) recovered with a quadratic regulation cost.

    dt 20 ms, T = 100; torque limits 70/500/500/250 Nm and the joint ranges of Table 8.6 as
    limit costs. In MuJoCo: torques within limits, joint ranges never left, back upright
    (|q| < 1e-3 rad at 2 s), cost within 2 % of the plan's prediction.
    """
    from ocskills.robots.catalog import robot_spec
    from ocskills.symbolic.model import SymbolicModel

    spec = robot_spec("balancer4")
    dt, T, F = 0.02, 100, 10.0
    dyn = SymbolicModel.from_spec(spec).discrete(dt, "semi_implicit_euler")
    x0 = np.concatenate([np.zeros(4), F * np.array([0.012, -0.074, 0.051, -0.004])])
    Q = np.repeat(np.diag([1e3] * 4 + [10.0] * 4)[None] * dt, T + 1, axis=0)
    Q[T] = np.diag([1e4] * 4 + [1e3] * 4)
    cost = QuadraticCost(Q, 1e-4 * dt * np.eye(4), T)
    effort = np.array([link.effort for link in spec.links])
    q_lo = np.array([link.lower for link in spec.links])
    q_hi = np.array([link.upper for link in spec.links])
    plan = aico(dyn, cost, x0, u_low=-effort, u_high=effort,
                x_low=np.r_[q_lo, [-np.inf] * 4], x_high=np.r_[q_hi, [np.inf] * 4])
    assert plan.converged
    assert np.all(np.abs(plan.u) <= effort * (1 + 1e-5))
    assert np.abs(plan.u[:, 0]).max() > 69.0  # the ankle limit is active
    X, U = run_in_mujoco(spec, dt, plan, x0)
    assert np.all(np.abs(U) <= effort)
    assert np.all(X[:, :4] >= q_lo) and np.all(X[:, :4] <= q_hi)
    assert np.abs(X[-1, :4]).max() < 1e-3
    mj_cost = cost.total(X, U)
    assert abs(mj_cost - plan.info.task_cost) <= 0.02 * plan.info.task_cost


# -- initialization -------------------------------------------------------------------------


def test_straight_path_through_via_points() -> None:
    X = straight_path([0.0, 0.0], [[1.0, 2.0], [3.0, 2.0]], [2, 4], 6)
    expected = np.array([[0, 0], [0.5, 1], [1, 2], [2, 2], [3, 2], [3, 2], [3, 2]])
    assert np.allclose(X, expected, rtol=0, atol=1e-15)
    with pytest.raises(ConfigError, match="strictly increasing"):
        straight_path([0.0], [[1.0], [2.0]], [3, 3], 6)


def test_initial_trajectory_does_not_change_the_lq_optimum() -> None:
    dyn, cost, x0 = lq_problem(7, False)
    T = cost.horizon
    base = aico(dyn, cost, x0, process_noise=0.0)
    X_init = straight_path(x0, [np.ones(4)], [T], T)
    other = aico(dyn, cost, x0, X_init=X_init, U_init=np.ones((T, 2)), process_noise=0.0)
    assert rel(other.K, base.K) < 1e-9 and rel(other.x, base.x) < 1e-9


# -- errors ---------------------------------------------------------------------------------


class CrossCost(QuadraticCost):
    def quadratize(self, X: Any, U: Any) -> QuadraticModel:
        qm = super().quadratize(X, U)
        return qm._replace(lux=np.ones_like(qm.lux))


def test_bad_inputs_raise_package_errors() -> None:
    dyn, cost, x0 = lq_problem(8, False, T=5)
    with pytest.raises(ShapeError, match=r"x0 must have shape \(4,\), got shape \(3,\)"):
        aico(dyn, cost, np.zeros(3))
    with pytest.raises(ShapeError,
                       match=r"init states X must have shape \(6, 4\), got shape \(3, 4\)"):
        aico(dyn, cost, x0, X_init=np.zeros((3, 4)))
    with pytest.raises(BoundsError,
                       match=r"control bounds: lower bound 1 > upper bound 0 at index 0; each"):
        aico(dyn, cost, x0, u_low=[1.0, 0.0], u_high=[0.0, 1.0])
    with pytest.raises(ConfigError, match="eta"):
        aico(dyn, cost, x0, eta=0.0)
    with pytest.raises(ConfigError, match="positive semi-definite"):
        aico(dyn, cost, x0, process_noise=-np.eye(4))
    with pytest.raises(ConfigError, match="simulate"):
        aico(dyn, cost, x0, simulate="euler")  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match="torque_limit_weight"):
        aico(dyn, cost, x0, torque_limit_weight=0.0)
    cross = CrossCost(np.eye(4), np.eye(2), 5)
    with pytest.raises(ConfigError, match="cross terms"):
        aico(dyn, cross, x0)


def test_zero_control_cost_is_rejected() -> None:
    dyn, _, x0 = lq_problem(9, False, T=5)

    class NoControlCost(QuadraticCost):
        def quadratize(self, X: Any, U: Any) -> QuadraticModel:
            qm = super().quadratize(X, U)
            return qm._replace(luu=np.zeros_like(qm.luu), lu=np.zeros_like(qm.lu))

    with pytest.raises(ConfigError, match="positive definite control cost"):
        aico(dyn, NoControlCost(np.eye(4), np.eye(2), 5), x0)


def test_singular_dynamics_need_beliefs_off() -> None:
    A = np.array([[1.0, 0.1], [0.0, 0.0]])  # singular
    dyn = LinearDynamics(A, np.array([[0.0], [1.0]]))
    cost = QuadraticCost(np.eye(2), np.eye(1), 10)
    with pytest.raises(SolverError, match="invertible"):
        aico(dyn, cost, np.ones(2))
    plan = aico(dyn, cost, np.ones(2), compute_beliefs=False)
    assert plan.converged


def test_diverging_iteration_raises() -> None:
    """Strongly unstable system with prohibitively expensive control: states explode."""
    dyn = LinearDynamics(5.0 * np.eye(2), np.array([[1.0], [0.0]]))
    cost = QuadraticCost(1e-12 * np.eye(2), 1e12 * np.eye(1), 30)
    with pytest.raises(DivergenceError,
                       match=r"AICO iteration diverged: the simulated state at step 15 is"):
        aico(dyn, cost, np.ones(2))


class NanDynamics(LinearDynamics):
    def step(self, x: Any, u: Any) -> np.ndarray:
        out = super().step(x, u)
        return np.where(np.abs(out) > 2.0, np.nan, out)


def test_nan_dynamics_raise_divergence() -> None:
    dyn = NanDynamics(np.array([[1.0, 0.1], [0.0, 1.0]]), np.array([[0.0], [0.1]]))
    cost = QuadraticCost(np.eye(2), 1e-3 * np.eye(1), 10, x_ref=np.array([5.0, 0.0]))
    with pytest.raises(DivergenceError,
                       match=r"AICO iteration diverged: the simulated state at step 1 is"):
        aico(dyn, cost, np.zeros(2), simulate="nonlinear")


def test_torque_limit_cost_term_gives_the_same_plan() -> None:
    """u_low/u_high and a TorqueLimitCost in the cost build the same prior (eq. (8.17)); 1e-10."""
    from ocskills.control.costs.limit_costs import TorqueLimitCost
    from ocskills.control.costs.sum_cost import SumCost

    T = 20
    dyn, cost = double_integrator(T)
    x0 = np.zeros(2)
    built_in = aico(dyn, cost, x0, u_low=[-1.0], u_high=[1.0], torque_limit_weight=1e3,
                    process_noise=0.0)
    as_cost = aico(dyn, SumCost(cost, TorqueLimitCost([-1.0], [1.0], 1e3, T, 2)), x0,
                   process_noise=0.0)
    assert built_in.info.u_limit_active > 0
    assert rel(as_cost.K, built_in.K) < 1e-10
    assert rel(as_cost.u, built_in.u) < 1e-10
    assert abs(as_cost.cost - built_in.cost) < 1e-10 * built_in.cost


def test_control_noise_enters_as_b_sigma_b_transpose() -> None:
    dyn, cost, x0 = lq_problem(10, False, T=15)
    std = np.array([0.3, 0.1])
    via_std = aico(dyn, cost, x0, process_noise=0.0, control_noise_std=std)
    Qu = dyn.B @ np.diag(std**2) @ dyn.B.T
    explicit = aico(dyn, cost, x0, process_noise=Qu)
    # the two Q_t differ by round-off (einsum against matmul), the messages amplify it: 1e-11
    assert rel(via_std.K, explicit.K) < 1e-11 and rel(via_std.k, explicit.k) < 1e-11
