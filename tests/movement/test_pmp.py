"""Planning Movement Primitives (ch. 8.2): parameters, AICO planning, LQG optimality (ch. 8.3.1)."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control import AicoInfo, AicoOptions
from ocskills.control.costs.lq_model import lq_model
from ocskills.control.costs.trajectory_cost import QuadraticModel
from ocskills.control.lq.riccati import solve_tvlqr
from ocskills.control.plan import TimeVaryingLinearPolicy
from ocskills.core.exceptions import BoundsError, ConfigError, ShapeError, UnknownNameError
from ocskills.core.rollout import simulate
from ocskills.movement import (
    BALANCE_PMP_BOUNDS,
    PMP_AICO_OPTIONS,
    VIAPOINT_PMP_BOUNDS,
    PlanningMovementPrimitive,
    expected_affine_policy_cost,
    pmp_aico_options,
    pmp_factors,
    pmp_parameter_bounds,
    pmp_theta,
    pmp_theta_size,
    shift_via_points,
    simulate_affine_policy,
    viapoint_handset_theta,
    viapoint_lqg_cost,
)
from ocskills.movement.pmp.evaluation import affine_policy_moments
from ocskills.tasks import make_task, rollout
from ocskills.tasks.viapoint import ViaPointTask, viapoint_cost

SIGMA = 20.0  # control noise of ch. 8.3.1 [m/s^2]


@pytest.fixture(scope="module")
def task() -> ViaPointTask:
    return make_task("viapoint-1d")


@pytest.fixture(scope="module")
def pmp(task: ViaPointTask) -> PlanningMovementPrimitive:
    return PlanningMovementPrimitive(task.dynamics, _x0(task), [task.target],
                                     horizon=task.horizon)


def _x0(task: ViaPointTask) -> np.ndarray:
    """The task's fixed initial state (it draws nothing from the generator)."""
    return task.initial_state(np.random.default_rng(0))


def _zoh(dt: float, T: int) -> tuple[np.ndarray, np.ndarray]:
    """The double integrator written out by hand (independent of the task's CasADi model)."""
    A = np.array([[1.0, dt], [0.0, 1.0]])
    B = np.array([[0.5 * dt**2], [dt]])
    return np.repeat(A[None], T, axis=0), np.repeat(B[None], T, axis=0)


def _task_lq_model(task: ViaPointTask, T: int) -> QuadraticModel:
    """The extrinsic cost of ch. 8.3.1 as an LQ model, read off the formula (not ViaPointCost)."""
    Q = np.zeros((T + 1, 2, 2))
    g = np.zeros((T + 1, 2))
    Q[task.via_index] = np.diag([1e5, 0.0])
    g[task.via_index, 0] = task.via_point
    Q[T] = np.diag([1e4 * 10.0, 1e4])
    g[T, 0] = task.target
    q = -2.0 * np.einsum("tij,tj->ti", Q, g)
    const = np.einsum("ti,tij,tj->t", g, Q, g)
    R = np.full((T, 1, 1), 5.0 * task.dt * 1e-1)
    return lq_model(Q, R, T, q=q, const=const)


def test_lqg_cost_equals_extrinsic_cost_for_every_trajectory(task: ViaPointTask) -> None:
    cost = viapoint_lqg_cost(task)
    rng = np.random.default_rng(0)
    for _ in range(20):
        X = rng.normal(scale=2.0, size=(task.horizon + 1, 2))
        U = rng.normal(scale=50.0, size=(task.horizon, 1))
        ext = viapoint_cost(X, U, task.via_point, task.via_index, task.target, task.dt)
        assert cost.total(X, U) == pytest.approx(ext, rel=1e-12)  # same weights, round-off only


def test_handset_two_phase_cost_is_not_the_extrinsic_cost(task: ViaPointTask,
        pmp: PlanningMovementPrimitive) -> None:
    # eq. (8.3) charges R at every step of a phase: the read-off N = 2 parameters match the
    # via-point and final weights but add 1e3 (phi_t - g)^2 inside the phases
    theta = viapoint_handset_theta(task)
    cost = pmp.cost(theta)
    assert cost.state_weights[task.via_index, 0] == pytest.approx(1e5, rel=1e-12)
    assert cost.state_weights[-1] == pytest.approx([1e5, 1e4], rel=1e-12)
    assert cost.control_weights == pytest.approx(np.full((task.horizon, 1), 5e-3), rel=1e-12)
    assert cost.state_weights[:task.via_index, 0] == pytest.approx(1e3, rel=1e-12)
    X = np.zeros((task.horizon + 1, 2))
    ext = viapoint_cost(X, np.zeros((task.horizon, 1)), task.via_point, task.via_index,
                        task.target, task.dt)
    assert cost.total(X, np.zeros((task.horizon, 1))) > ext * 1.1


