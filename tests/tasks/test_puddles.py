"""Puddle worlds (ch. 3.5.1, 4.5.3): puddle geometry, border event, termination, maze layout."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.core.shapes import FloatArray
from ocskills.tasks import make_task, rollout
from ocskills.tasks.puddles import SUTTON_PUDDLES, Puddle, puddle_depth


def test_sutton_puddle_depth_by_hand() -> None:
    pts = np.array([[0.3, 0.75], [0.45, 0.35], [0.45, 0.6], [0.9, 0.1], [0.05, 0.75]])
    # on the horizontal axis: 0.1; 0.05 below the vertical one's lower end (0.45, 0.4): 0.05;
    # on the vertical axis (and 0.15 from the horizontal one): 0.1; far away: 0; 0.05 left of
    # the horizontal one's end (0.1, 0.75): 0.05.
    np.testing.assert_allclose(puddle_depth(SUTTON_PUDDLES, pts), [0.1, 0.05, 0.1, 0.0, 0.05],
                               atol=1e-12)


def test_puddle_validation() -> None:
    with pytest.raises(ConfigError, match=r"puddle start and end must have the same dimension"):
        Puddle((0.0, 0.0), (1.0, 1.0, 1.0))
    with pytest.raises(ConfigError, match=r"puddle radius must be positive, got 0\.0"):
        Puddle((0.0, 0.0), (1.0, 1.0), radius=0.0)


def test_dynamic_step_cost_by_hand() -> None:
    task = make_task("puddle-dynamic-2d")
    x = np.array([0.3, 0.75, 0.5, -0.2])
    u = np.array([1.0, -2.0])
    quad = (0.7**2 + 0.25**2) + 0.1 * (0.5**2 + 0.2**2) + 0.01 * 5.0
    expected = 0.1 * (quad + 400 * 0.1)
    np.testing.assert_allclose(task.step_cost(x, u, 0), expected, rtol=1e-12)


def test_border_event_zeroes_velocity_and_costs_five() -> None:
    task = make_task("puddle-dynamic-2d", start=(0.98, 0.2))
    x0 = task.initial_state(np.random.default_rng(0))
    inside = task.transition(x0, np.array([-1.0, 0.0]), 0)
    assert task.event_cost(x0, np.array([-1.0, 0.0]), inside, 0) == 0.0
    u = np.array([2.0, 2.0])
    # exact step: p' = p + dt v + dt^2 F / 2 = (1.05, 0.25) leaves the area in x
    x1 = np.array([0.99, 0.21, 0.5, 0.3])
    nxt = task.transition(x1, u, 1)
    np.testing.assert_allclose(nxt, [1.0, 0.21 + 0.03 + 0.01, 0.0, 0.0], atol=1e-12)
    assert task.event_cost(x1, u, nxt, 1) == 5.0
    r = rollout(task, np.tile(u, (3, 1)), noise=False)
    smooth = sum(task.step_cost(r.trajectory.states[t], u, t) for t in range(3))
    n_events = sum(task.leaves_area(r.trajectory.states[t], u) for t in range(3))
    assert n_events >= 1
    np.testing.assert_allclose(r.trajectory.total_step_cost, smooth + 5.0 * n_events)
    lo, hi = task.state_bounds
    assert np.all(r.trajectory.states >= lo) and np.all(r.trajectory.states <= hi)


def test_velocity_is_limited() -> None:
    task = make_task("puddle-dynamic-3d", start=(0.1, 0.1, 0.1))
    r = rollout(task, np.full((8, 3), 2.0), noise=False)
    assert np.max(np.abs(r.trajectory.states[:, 3:])) <= 1.0
    assert task.n_x == 6 and task.name == "puddle-dynamic-3d"


def test_random_start_is_outside_goal_and_seeded() -> None:
    task = make_task("puddle-dynamic-2d", random_start=True)
    a = task.initial_state(np.random.default_rng(1))
    b = task.initial_state(np.random.default_rng(1))
    np.testing.assert_array_equal(a, b)
    assert not task.in_goal(a[:2]) and np.all(a[2:] == 0)


class WaypointPolicy:
    """Velocity commands towards a list of waypoints (static world)."""

    def __init__(self, points: list[tuple[float, float]]) -> None:
        self.points = [np.array(p) for p in points]
        self.i = 0

    def act(self, x: FloatArray, t: int) -> FloatArray:
        while self.i < len(self.points) - 1 and np.linalg.norm(self.points[self.i] - x) < 0.02:
            self.i += 1
        d = self.points[self.i] - x
        return np.clip(d / 0.05, -1.0, 1.0)


def test_static_maze_has_a_puddle_free_corridor() -> None:
    task = make_task("puddle-static")
    path = [(0.1, 0.15), (0.84, 0.15), (0.84, 0.5), (0.25, 0.5), (0.25, 0.8), (0.9, 0.78),
            (0.9, 0.9)]
    r = rollout(task, WaypointPolicy(path), rng=0)
    assert r.trajectory.terminated
    depth = task.puddle_cost_rate(r.trajectory.states)
    assert np.all(depth == 0.0)  # never entered a puddle, even in the narrow passage
    np.testing.assert_allclose(r.cost, task.dt * r.trajectory.n_steps, rtol=1e-12)
    # the straight line to the goal crosses puddles
    straight = rollout(task, WaypointPolicy([(0.9, 0.9)]), rng=0)
    assert np.max(task.puddle_cost_rate(straight.trajectory.states)) > 0.0


def test_static_world_walls_clip_position() -> None:
    task = make_task("puddle-static", start=(0.02, 0.5))
    r = rollout(task, np.tile([-1.0, 0.0], (3, 1)), noise=False)
    assert np.all(r.trajectory.states[1:, 0] == 0.0)
