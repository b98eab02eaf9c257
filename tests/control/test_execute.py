"""Executing policies on the symbolic model and in MuJoCo: costs, violations, bad input."""

from __future__ import annotations

import numpy as np
import pytest
import scipy.linalg as sla

from ocskills.control.costs.quadratic_cost import QuadraticCost
from ocskills.control.info import SolveInfo
from ocskills.control.plan import Plan, TimeVaryingLinearPolicy
from ocskills.control.tracking.controllers import DesiredTrajectory, PDPolicy
from ocskills.control.validation.execute import ExecutionReport, bound_violation, execute
from ocskills.control.validation.execute_batch import execute_batch
from ocskills.core.exceptions import BoundsError, ConfigError, DivergenceError, ShapeError
from ocskills.robots.catalog import robot_spec
from ocskills.sim.twin import MujocoTwin
from ocskills.symbolic.model import SymbolicModel
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks.rigid import TwinSimulator

DT, T = 0.01, 150
Q, R = np.diag([10.0, 1.0]), np.array([[0.1]])
Pendulum = tuple[SymbolicModel, OdeDynamics, MujocoTwin]


@pytest.fixture(scope="module")
def pendulum() -> Pendulum:
    spec = robot_spec("pendulum")
    model = SymbolicModel.from_spec(spec)
    # MuJoCo's Euler is semi-implicit: the same map as the symbolic "semi_implicit_euler"
    return model, model.discrete(DT, "semi_implicit_euler"), MujocoTwin.from_spec(spec, DT)


def _lqr_policy(dyn: OdeDynamics) -> TimeVaryingLinearPolicy:
    A, B = dyn.jacobians(np.zeros(2), np.zeros(1))
    P = sla.solve_discrete_are(A, B, Q, R)
    K = -np.linalg.solve(R + B.T @ P @ B, B.T @ P @ A)
    return TimeVaryingLinearPolicy(np.repeat(K[None], T, 0), np.zeros((T, 1)),
                                   np.array([-5.0]), np.array([5.0]))


class _Constant:
    """Open-loop constant torque (a deliberately over-limit command)."""

    def __init__(self, u: float) -> None:
        self.u = u

    def act(self, x: np.ndarray, t: int) -> np.ndarray:
        return np.array([self.u])


@pytest.mark.parametrize("noise_std", [0.0, 0.5])
def test_lqr_cost_on_model_equals_mujoco(pendulum: Pendulum, noise_std: float) -> None:
    # near the top, with and without control noise (same draws on both): model and MuJoCo
    # costs agree to 1e-8 relative and the states to 1e-9; the clipped controls never violate
    # the limit (|u| <= 5), although the noisy commanded ones may
    _, dyn, twin = pendulum
    cost = QuadraticCost(Q, R, T)
    rep = execute(_lqr_policy(dyn), dyn, cost, [0.3, -0.5], twin=twin, u_low=-5.0, u_high=5.0,
                  noise_std=noise_std, seed=11)
    assert isinstance(rep, ExecutionReport)
    assert rep.mujoco is not None and rep.mujoco_cost is not None
    assert rep.mujoco_cost == pytest.approx(rep.model_cost, rel=1e-8)
    assert rep.cost_gap is not None and rep.cost_gap < 1e-8
    assert rep.max_state_difference is not None and rep.max_state_difference < 1e-9
    assert rep.applied_violation == 0.0
    np.testing.assert_array_equal(rep.model.info["noise"], rep.mujoco.info["noise"])
    assert rep.model_cost == pytest.approx(cost.total(rep.model.states, rep.model.controls),
                                           rel=1e-14)
    assert abs(rep.model.states[-1, 0]) < 0.05  # LQR stabilizes the top
    if noise_std > 0:
        assert np.std(rep.model.info["noise"]) == pytest.approx(noise_std, rel=0.2)
        # the commanded control u = pi(x) + eps is what the rollout clipped
        np.testing.assert_array_equal(rep.model.controls,
                                      np.clip(rep.model.info["commanded"], -5.0, 5.0))


