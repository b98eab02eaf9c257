"""Swing-up tasks (ch. 4.5.1, 4.5.2, 7.5.1.2): model, start, cost."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.tasks import EpisodicTask, make_task, rollout
from ocskills.tasks.rigid import wrap_angle


def test_wrap_angle_range() -> None:
    a = np.array([np.pi, -np.pi, 3 * np.pi, 0.1, -0.1 - 2 * np.pi, 7.0])
    w = wrap_angle(a)
    assert np.all(w > -np.pi) and np.all(w <= np.pi)
    np.testing.assert_allclose(w, [np.pi, np.pi, np.pi, 0.1, -0.1, 7.0 - 2 * np.pi], atol=1e-12)


def test_pendulum_model_is_the_thesis_equation() -> None:
    # 0.5 m l^2 th'' = m g sin(th) + u with m = 1 kg, l = 1 m, th = 0 upright
    task = make_task("pendulum-swingup")
    rng = np.random.default_rng(0)
    x = rng.uniform(-4, 4, size=(10, 2))
    u = rng.uniform(-5, 5, size=(10, 1))
    xdot = task.dynamics.continuous(x, u)
    # rtol 1e-8: the point mass carries POINT_INERTIA = 1e-9 kg m^2 (relative 2e-9 of 0.5)
    np.testing.assert_allclose(xdot[:, 1], (9.81 * np.sin(x[:, 0]) + u[:, 0]) / 0.5, rtol=1e-8)
    assert task.dt == 0.05 and task.horizon == 150
    np.testing.assert_array_equal(task.control_bounds[1], [5.0])


def test_swingup_cost_by_hand() -> None:
    task = make_task("pendulum-swingup", c2=0.025)
    x = np.array([np.pi + 0.5, 2.0])  # wraps to -(pi - 0.5)
    u = np.array([3.0])
    expected = 0.05 * ((np.pi - 0.5) ** 2 + 0.1 * 4.0 + 0.025 * 9.0)
    assert task.step_cost(x, u, 0) == pytest.approx(expected, rel=1e-12)
    raw = make_task("pendulum-swingup", c2=0.025, time_scaled=False)
    assert raw.step_cost(x, u, 0) == pytest.approx(expected / 0.05, rel=1e-12)
    # hanging still for the whole episode costs 150 dt pi^2
    r = rollout(task, np.zeros((150, 1)), noise=False)
    assert r.cost == pytest.approx(150 * 0.05 * np.pi**2, rel=1e-9)


@pytest.mark.parametrize(
    ("name", "n_x", "dt", "horizon", "limits"),
    [
        ("acrobot-swingup", 4, 0.1, 100, [5.0]),
        ("double-pendulum-swingup", 4, 0.05, 200, [10.0, 10.0]),
    ],
)
def test_two_link_settings(name: str, n_x: int, dt: float, horizon: int,
                           limits: list[float]) -> None:
    task = make_task(name)
    assert isinstance(task, EpisodicTask)
    assert (task.n_x, task.dt, task.horizon) == (n_x, dt, horizon)
    np.testing.assert_array_equal(task.control_bounds[1], limits)
    x0 = task.initial_state(np.random.default_rng(0))
    np.testing.assert_array_equal(x0, [np.pi, 0, 0, 0])
    # hanging down is an equilibrium: zero torque keeps it there
    r = rollout(task, np.zeros((5, task.n_u)), noise=False)
    np.testing.assert_allclose(r.trajectory.states[-1], x0, atol=1e-9)


def test_swingup_bad_options() -> None:
    with pytest.raises(ConfigError, match=r"pendulum-swingup: c2 must be >= 0, got -1\.0"):
        make_task("pendulum-swingup", c2=-1.0)
    with pytest.raises(ConfigError, match=r"task 'pendulum-swingup' has no option\(s\) robot; "
                                          r"valid options: dt, "):
        make_task("pendulum-swingup", robot="acrobot")  # fixed by the name
    with pytest.raises(ConfigError, match=r"^unknown integrator 'leapfrog'; valid: rk4, "
                                          r"semi_implicit_euler, euler$"):
        make_task("acrobot-swingup", integrator="leapfrog")
    with pytest.raises(ConfigError, match=r"^acrobot-swingup: dt must be positive and finite, "
                                          r"got 0\.0$"):
        make_task("acrobot-swingup", dt=0.0)
    with pytest.raises(ConfigError, match=r"substeps must be a positive integer, got 0"):
        make_task("acrobot-swingup", substeps=0)


def test_swingup_weights_and_robot_are_validated() -> None:
    from ocskills.tasks.swingup import SwingUpTask

    with pytest.raises(ConfigError, match=r"^swing-up robot must be pendulum, acrobot or "
                                          r"double_pendulum, got 'cartpole'$"):
        SwingUpTask(robot="cartpole")
    for key in ("c1", "c2", "velocity_weight", "noise_std"):
        with pytest.raises(ConfigError, match=rf"^acrobot-swingup: {key} must be >= 0, got -1\.0$"):
            make_task("acrobot-swingup", **{key: -1.0})


def test_random_start_covers_every_angle_independently() -> None:
    task = make_task("double-pendulum-swingup", random_start=True)
    rng = np.random.default_rng(2)
    starts = np.array([task.initial_state(rng) for _ in range(40)])
    q = starts[:, :2]
    assert np.all(q >= -np.pi) and np.all(q < np.pi) and np.all(starts[:, 2:] == 0.0)
    # U[-pi, pi) per joint: both ends of the range are reached and the joints differ
    assert np.all(q.min(axis=0) < -2.5) and np.all(q.max(axis=0) > 2.5)
    assert np.all(q[:, 0] != q[:, 1])