def test_optimal_pmp_is_the_lqg_optimum(task: ViaPointTask,
        pmp: PlanningMovementPrimitive) -> None:
    T = task.horizon
    A, B = _zoh(task.dt, T)
    ref = solve_tvlqr(A, B, None, _task_lq_model(task, T), _x0(task),
                      control_cov=np.full((1, 1), SIGMA**2))
    plan = pmp.plan_cost(viapoint_lqg_cost(task))
    # AICO (one sweep on the LQ problem, process noise 0) gives Riccati's gains (seen 2e-11 abs.)
    assert plan.K == pytest.approx(ref.K, rel=1e-6, abs=1e-6)
    assert plan.k == pytest.approx(ref.k, rel=1e-6, abs=1e-6)
    lq = viapoint_lqg_cost(task)
    expected = expected_affine_policy_cost(A, B, None, plan.K, plan.k, _x0(task),
                                           lq.state_weights, lq.x_ref, lq.control_weights, SIGMA)
    # AICO's law evaluated exactly under sigma = 20 equals the optimal expected cost (1e-6 rel.)
    assert expected == pytest.approx(ref.info.expected_cost, rel=1e-6)
    # and Monte Carlo through the task's own roll-out loop agrees (1000 runs, 4 standard errors)
    costs = np.array([rollout(task, plan.policy(), seed).cost for seed in range(1000)])
    assert abs(costs.mean() - expected) < 4 * costs.std() / np.sqrt(costs.size)


def test_expected_cost_without_noise_is_the_deterministic_cost(task: ViaPointTask,
        pmp: PlanningMovementPrimitive) -> None:
    plan = pmp.plan(viapoint_handset_theta(task))
    A, B = _zoh(task.dt, task.horizon)
    lq = viapoint_lqg_cost(task)
    e0 = expected_affine_policy_cost(A, B, None, plan.K, plan.k, _x0(task),
                                     lq.state_weights, lq.x_ref, lq.control_weights, 0.0)
    det = rollout(task, plan.policy(), 0, noise=False).cost
    assert e0 == pytest.approx(det, rel=1e-9)


def test_batched_simulation_matches_task_rollout(task: ViaPointTask,
        pmp: PlanningMovementPrimitive) -> None:
    plan = pmp.plan(viapoint_handset_theta(task))
    A, B = _zoh(task.dt, task.horizon)
    runs = [rollout(task, plan.policy(), seed) for seed in range(5)]
    noise = np.stack([r.trajectory.info["noise"] for r in runs])
    X, U = simulate_affine_policy(A, B, None, plan.K, plan.k, _x0(task), noise)
    for i, r in enumerate(runs):
        assert X[i] == pytest.approx(r.trajectory.states, abs=1e-10)
        assert U[i] == pytest.approx(r.trajectory.controls, abs=1e-10)


def test_batched_simulation_is_the_generic_rollout_bit_for_bit() -> None:
    """The reference loop does the arithmetic of core.rollout.simulate with the law (seed 3).

    The compiled default agrees to round-off (1e-12 relative).
    """
    rng = np.random.default_rng(3)
    T, n_x, n_u, n = 12, 3, 2, 7
    A = np.eye(n_x) + 0.1 * rng.standard_normal((T, n_x, n_x))
    B = rng.standard_normal((T, n_x, n_u))
    c = rng.standard_normal((T, n_x))
    K = np.swapaxes(rng.standard_normal((T, n_x, n_u)), 1, 2)  # a non-contiguous view
    k = rng.standard_normal((T, n_u))
    x0 = rng.standard_normal(n_x)
    noise = rng.standard_normal((n, T, n_u))
    X, U = simulate_affine_policy(A, B, c, K, k, x0, noise, compiled=False)
    law = TimeVaryingLinearPolicy(K, k, np.full(n_u, -np.inf), np.full(n_u, np.inf))
    run = simulate(lambda x, u, t: x @ A[t].T + u @ B[t].T + c[t], law, x0, noise,
                   check_finite=False)
    assert np.array_equal(X, run.states) and np.array_equal(U, run.controls)
    Xc, Uc = simulate_affine_policy(A, B, c, K, k, x0, noise)
    assert Xc == pytest.approx(X, rel=1e-12) and Uc == pytest.approx(U, rel=1e-12)
    with pytest.raises(ShapeError, match="noise"):
        simulate_affine_policy(A, B, c, K, k, x0, noise[:, 1:])