def test_pd_tracking_policy_model_equals_mujoco(pendulum: Pendulum) -> None:
    # a PD tracking controller pulling the pendulum from 0.4 rad to the top (1e-8 relative)
    _, dyn, twin = pendulum
    y = np.zeros((T + 1, 1))
    pol = PDPolicy(DesiredTrajectory(y, y), k_pos=40.0, k_vel=5.0, u_low=-5.0, u_high=5.0)
    cost = QuadraticCost(Q, R, T)
    rep = execute(pol, dyn, cost, [0.4, 0.0], twin=twin, u_low=-5.0, u_high=5.0)
    assert rep.mujoco_cost == pytest.approx(rep.model_cost, rel=1e-8)
    assert rep.commanded_violation == 0.0 and rep.applied_violation == 0.0


def test_plan_is_executed_with_its_prediction(pendulum: Pendulum) -> None:
    # a Plan supplies the policy, x0, the bounds and the predicted cost; executing the plan whose
    # nominal trajectory is its own closed-loop run reproduces the prediction (1e-12 relative)
    _, dyn, twin = pendulum
    pol = _lqr_policy(dyn)
    cost = QuadraticCost(Q, R, T)
    x = [np.array([0.2, 0.1])]
    u: list[np.ndarray] = []
    for t in range(T):
        u.append(pol.act(x[-1], t))
        x.append(dyn.step(x[-1], u[-1]))
    X, U = np.array(x), np.array(u)
    plan: Plan[SolveInfo] = Plan(X, U, pol.K, pol.k, cost.total(X, U), (cost.total(X, U),),
                                 True, 1, pol.u_low, pol.u_high)
    rep = execute(plan, dyn, cost, twin=twin)
    assert rep.predicted_cost == plan.cost
    assert rep.prediction_gap is not None and rep.prediction_gap < 1e-12
    np.testing.assert_array_equal(rep.u_low, [-5.0])
    assert rep.mujoco_cost == pytest.approx(plan.cost, rel=1e-8)
    batch = execute_batch(plan, dyn, cost, seeds=[0], twin=twin)
    assert batch.predicted_cost == plan.cost
    assert batch.model_costs[0] == pytest.approx(plan.cost, rel=1e-12)
    with pytest.raises(ConfigError, match=r"the plan has 150 steps but the"):
        execute(plan, dyn, QuadraticCost(Q, R, T - 1))  # horizons differ
    with pytest.raises(ConfigError, match=r"the plan has 150 steps but the"):
        execute_batch(plan, dyn, QuadraticCost(Q, R, T - 1), seeds=[0])


def test_violation_metrics(pendulum: Pendulum) -> None:
    # a constant 8 Nm command against |u| <= 5: commanded violation 3 Nm, applied 0 when
    # clipped; unclipped, the model applies 8 Nm (violation 3) while MuJoCo clamps to 5
    _, dyn, twin = pendulum
    cost = QuadraticCost(Q, R, 20)
    clipped = execute(_Constant(8.0), dyn, cost, [0.0, 0.0], twin=twin, u_low=-5.0, u_high=5.0)
    assert clipped.commanded_violation == pytest.approx(3.0, abs=1e-14)
    assert clipped.applied_violation == 0.0
    assert clipped.mujoco_cost == pytest.approx(clipped.model_cost, rel=1e-8)
    raw = execute(_Constant(8.0), dyn, cost, [0.0, 0.0], twin=twin, u_low=-5.0, u_high=5.0,
                  clip=False)
    assert raw.applied_violation == pytest.approx(3.0, abs=1e-14)
    np.testing.assert_array_equal(raw.model.controls, 8.0)
    assert raw.mujoco is not None
    np.testing.assert_array_equal(raw.mujoco.controls, 5.0)  # MuJoCo's ctrlrange clamp
    assert raw.max_state_difference is not None and raw.max_state_difference > 1e-3
    assert bound_violation(np.array([[-7.0], [1.0]]), np.array([-5.0]), np.array([5.0])) == 2.0


