"""ch8-balance4: the smoke budget end to end, and the building blocks it relies on."""

from __future__ import annotations

import re
from collections.abc import Callable
from pathlib import Path

import numpy as np
import pytest

from ocskills.control.policies import HeldPolicy, ZeroPolicy
from ocskills.control.tracking.controllers import InverseDynamicsPolicy
from ocskills.core.exceptions import (
    BoundsError,
    ConfigError,
    DivergenceError,
    NonFiniteError,
    ShapeError,
    SolverError,
    UnknownNameError,
)
from ocskills.experiments import read_results, run_experiment
from ocskills.experiments.ch08_pmp.balance4.learning import dmp_initial_mean, pi2_basis
from ocskills.experiments.ch08_pmp.balance4.policies import (
    DMP_DIM,
    Balance4Pmp,
    balance4_pmp_bounds,
    make_balance_task,
    make_dmp_policy,
    make_pi2_dmp_policy,
)
from ocskills.tasks import rollout
from ocskills.tasks.balance4 import TABLE_8_6_LOWER, TABLE_8_6_UPPER

METRICS = (
    "best_pmp_cost", "best_dmp_cost", "final_pmp_cost_mean", "final_pmp_cost_std",
    "final_dmp_cost_mean", "final_dmp_cost_std", "pi2_success_rate",
    "pmp_generalisation_successes", "dmp_generalisation_successes",
    "pmp_learned_model_final_cost_mean", "mujoco_cost_gap",
)
FIGURES = ("fig8_7_8_best_policies.png", "fig8_9_learning_curves.png",
           "fig8_10_generalisation.png", "fig8_11_model_learning.png",
           "push_sweep_diagnosis.png")


def test_ch8_balance4_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch8-balance4", budget="smoke", seed=0, executor="serial",
                            out_dir=tmp_path, progress=False)
    saved = read_results(result.results_path)
    for key in METRICS:
        assert key in saved["metrics"], key
        assert np.isfinite(saved["metrics"][key]), key
    assert 0.0 <= saved["metrics"]["pi2_success_rate"] <= 1.0
    assert 0 <= saved["metrics"]["pmp_generalisation_successes"] <= 3  # smoke: 3 arm targets
    m = saved["metrics"]
    # symbolic model and MuJoCo twin integrate the same RK4 map: the PMP policy's costs agree to
    # round-off (5e-15 measured); the DMP tracker's to 1e-6 (4.5e-9 measured)
    assert m["mujoco_cost_gap"] < 1e-12
    assert m["dmp_mujoco_cost_gap"] < 1e-6
    # the metrics are those of the recorded evaluation (4 roll-outs) and learning curves
    trial = saved["trials"][0]
    for method in ("pmp", "dmp"):
        ev = trial["eval"][method]
        assert len(ev["costs"]) == 4
        assert trial["metrics"][f"{method}_cost"] == pytest.approx(np.mean(ev["costs"]),
                                                                   rel=1e-12)
        assert trial["metrics"][f"{method}_success_rate"] == 1.0 - np.mean(ev["fallen"])
        curve = trial["curves"][method]
        assert curve["episodes"] == [4, 8]  # 2 iterations of 4 roll-outs (smoke budget)
        assert np.all(np.diff(curve["best"]) <= 0.0)  # best so far never increases
        assert np.all(np.array(curve["best"]) <= np.array(curve["cost"]))  # <= the batch mean
    assert (m["episodes_pmp"], m["episodes_dmp"], m["episodes_pi2"]) == (8.0, 8.0, 6.0)
    assert m["final_pmp_cost_mean"] == trial["metrics"]["pmp_cost"]  # one trial
    # the 10 N s push of the sweep is recovered, and costs less than the 25 N s push
    assert m["sweep_pmp_success_rate_F10"] == 1.0
    assert m["sweep_pmp_cost_F10"] < m["best_pmp_cost"]
    for name in FIGURES:
        assert (tmp_path / "ch8-balance4" / name).is_file(), name
    # our metric is the best of our trials' evaluations; the thesis' value is kept apart
    trial_costs = [trial["metrics"]["pmp_cost"] for trial in saved["trials"]]
    assert saved["metrics"]["best_pmp_cost"] == min(trial_costs)
    assert saved["reference"]["best_pmp_cost"] == 307.0
    # the sweep: the smaller push with Table 8.6, the full push with the shoulder impulse
    assert "sweep_pmp_cost_F10" in saved["metrics"]
    assert "sweep_pmp_cost_shoulder_push_F25" in saved["metrics"]


def test_push_model_is_checked() -> None:
    with pytest.raises(UnknownNameError, match="shoulder"):
        make_balance_task({"push_model": "hip"})
    with pytest.raises(UnknownNameError, match="table"):
        make_balance_task({}, push_model="physical")  # a vector context: not this experiment