def test_moments_are_the_per_step_recursion_bit_for_bit() -> None:
    """mu, Sigma of the module docstring, step by step (seed 4; the same BLAS calls)."""
    rng = np.random.default_rng(4)
    T, n_x, n_u = 20, 3, 2
    A = np.eye(n_x) + 0.1 * rng.standard_normal((T, n_x, n_x))
    B = rng.standard_normal((T, n_x, n_u))
    c = rng.standard_normal((T, n_x))
    K = np.swapaxes(rng.standard_normal((T, n_x, n_u)), 1, 2)
    k = rng.standard_normal((T, n_u))
    x0, std = rng.standard_normal(n_x), np.array([0.5, 2.0])
    mu, S = affine_policy_moments(A, B, c, K, k, x0, std)
    Su = np.diag(std**2)
    m, P = x0.copy(), np.zeros((n_x, n_x))
    for t in range(T):
        F = A[t] + B[t] @ K[t]
        m = F @ m + B[t] @ k[t] + c[t]
        P = F @ P @ F.T + B[t] @ Su @ B[t].T
        assert np.array_equal(mu[t + 1], m) and np.array_equal(S[t + 1], P), t


def test_theta_round_trips(task: ViaPointTask,
        pmp: PlanningMovementPrimitive) -> None:
    theta = viapoint_handset_theta(task)
    f = pmp.factors(theta)
    back = pmp_theta(f["durations"], f["goals"], f["precisions"], f["control_costs"])
    assert back == pytest.approx(theta, rel=1e-14)
    assert pmp.cost(theta).to_theta() == pytest.approx(theta, rel=1e-14)
    assert pmp.from_unit(pmp.to_unit(theta)) == pytest.approx(theta, rel=1e-12)
    u = pmp.to_unit(theta)
    assert np.all((u >= 0) & (u <= 1))
    rng = np.random.default_rng(1)
    for _ in range(5):
        th = pmp.from_unit(rng.uniform(size=pmp.theta_size))
        assert pmp.to_unit(th) == pytest.approx(pmp.to_unit(pmp.cost(th).to_theta()), abs=1e-12)


def test_bounds_are_the_tables_in_log_space() -> None:
    lo, hi = pmp_parameter_bounds(VIAPOINT_PMP_BOUNDS, 2)
    assert lo == pytest.approx([0.05, -2, 0, np.log(1e-6), np.log(1e-4), 0, np.log(1e-6),
                                np.log(1e-4)])
    assert hi == pytest.approx([0.4, 2, np.log(1e6), np.log(1e4), np.log(1e-2), np.log(1e6),
                                np.log(1e4), np.log(1e-2)])
    lo4, hi4 = pmp_parameter_bounds(BALANCE_PMP_BOUNDS, 2)
    assert lo4.size == pmp_theta_size(2, 4, 4) == 29
    assert np.exp(lo4[5:13]) == pytest.approx([1e-2] * 4 + [1e-4] * 4)
    assert np.exp(hi4[13:17]) == pytest.approx([1e-3] * 4)


def test_bad_parameter_vectors_give_clear_errors(task: ViaPointTask,
        pmp: PlanningMovementPrimitive) -> None:
    theta = viapoint_handset_theta(task)
    with pytest.raises(ShapeError, match="theta"):
        pmp.plan(theta[:-1])
    bad = theta.copy()
    bad[1] = np.nan
    with pytest.raises(BoundsError, match=r"theta\[1\] \(g1\[0\]\)"):
        pmp.policy(bad)
    bad = theta.copy()
    bad[0] = 0.45
    with pytest.raises(BoundsError, match=r"d1.*\[0.05, 0.4\]"):
        pmp.cost(bad)
    bad = theta.copy()
    bad[4] = np.log(1.0)  # control cost 1 > 1e-2
    with pytest.raises(BoundsError, match="h1"):
        pmp.cost(bad)
    with pytest.raises(ConfigError, match="n_x"):
        PlanningMovementPrimitive(task.dynamics, [0.0, 0.0], [1.0], horizon=50,
                                  bounds=BALANCE_PMP_BOUNDS)
    with pytest.raises(ConfigError, match="X_init"):
        PlanningMovementPrimitive(task.dynamics, [0.0, 0.0], [1.0], horizon=50,
                                  aico_options={"X_init": None})
    free = PlanningMovementPrimitive(task.dynamics, [0.0, 0.0], [1.0], horizon=50,
                                     check_bounds=False)
    bad = theta.copy()
    bad[0] = 0.6  # beyond the horizon: the cost itself rejects it
    with pytest.raises(ConfigError, match="horizon"):
        free.cost(bad)