def test_substeps_and_model_only(pendulum: Pendulum) -> None:
    # a twin with dt / 2 stepped twice per control equals the model with 2 substeps (1e-8 rel.);
    # without a twin only the model run is reported
    model, _, _ = pendulum
    dyn2 = model.discrete(DT, "semi_implicit_euler", 2)
    fine_twin = MujocoTwin.from_spec(robot_spec("pendulum"), DT / 2)
    cost = QuadraticCost(Q, R, 50)
    rep = execute(_lqr_policy(dyn2), dyn2, cost, [0.3, 0.0], twin=fine_twin, u_low=-5, u_high=5)
    assert rep.mujoco_cost == pytest.approx(rep.model_cost, rel=1e-8)
    # a task's simulator (reset/step with substeps) is accepted as well
    task_sim = TwinSimulator(robot_spec("pendulum"), DT, "semi_implicit_euler", 2)
    via_task = execute(_lqr_policy(dyn2), dyn2, cost, [0.3, 0.0], twin=task_sim, u_low=-5,
                       u_high=5)
    assert via_task.mujoco_cost == pytest.approx(rep.mujoco_cost, rel=1e-12)
    alone = execute(_lqr_policy(dyn2), dyn2, cost, [0.3, 0.0])
    assert alone.mujoco is None and alone.mujoco_cost is None and alone.cost_gap is None
    assert alone.model_cost == pytest.approx(rep.model_cost, rel=1e-14)


def test_noise_is_seeded(pendulum: Pendulum) -> None:
    _, dyn, _ = pendulum
    cost = QuadraticCost(Q, R, 30)
    pol = _lqr_policy(dyn)
    a = execute(pol, dyn, cost, [0.1, 0.0], noise_std=0.3, seed=1)
    b = execute(pol, dyn, cost, [0.1, 0.0], noise_std=0.3, seed=1)
    c = execute(pol, dyn, cost, [0.1, 0.0], noise_std=0.3, seed=2)
    assert a.model_cost == b.model_cost and a.model_cost != c.model_cost


def test_bad_inputs(pendulum: Pendulum) -> None:
    _, dyn, twin = pendulum
    cost = QuadraticCost(Q, R, 10)
    pol = _lqr_policy(dyn)
    with pytest.raises(ShapeError, match=r"x0 must have shape \(2,\), got shape \(3,\)"):
        execute(pol, dyn, cost, [0.1, 0.0, 0.0])
    with pytest.raises(ConfigError, match=r"x0 is required unless a Plan is executed"):
        execute(pol, dyn, cost)  # no x0
    with pytest.raises(ConfigError, match=r"policy must have act\(x, t\), got object"):
        execute(object(), dyn, cost, [0.1, 0.0])  # type: ignore[arg-type]
    with pytest.raises(ConfigError, match=r"noise_std must be >= 0, got \[-1\.\]"):
        execute(pol, dyn, cost, [0.1, 0.0], noise_std=-1.0)
    with pytest.raises(BoundsError,
                       match=r"control: lower bound 1 > upper bound -1 at index 0; each lower"):
        execute(pol, dyn, cost, [0.1, 0.0], u_low=1.0, u_high=-1.0)
    with pytest.raises(ConfigError, match=r"the model's dt = 0\.01 s must be a whole multiple of "
                                          r"the twin's time step 0\.003 s"):
        execute(pol, dyn, cost, [0.1, 0.0], twin=MujocoTwin.from_spec(robot_spec("pendulum"),
                                                                      0.003))
    with pytest.raises(ConfigError,
                       match=r"twin must be a MujocoTwin or a simulator with reset\(x\) and"):
        execute(pol, dyn, cost, [0.1, 0.0], twin="mujoco")  # type: ignore[arg-type]

    class _Wrong:
        def act(self, x: np.ndarray, t: int) -> np.ndarray:
            return np.zeros(2)

    with pytest.raises(ShapeError,
                       match=r"policy output at step 0 must have shape \(1,\), got shape \(2,\)"):
        execute(_Wrong(), dyn, cost, [0.1, 0.0], twin=twin)