def test_pmp_bounds_follow_our_joint_order() -> None:
    b = balance4_pmp_bounds()
    np.testing.assert_array_equal(b.goal_low, TABLE_8_6_LOWER)  # ankle, knee, hip, arm
    np.testing.assert_array_equal(b.goal_high, TABLE_8_6_UPPER)
    assert b.duration == (0.1, 4.6)
    assert balance4_pmp_bounds(duration=1.0, plan_dt=0.02).duration[1] == pytest.approx(0.9)


def test_pmp_rejects_bad_theta_and_holds_its_law() -> None:
    task = make_balance_task({"duration": 0.4})
    pmp = Balance4Pmp(task, plan_dt=0.02, aico_iterations=2)
    assert pmp.dim == 29 and pmp.horizon == 20
    with pytest.raises(BoundsError,
                       match=r"theta\[0\] \(d1\) = nan must be a finite parameter in \[0\.1,"):
        pmp.primitive.check(np.full(pmp.dim, np.nan))
    plan = pmp.plan(0.5 * (pmp.lower + pmp.upper))
    assert plan is not None
    law = plan.policy()
    held = HeldPolicy(law, 2)
    x = np.linspace(-0.1, 0.1, 8)
    for t in (0, 1, 2, 3, 39):  # task step t uses planning step t // 2 (exactly)
        np.testing.assert_array_equal(held.act(x, t), law.act(x, t // 2))


def test_only_numerical_plan_failures_count_as_no_controller(
        monkeypatch: pytest.MonkeyPatch) -> None:
    # a failed plan (AICO singular or diverging, or the NaN law it leaves) is executed as no
    # controller; a bug in theta or the configuration propagates instead of scoring a fall
    task = make_balance_task({"duration": 0.4})
    pmp = Balance4Pmp(task, plan_dt=0.02, aico_iterations=2)
    theta = 0.5 * (pmp.lower + pmp.upper)
    with pytest.raises(ShapeError,
                       match=r"PMP theta \(eq\. \(8\.4\) without the fixed final goal and"):
        pmp.plan(theta[:-1])  # one entry short
    with pytest.raises(BoundsError,
                       match=r"theta\[0\] \(d1\) = 1\.3 must be a finite parameter in \[0\.1,"):
        pmp.policy(np.where(np.arange(pmp.dim) == 0, pmp.upper + 1.0, theta))

    def raising(exc: Exception) -> Callable[[np.ndarray], None]:
        def plan(theta: np.ndarray) -> None:
            raise exc
        return plan

    for failure in (SolverError("AICO: singular"), DivergenceError("diverged"),
                    NonFiniteError("u"), np.linalg.LinAlgError("singular")):
        monkeypatch.setattr(pmp.primitive, "plan", raising(failure))
        policy, planned = pmp.policy(theta)
        assert not planned and isinstance(policy, ZeroPolicy), failure
    for bug in (ConfigError("bad option"), ShapeError("x0", (8,), (7,))):
        monkeypatch.setattr(pmp.primitive, "plan", raising(bug))
        with pytest.raises(type(bug), match=re.escape(str(bug))):
            pmp.policy(theta)


def test_pmp_running_state_cost_option_reaches_the_cost() -> None:
    task = make_balance_task({"duration": 0.4})
    pmp = Balance4Pmp(task, plan_dt=0.02, aico_iterations=2, running_state_cost=False)
    theta = 0.5 * (pmp.lower + pmp.upper)
    cost = pmp.primitive.cost(theta)
    ends = cost.phases.ends
    off = np.setdiff1d(np.arange(pmp.horizon + 1), ends)
    np.testing.assert_array_equal(cost.state_weights[off], 0.0)  # via-points only
    assert np.all(cost.state_weights[ends] > 0)
    # kept when the arm target moves (generalization) and on another model
    retarget = pmp.with_target(make_balance_task({"duration": 0.4}, arm_target=1.0))
    assert not retarget.primitive.running_state_cost
    assert Balance4Pmp(task, plan_dt=0.02).primitive.cost(theta).state_weights[off].min() > 0


def test_scheduled_tracker_equals_inverse_dynamics_with_constant_gains() -> None:
    task = make_balance_task({"duration": 0.3})
    theta = dmp_initial_mean()
    theta[:40] = np.random.default_rng(3).uniform(-50, 50, 40)
    dmp = make_dmp_policy(task, theta)
    assert isinstance(dmp.tracker, InverseDynamicsPolicy)
    pi2 = make_pi2_dmp_policy(task, np.tile(theta, (task.horizon, 1)))
    a = rollout(task, dmp, 5)
    b = rollout(task, pi2, 5)
    # the same law and the same noise: identical roll-outs up to round-off (1e-9 absolute)
    np.testing.assert_allclose(a.trajectory.states, b.trajectory.states, atol=1e-9)
    assert a.cost == pytest.approx(b.cost, rel=1e-9)


def test_pi2_basis_shapes_and_values() -> None:
    task = make_balance_task({"duration": 0.3})
    g = pi2_basis(task)
    assert g.shape == (task.horizon, DMP_DIM)
    np.testing.assert_array_equal(g[:, 40:], 1.0)  # gains: no basis (M = I)
    # each DoF block holds the same normalized features phi(s) (sum_i phi_i = s <= 1)
    np.testing.assert_array_equal(g[:, :10], g[:, 30:40])
    assert np.all(g[:, :10].sum(axis=1) <= 1.0 + 1e-12)


def test_shoulder_push_is_an_impulse_at_the_shoulder() -> None:
    task = make_balance_task({"push_model": "shoulder"})
    assert make_balance_task({}, push_model="shoulder").push_model == "shoulder"
    x0 = task.initial_state(np.random.default_rng(0))
    q = np.zeros(4)
    # impulse-momentum: M(0) qd_0 = J_shoulder^T [F, 0, 0] (1e-9 relative)
    lhs = task.model.mass_matrix(q) @ x0[4:]
    rhs = task.model.frame_jacobian("trunk_tip", q).T @ np.array([25.0, 0.0, 0.0])
    np.testing.assert_allclose(lhs, rhs, rtol=1e-9, atol=1e-9)
    # the docstring's numbers (0.01 rad/s): hip flexes, knee and ankle barely move
    np.testing.assert_allclose(x0[4:], [0.03, -0.15, -1.24, -0.23], atol=0.01)
    # the table push of the same F drives hip and knee the other way (Table 8.6)
    table = make_balance_task({}).initial_state(np.random.default_rng(0))
    assert table[6] > 0 > x0[6]


def test_dmp_spacing_reaches_every_dmp_path() -> None:
    from ocskills.experiments.ch08_pmp.balance4.policies import balance_dmp_config

    assert balance_dmp_config({}).spacing == "phase"  # the literal text without a budget key
    timed = balance_dmp_config({"dmp_spacing": "time"})
    # time spacing: centers at s(t_i) for t_i equally spaced over T = 5 s (1e-12)
    np.testing.assert_allclose(timed.centers, np.exp(-np.linspace(0.0, 5.0, 10)), rtol=1e-12)
    task = make_balance_task({"duration": 0.5})
    theta = dmp_initial_mean()
    theta[:40] = np.linspace(-0.5, 0.5, 40)  # unequal weights: the centers matter
    a = make_dmp_policy(task, theta, dmp_config=timed).act(np.zeros(8), 20)
    b = make_dmp_policy(task, theta).act(np.zeros(8), 20)
    assert not np.allclose(a, b)  # the spacing changes the desired trajectory
    g = pi2_basis(task, timed)
    assert not np.allclose(g, pi2_basis(task))
    with pytest.raises(UnknownNameError, match="time"):
        balance_dmp_config({"dmp_spacing": "log"})


def test_learned_model_feeding_10ms_data_to_the_20ms_planning_model() -> None:
    # add_to_model pairs (x_t, u_t) with (x_{t+1} - x_t) / dt_data and the model steps
    # x + plan_dt f_hat: on data of a linear 10 ms map x' = Ad x + Bd u, LWR is exact, so the
    # 20 ms model must be x + 2 (Ad x + Bd u - x), A = I + 2 (Ad - I), B = 2 Bd (1e-8).
    # (On the balancer this "ideal LWR" plans the known-model theta as well as RK4 at 20 ms.)
    from ocskills.core.records import Trajectory
    from ocskills.experiments.ch08_pmp.balance4.learning import add_to_model
    from ocskills.learn.model_learning import LwrDynamics

    rng = np.random.default_rng(3)
    Ad = np.eye(2) + 0.02 * rng.standard_normal((2, 2))
    Bd = 0.01 * rng.standard_normal((2, 1))
    trajs = []
    for _ in range(10):
        x = [rng.uniform(-1, 1, 2)]
        U = rng.uniform(-1, 1, (25, 1))
        for u in U:
            x.append(Ad @ x[-1] + Bd @ u)
        trajs.append(Trajectory(np.array(x), U, 0.01, np.zeros(25)))
    model = LwrDynamics(2, 1, 0.02, [0.5, 0.5, 1.0])
    add_to_model(model, trajs, 0.01)
    assert model.n_samples == 250
    xq, uq = rng.uniform(-0.8, 0.8, (30, 2)), rng.uniform(-0.8, 0.8, (30, 1))
    np.testing.assert_allclose(model.step(xq, uq), xq + 2.0 * (xq @ Ad.T + uq @ Bd.T - xq),
                               atol=1e-8)
    A_hat, B_hat = model.jacobians(xq, uq)
    np.testing.assert_allclose(A_hat, np.broadcast_to(np.eye(2) + 2.0 * (Ad - np.eye(2)),
                                                      A_hat.shape), atol=1e-8)
    np.testing.assert_allclose(B_hat, np.broadcast_to(2.0 * Bd, B_hat.shape), atol=1e-8)
