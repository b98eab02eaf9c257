"""Via-point task of ch. 8.3.1: exact discretization and the extrinsic cost."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.symbolic.ode import OdeDynamics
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


def test_via_point_at_the_final_time_is_in_the_final_cost() -> None:
    task = make_task("viapoint-1d", via_time=0.5)  # t_v = T is valid
    assert task.via_index == task.horizon == 50
    x = np.array([0.3, 0.7])
    expected = 1e4 * (0.7**2 + 10 * 0.7**2) + 1e5 * (-0.2 - 0.3) ** 2
    assert task.final_cost(x) == pytest.approx(expected, rel=1e-14)
    # the summed step costs and the final cost are the extrinsic cost of ch. 8.3.1 (1e-12)
    r = rollout(task, np.full((50, 1), 3.0), rng=1)
    summed = r.trajectory.total_step_cost + task.final_cost(r.trajectory.states[-1])
    np.testing.assert_allclose(summed, r.cost, rtol=1e-12)
    assert make_task("viapoint-1d").final_cost(x) == pytest.approx(1e4 * 11 * 0.49, rel=1e-14)


def test_viapoint_options_are_validated() -> None:
    for key, value in (("via_point", np.nan), ("target", np.inf)):
        with pytest.raises(ConfigError, match=rf"^via-point option {key} must be finite$"):
            make_task("viapoint-1d", **{key: value})
    with pytest.raises(ConfigError, match=r"^viapoint-1d: noise_std must be >= 0, got -1\.0$"):
        make_task("viapoint-1d", noise_std=-1.0)
    with pytest.raises(ConfigError, match=r"^duration \(0\.505 s\) must be a positive multiple "
                                          r"of dt \(0\.01 s\)$"):
        make_task("viapoint-1d", duration=0.505)
    with pytest.raises(ConfigError, match=r"^via_time must lie in \(0, duration\], got 0\.6 s$"):
        make_task("viapoint-1d", via_time=0.6)
    bad: tuple[float, ...]
    for bad in ((0.0,), (0.0, np.nan), (0.0, 1.0, 2.0)):
        with pytest.raises(ConfigError, match=r"^x0 must be two finite numbers \[phi, phi_dot\], "
                                              rf"got {re.escape(str(bad))}$"):
            make_task("viapoint-1d", x0=bad)
    task = make_task("viapoint-1d", x0=(1, 0))  # integers: a float state
    x0 = task.initial_state(np.random.default_rng(0))
    assert x0.dtype == np.float64
    np.testing.assert_array_equal(x0, [1.0, 0.0])
    assert isinstance(task.dynamics, OdeDynamics)
    assert task.dynamics.step_function.name() == "viapoint_step"


def test_the_cost_needs_a_full_episode() -> None:
    task = make_task("viapoint-1d")
    with pytest.raises(ConfigError, match=r"^the via-point cost needs a full episode of 50 "
                                          r"steps, got 49$"):
        rollout(task, np.zeros((49, 1)))
