"""Via-point task of ch. 8.3.1: exact discretization and the extrinsic cost."""

from __future__ import annotations

import numpy as np

from ocskills.tasks import make_task, rollout


def test_dynamics_is_exact_zero_order_hold() -> None:
    task = make_task("viapoint-1d")
    rng = np.random.default_rng(0)
    x, u = rng.normal(size=(20, 2)), rng.normal(size=(20, 1))
    dt = 0.01
    expected = np.stack(
        [x[:, 0] + dt * x[:, 1] + 0.5 * dt**2 * u[:, 0], x[:, 1] + dt * u[:, 0]], axis=1
    )
    np.testing.assert_allclose(task.dynamics.step(x, u), expected, rtol=0, atol=1e-14)


def test_extrinsic_cost_by_hand_for_constant_acceleration() -> None:
    # u = a for all 50 steps, no noise: phi_t = a (t dt)^2 / 2 exactly (ZOH of a constant).
    task = make_task("viapoint-1d")
    a = 8.0
    r = rollout(task, np.full((50, 1), a), rng=0, noise=False)
    phi_v, phi_t, phid_t = a * 0.3**2 / 2, a * 0.5**2 / 2, a * 0.5
    assert task.via_index == 30
    np.testing.assert_allclose(r.trajectory.states[30, 0], phi_v, rtol=1e-12)
    expected = (
        1e4 * (phid_t**2 + 10 * (1.0 - phi_t) ** 2)
        + 1e5 * (-0.2 - phi_v) ** 2
        + 5 * 0.01 * 0.1 * 50 * a**2
    )
    np.testing.assert_allclose(r.cost, expected, rtol=1e-12)


def test_step_and_final_costs_sum_to_the_extrinsic_cost() -> None:
    task = make_task("viapoint-1d", target=1.25, via_point=0.1)
    r = rollout(task, np.zeros((50, 1)), rng=4)
    summed = r.trajectory.total_step_cost + task.final_cost(r.trajectory.states[-1])
    np.testing.assert_allclose(summed, r.cost, rtol=1e-12)


def test_minimum_energy_solution_through_via_point_has_small_cost() -> None:
    # The optimal noise-free cost is far below the cost of doing nothing.
    task = make_task("viapoint-1d")
    # Least-squares open-loop controls hitting the via-point and the target at rest.
    dt, n = 0.01, 50
    rows = []
    for k in (30, 50):
        rows.append([(k - i - 0.5) * dt**2 if i < k else 0.0 for i in range(n)])
    rows.append([dt] * n)
    a = np.array(rows)
    u = np.linalg.lstsq(a, np.array([-0.2, 1.0, 0.0]), rcond=None)[0]
    best = rollout(task, u[:, None], noise=False)
    idle = rollout(task, np.zeros((n, 1)), noise=False)
    np.testing.assert_allclose(best.trajectory.states[30, 0], -0.2, atol=1e-10)
    np.testing.assert_allclose(best.trajectory.states[50], [1.0, 0.0], atol=1e-10)
    assert best.cost < 0.05 * idle.cost
