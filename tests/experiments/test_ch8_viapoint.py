"""``ch8-viapoint`` (ch. 8.3.1): the smoke budget end to end, and its building blocks."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest

from ocskills.control.costs.lq_model import lq_model
from ocskills.control.lq.riccati import solve_tvlqr
from ocskills.core.exceptions import ConfigError
from ocskills.experiments import get_experiment, run_experiment
from ocskills.experiments.ch08_pmp.viapoint import best_dmp as best
from ocskills.experiments.ch08_pmp.viapoint import core
from ocskills.experiments.ch08_pmp.viapoint.figures import reading_label
from ocskills.movement import VIAPOINT_DMP_CONFIG, DmpParameters, DmpPolicy, dmp_rollout
from ocskills.tasks import rollout

REQUIRED = (
    "optimal_pmp_cost_mean", "optimal_pmp_cost_std", "best_dmp_cost_mean",
    "learned_pmp_cost_mean", "learned_dmp_cmaes_cost_mean", "learned_dmp_pi2_cost_mean",
    "episodes_to_threshold_pmp", "episodes_to_threshold_dmp",
    "viapoint_error_generalisation_pmp", "viapoint_error_generalisation_dmp",
)


def _riccati_expected_cost(setup: core.ViaPointSetup) -> float:
    """Optimal expected cost of the task under sigma = 20, from the cost formula of ch. 8.3.1."""
    task, T = setup.task, setup.task.horizon
    Q = np.zeros((T + 1, 2, 2))
    g = np.zeros((T + 1, 2))
    Q[task.via_index], g[task.via_index, 0] = np.diag([1e5, 0.0]), task.via_point
    Q[T], g[T, 0] = np.diag([1e5, 1e4]), task.target
    model = lq_model(Q, np.full((T, 1, 1), 5 * task.dt * 0.1), T,
                     q=-2 * np.einsum("tij,tj->ti", Q, g),
                     const=np.einsum("ti,tij,tj->t", g, Q, g))
    plan = solve_tvlqr(setup.A, setup.B, None, model, setup.x0,
                       control_cov=np.full((1, 1), task.noise_std**2))
    assert plan.info.expected_cost is not None  # control_cov given
    return float(plan.info.expected_cost)


def test_smoke_budget_end_to_end(tmp_path: Path) -> None:
    result = run_experiment("ch8-viapoint", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False)
    # the budgets' reading: time-spaced centers, no feed-forward
    assert result.records[0]["dmp_reading"] == {"dmp_spacing": "time", "dmp_feedforward": False}
    assert reading_label(result.records[0]) == ", time-spaced centers"
    data = json.loads((tmp_path / "ch8-viapoint" / "results.json").read_text())
    for key in REQUIRED:
        assert key in result.metrics and key in json.dumps(data)
    for key in REQUIRED:
        if not key.startswith("episodes_to"):  # may be None when a tiny run never gets there
            value = result.metrics[key]
            assert value is not None and np.isfinite(value), key
    assert [p.name for p in result.figures] == [
        "fig8_3_best_policies.png", "fig8_4_learning_curves.png", "fig8_5_generalisation.png"]
    for p in result.figures:
        assert p.stat().st_size > 10_000
    # the optimal PMP is the LQG optimum: AICO's law, evaluated exactly, equals Riccati (1e-6)
    rec = result.records[0]
    assert rec["optimal_pmp"]["expected"] == pytest.approx(
        _riccati_expected_cost(core.make_setup()), rel=1e-6)
    # nothing learned in a smoke run beats the optimum (exact expected costs, 1e-9 rel. slack)
    opt = rec["optimal_pmp"]["expected"]
    for key in ("handset_pmp", "imitated_dmp", "best_dmp", "learned_pmp_cma", "learned_dmp_cma"):
        assert rec[key]["expected"] >= opt * (1 - 1e-9)
    # the best DMP is the lowest exact expected cost among its candidates (imitation included)
    assert rec["best_dmp"]["expected"] == pytest.approx(min(rec["best_dmp_candidates"].values()),
                                                        rel=1e-9)
    assert rec["best_dmp"]["expected"] <= rec["imitated_dmp"]["expected"] * (1 + 1e-9)
    # the global optimum is a candidate, so the best DMP is it (1e-9 rel.), above the floor
    global_cost = result.metrics["best_dmp_cost_global"]
    floor = result.metrics["best_dmp_cost_floor"]
    assert global_cost is not None and floor is not None
    assert rec["best_dmp"]["expected"] == pytest.approx(global_cost, rel=1e-9)
    assert floor <= global_cost
    # the thesis' values are references only, never in our metrics
    assert result.reference["optimal_pmp_cost_mean"] == 1173.0


def test_batched_costs_match_the_task_rollout() -> None:
    setup = core.make_setup()
    rng = np.random.default_rng(3)
    theta = np.concatenate([rng.uniform(-50, 50, 10), [60.0, 15.0]])
    K, k = core.dmp_law(setup, theta)
    params = DmpParameters(theta[:10][None], theta[10:11], theta[11:12])
    policy = DmpPolicy(VIAPOINT_DMP_CONFIG, params, [0.0], [1.0], setup.task.dt)
    plan = setup.pmp.plan_cost(setup.cost)
    for law, pol in (((K, k), policy), ((plan.K, plan.k), plan.policy())):
        runs = [rollout(setup.task, pol, seed) for seed in range(4)]
        noise = np.stack([r.trajectory.info["noise"] for r in runs])
        costs, phi = core.rollout_costs(setup, law[0], law[1], noise)
        # same law, same noise: the batched simulation is the task's episode (1e-9 rel.)
        assert costs == pytest.approx([r.cost for r in runs], rel=1e-9)
        assert phi == pytest.approx(np.stack([r.trajectory.states[:, 0] for r in runs]),
                                    abs=1e-9)
        q, final = core.step_costs(setup, law[0], law[1], noise[0])
        assert q.sum() + final == pytest.approx(runs[0].cost, rel=1e-9)


def test_closed_loop_demonstration_is_tracked_by_the_pd_law() -> None:
    setup = core.make_setup()
    plan = setup.pmp.plan_cost(setup.cost)
    q, qd, u = plan.x[:, 0], plan.x[:, 1], plan.u[:, 0]
    y = core.closed_loop_demonstration(setup, q, qd, u, 80.0, 20.0)
    e, ed = y - q, np.diff(y - q) / setup.task.dt
    # k_pos e_t + k_vel (e_{t+1} - e_t) / dt = u_t exactly (explicit Euler, 1e-9 abs.)
    assert 80.0 * e[:-1] + 20.0 * ed == pytest.approx(u, abs=1e-9)


def _random_theta(rng: np.random.Generator) -> np.ndarray:
    return np.concatenate([rng.uniform(-100, 100, 10), rng.uniform(5, 100, 2)])


@pytest.mark.parametrize("spacing", ["phase", "time"])
def test_feedforward_law_is_its_definition(spacing: str) -> None:
    setup = core.make_setup(dmp=core.DmpReading(spacing, feedforward=True))
    theta = _random_theta(np.random.default_rng(5))
    K, k = core.dmp_law(setup, theta)
    T = setup.task.horizon
    traj = dmp_rollout(theta[:10][None], [0.0], [1.0], setup.dmp.config, setup.task.dt, T)
    y, yd, ydd = traj.y[:T, 0], traj.yd[:T, 0], traj.ydd[:T, 0]
    # u_t = ydd_t + k_pos (y_t - q_t) + k_vel (yd_t - qd_t) (1e-12 abs.)
    assert K[:, 0] == pytest.approx(np.tile(-theta[10:], (T, 1)), abs=1e-12)
    assert k[:, 0] == pytest.approx(ydd + theta[10] * y + theta[11] * yd, rel=1e-12, abs=1e-9)
    # the literal law is the same without ydd_t (1e-9 abs.)
    lit = core.make_setup(dmp=core.DmpReading(spacing))
    assert core.dmp_law(lit, theta)[1][:, 0] == pytest.approx(k[:, 0] - ydd, abs=1e-9)
    # and it is the task's DmpPolicy with feed-forward: same noise, same costs (1e-9 rel.)
    params = DmpParameters(theta[:10][None], theta[10:11], theta[11:12])
    policy = DmpPolicy(setup.dmp.config, params, [0.0], [1.0], setup.task.dt, feedforward=True)
    runs = [rollout(setup.task, policy, seed) for seed in range(3)]
    noise = np.stack([r.trajectory.info["noise"] for r in runs])
    assert core.rollout_costs(setup, K, k, noise)[0] == pytest.approx([r.cost for r in runs],
                                                                     rel=1e-9)


@pytest.mark.parametrize(("spacing", "feedforward"), [("phase", False), ("time", True)])
def test_expected_cost_splits_into_mean_and_noise_parts(spacing: str, feedforward: bool) -> None:
    setup = core.make_setup(dmp=core.DmpReading(spacing, feedforward))
    response = best.weight_response(setup)
    rng = np.random.default_rng(11)
    for _ in range(3):
        theta = _random_theta(rng)
        K, k = core.dmp_law(setup, theta)
        r0, R = best.mean_cost_residual(setup, response, theta[10], theta[11])
        mean = float(np.sum((r0 + R @ theta[:10]) ** 2))
        # E[C] = ||r0 + R w||^2 + C_noise(gains): both parts exact (1e-9 rel.)
        assert mean == pytest.approx(core.expected_cost(setup, K, k, False), rel=1e-9)
        assert mean + best.noise_cost(setup, theta[10], theta[11]) == pytest.approx(
            core.expected_cost(setup, K, k, True), rel=1e-9)


def test_best_weights_satisfy_the_kkt_conditions() -> None:
    setup = core.make_setup(dmp=core.DmpReading("time"))
    response = best.weight_response(setup)
    for gains in ((100.0, 85.0), (40.0, 10.0)):
        w, cost = best.best_weights(setup, response, *gains)
        r0, R = best.mean_cost_residual(setup, response, *gains)
        grad = 2 * R.T @ (r0 + R @ w)
        scale = np.abs(2 * R.T @ r0).max()
        free = np.abs(w) < 100 - 1e-6
        # box-constrained optimum: zero gradient on the free weights, pushing outwards on the
        # active bounds (1e-6 of the gradient's scale)
        assert np.abs(grad[free]).max(initial=0.0) <= 1e-6 * scale
        assert np.all(grad[~free] * np.sign(w[~free]) <= 1e-6 * scale)
        assert cost == pytest.approx(float(np.sum((r0 + R @ w) ** 2)), rel=1e-12)


def test_global_best_dmp_and_the_time_spaced_reading() -> None:
    literal = core.make_setup()
    plan = literal.pmp.plan_cost(literal.cost)
    optimum_free = core.expected_cost(literal, plan.K, plan.k, False)
    results = {}
    for spacing in ("phase", "time"):
        setup = core.make_setup(dmp=core.DmpReading(spacing))
        res = best.best_dmp_global(setup, n_grid=11)
        results[spacing] = res
        # the reported cost is the full law's exact E[C] and its parts add up (1e-9 rel.)
        assert res.cost == pytest.approx(
            core.expected_cost(setup, *core.dmp_law(setup, res.theta), True), rel=1e-9)
        assert res.mean_cost + res.noise_cost == pytest.approx(res.cost, rel=1e-9)
        # no DMP with constant gains beats deterministic optimum + noise floor
        assert optimum_free + res.noise_floor <= res.cost
        # CMA on the exact cost started at the optimum finds nothing lower (1e-7 rel.)
        assert core.refine_exact(setup, res.theta, 60, seed=1)[1] >= res.cost * (1 - 1e-7)
    # time-spaced centers reach a far lower best DMP than the literal phase spacing
    # (1337 vs 3614 exactly; margin: a factor 2)
    assert results["time"].cost < 0.5 * results["phase"].cost


def test_dmp_reading_option_end_to_end(tmp_path: Path) -> None:
    # the budgets read the DMP with time-spaced centers; the literal phase spacing is an option
    assert get_experiment("ch8-viapoint").budgets["default"]["dmp_spacing"] == "time"
    result = run_experiment("ch8-viapoint", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False, overrides={"dmp_spacing": "phase"})
    rec = result.records[0]
    assert rec["dmp_reading"] == {"dmp_spacing": "phase", "dmp_feedforward": False}
    assert reading_label(rec) == ", phase-spaced centers"  # named in the figures' titles
    # the literal reading's global optimum lies far above the time-spaced reading's
    # (about 3614 vs 1337; margin: a factor 2)
    timed = best.best_dmp_global(core.make_setup(dmp=core.DmpReading("time")), n_grid=11).cost
    global_cost = result.metrics["best_dmp_cost_global"]
    assert global_cost is not None and global_cost > 2.0 * timed
    assert rec["best_dmp"]["expected"] <= global_cost * (1 + 1e-9)


def test_dmp_reading_rejects_unknown_values() -> None:
    with pytest.raises(ConfigError, match="dmp_spacing"):
        core.DmpReading("log")
    with pytest.raises(ConfigError, match="dmp_feedforward"):
        core.DmpReading.from_budget({"dmp_feedforward": "yes"})


def test_handset_pmp_is_optimal_with_via_point_only_state_costs() -> None:
    # ch. 8.3.1: "the PMP parameters can be directly obtained by looking at the extrinsic costs
    # [...] the PMP solution is the optimal solution". With eq. (8.3)'s running state cost the
    # hand-set N = 2 PMP is far from optimal; with state costs only at the via-points it is the
    # LQG optimum (exact expected costs; tolerance 1e-6 relative, the hand-set velocity
    # precision at the via-point is 1e-6 instead of 0)
    from ocskills.movement import viapoint_handset_theta

    optimum = _riccati_expected_cost(core.make_setup())
    for running, check in ((True, lambda c: c > 10.0 * optimum),
                           (False, lambda c: c == pytest.approx(optimum, rel=1e-6))):
        setup = core.make_setup(running_state_cost=running)
        K, k = core.pmp_law(setup, viapoint_handset_theta(setup.task))
        assert check(core.expected_cost(setup, K, k, noisy=True)), running
    budget = get_experiment("ch8-viapoint").budgets["default"]
    assert budget["pmp_running_state_cost"] is False