def test_generalization_replans_for_new_targets(task: ViaPointTask,
        pmp: PlanningMovementPrimitive) -> None:
    theta = viapoint_handset_theta(task)
    finals = []
    for target in (0.5, 1.0, 1.5):
        moved = pmp.with_target([target])
        assert moved.cost(theta).phases.goals[-1] == pytest.approx([target, 0.0])
        finals.append(moved.plan(theta).x[-1, 0])
    # LQ problem: the plan is affine in the target (equal steps, 1e-9 abs.), moving towards it
    assert finals[2] - finals[1] == pytest.approx(finals[1] - finals[0], abs=1e-9)
    assert finals[2] > finals[1] > finals[0]
    shifted = shift_via_points(theta, [0.25], 2, 1, 1)
    assert shifted[1] == pytest.approx(theta[1] + 0.25)
    assert np.delete(shifted, 1) == pytest.approx(np.delete(theta, 1))
    assert pmp_factors(shifted, 2, 1, 1)["goals"][0, 0] == pytest.approx(0.05)


def test_balance_bounds_follow_our_joint_order() -> None:
    """Via-point ranges of Table 8.6 in the model's order ankle, knee, hip, shoulder (exact)."""
    from ocskills.movement.pmp.parameters import BALANCE_PMP_BOUNDS, pmp_theta_size
    from ocskills.robots.catalog import robot_spec
    from ocskills.tasks.balance4 import TABLE_8_6_LOWER, TABLE_8_6_UPPER

    spec = robot_spec("balancer4")
    assert spec.joint_names == ("ankle", "knee", "hip", "shoulder")
    assert BALANCE_PMP_BOUNDS.goal_low == tuple(TABLE_8_6_LOWER)
    assert BALANCE_PMP_BOUNDS.goal_high == tuple(TABLE_8_6_UPPER)
    assert pmp_theta_size(2, 4, 4) == 29


def test_pmp_plans_through_solve_with_typed_options(task: ViaPointTask) -> None:
    """The keyword form aico_options and the typed options give the same plan (bitwise); the
    PMP's default AICO settings plan with Q = 0; unknown or clashing keys are ConfigErrors."""
    x0, theta = _x0(task), viapoint_handset_theta(task)
    args = (task.dynamics, x0, [task.target])
    typed = PlanningMovementPrimitive(*args, horizon=task.horizon,
                                      options=pmp_aico_options(compute_beliefs=False, tol=1e-8))
    keyword = PlanningMovementPrimitive(*args, horizon=task.horizon,
                                        aico_options={"compute_beliefs": False, "tol": 1e-8})
    a, b = typed.plan(theta), keyword.plan(theta)
    assert isinstance(a.info, AicoInfo) and a.info.process_noise.max() == 0.0
    np.testing.assert_array_equal(a.K, b.K)
    np.testing.assert_array_equal(a.x, b.x)
    assert PMP_AICO_OPTIONS.process_noise == 0.0
    assert typed.with_target([0.5]).options is typed.options  # copies keep the settings
    with pytest.raises(UnknownNameError, match="'learning_rate'.*eta"):
        PlanningMovementPrimitive(*args, horizon=task.horizon, aico_options={"learning_rate": 1})
    with pytest.raises(ConfigError, match="either as options or as aico_options"):
        PlanningMovementPrimitive(*args, horizon=task.horizon, options=AicoOptions(),
                                  aico_options={})
    with pytest.raises(ConfigError, match="must be AicoOptions"):
        PlanningMovementPrimitive(*args, horizon=task.horizon,
                                  options={"eta": 1.0})  # type: ignore[arg-type]


def test_pmp_state_limits_from_either_form(task: ViaPointTask) -> None:
    """x_low/x_high as arguments or as keys of aico_options are the problem's state bounds."""
    x0, theta = _x0(task), viapoint_handset_theta(task)
    args = (task.dynamics, x0, [task.target])
    high = [0.5, np.inf]  # the plan reaches 0.75 m without the limit
    direct = PlanningMovementPrimitive(*args, horizon=task.horizon, x_high=high)
    keyed = PlanningMovementPrimitive(*args, horizon=task.horizon, aico_options={"x_high": high})
    free = PlanningMovementPrimitive(*args, horizon=task.horizon)
    c = direct.cost(theta)
    np.testing.assert_array_equal(direct.problem(c).x_high, high)
    a, b, f = direct.plan(theta), keyed.plan(theta), free.plan(theta)
    np.testing.assert_array_equal(a.x, b.x)
    assert f.info.penalty == 0.0 and a.info.penalty > 0.0  # the joint-limit messages act
    assert a.x[:, 0].max() < f.x[:, 0].max()