def test_batched_execution_equals_single_executions(pendulum: Pendulum) -> None:
    # execute_batch over 6 seeds reproduces execute(seed=s) row by row: costs to 1e-12 relative
    # on the model and in MuJoCo (same noise draws, same maps); the looped fallback for a
    # non-linear-feedback policy gives the same record type
    _, dyn, twin = pendulum
    cost = QuadraticCost(Q, R, 60)
    pol = _lqr_policy(dyn)
    seeds = [0, 1, 2, 3, 4, 5]
    batch = execute_batch(pol, dyn, cost, [0.3, 0.0], seeds=seeds, twin=twin, u_low=-5.0,
                          u_high=5.0, noise_std=1.0)
    singles = [execute(pol, dyn, cost, [0.3, 0.0], twin=twin, u_low=-5.0, u_high=5.0,
                       noise_std=1.0, seed=s) for s in seeds]
    np.testing.assert_allclose(batch.model_costs, [r.model_cost for r in singles], rtol=1e-12)
    assert batch.mujoco_costs is not None
    single_mujoco = [r.mujoco_cost for r in singles if r.mujoco_cost is not None]
    assert len(single_mujoco) == len(seeds)  # every single run had the twin
    np.testing.assert_allclose(batch.mujoco_costs, single_mujoco, rtol=1e-12)
    np.testing.assert_array_equal(batch.noise[2], singles[2].model.info["noise"])
    assert batch.max_cost_gap is not None and batch.max_cost_gap < 1e-8
    assert batch.applied_violation == 0.0
    assert batch.commanded_violation == pytest.approx(
        max(r.commanded_violation for r in singles), rel=1e-12)
    y = np.zeros((61, 1))
    pd = PDPolicy(DesiredTrajectory(y, y), 40.0, 5.0)
    looped = execute_batch(pd, dyn, cost, [0.3, 0.0], seeds=[0, 1], twin=twin, u_low=-5.0,
                           u_high=5.0, noise_std=0.2)
    assert looped.model_states.shape == (2, 61, 2) and looped.mujoco_costs is not None
    np.testing.assert_allclose(looped.mujoco_costs, looped.model_costs, rtol=1e-8)
    with pytest.raises(ConfigError,
                       match=r"seeds must be a non-empty sequence of non-negative ints, got \[\]"):
        execute_batch(pol, dyn, cost, [0.3, 0.0], seeds=[])
    with pytest.raises(ConfigError,
                       match=r"seeds must be a non-empty sequence of non-negative ints, got"):
        execute_batch(pol, dyn, cost, [0.3, 0.0], seeds=[-1])


class _Exploding:
    """A linear model that returns NaN after a few steps (a diverging model)."""

    n_x, n_u, dt = 2, 1, DT

    def step(self, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.full_like(x, np.nan) if np.any(np.abs(x) > 1.0) else 2.0 * x + 0.1

    def jacobians(self, x: np.ndarray, u: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        return 2.0 * np.eye(2), np.zeros((2, 1))


def test_diverging_model_raises_divergence_error(pendulum: Pendulum) -> None:
    _, dyn, _ = pendulum
    with pytest.raises(DivergenceError,
                       match=r"execution on the model produced a non-finite state at step 3"):
        execute(_lqr_policy(dyn), _Exploding(), QuadraticCost(Q, R, 20), [0.1, 0.0])
    with pytest.raises(DivergenceError,
                       match=r"batched execution produced a non-finite state at step 3"):
        execute_batch(_lqr_policy(dyn), _Exploding(), QuadraticCost(Q, R, 20), [0.1, 0.0],
                      seeds=[0, 1])
