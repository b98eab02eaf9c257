"""Puddle worlds (ch. 3.5.1, 4.5.3): puddle geometry, border event, termination, maze layout."""

from __future__ import annotations

import re

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError, NonFiniteError
from ocskills.core.shapes import FloatArray
from ocskills.symbolic.ode import OdeDynamics
from ocskills.tasks import make_task, rollout
from ocskills.tasks.puddle_dynamic import DynamicPuddleWorld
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


def test_puddle_geometry_degenerate_and_unit_length() -> None:
    with pytest.raises(ConfigError, match=r"^puddle start and end must have the same dimension$"):
        Puddle((0.0, 0.0), (1.0, 1.0, 1.0))
    assert Puddle((0.0, 0.0), (1.0, 0.0), radius=0.5).radius == 0.5  # radii below 1 are valid
    # a segment of length 1 (|b - a|^2 = 1): the closest point is the projection, not a
    unit = Puddle((0, 0), (1, 0), 0.1)  # integer end points
    np.testing.assert_allclose(unit.distance(np.array([0.7, 0.05])), 0.05, rtol=1e-14)
    np.testing.assert_allclose(unit.depth(np.array([[0.7, 0.05], [1.2, 0.0]])), [0.05, 0.0],
                               atol=1e-15)
    # start == end: a ball; the distance is |p - a| for any batch shape
    ball = Puddle((0.5, 0.5), (0.5, 0.5), 0.2)
    pts = np.random.default_rng(0).uniform(size=(4, 3, 2))
    np.testing.assert_allclose(ball.distance(pts), np.linalg.norm(pts - 0.5, axis=-1),
                               rtol=1e-14)
    single = ball.distance(np.array([0.5, 0.8]))
    assert single.shape == () and float(single) == pytest.approx(0.3, rel=1e-14)


def test_puddle_depth_arguments() -> None:
    assert puddle_depth((), np.zeros((5, 2))).shape == (5,)  # no puddles: zero depth
    np.testing.assert_array_equal(puddle_depth((), np.zeros((5, 2))), np.zeros(5))
    with pytest.raises(ConfigError, match=r"^puddle dimension 2 does not match positions of "
                                          r"dimension 3$"):
        puddle_depth(SUTTON_PUDDLES, np.zeros((4, 3)))
    with pytest.raises(ConfigError, match=r"dimension 3$"):  # the last axis, not the second
        puddle_depth(SUTTON_PUDDLES, np.zeros((2, 4, 3)))
    with pytest.raises(NonFiniteError, match=r"^position must be finite"):
        puddle_depth(SUTTON_PUDDLES, np.array([np.nan, 0.5]))


def test_static_world_options_are_validated() -> None:
    for key in ("dt", "max_speed", "goal_radius"):
        with pytest.raises(ConfigError,
                           match=rf"^puddle-static: {key} must be positive and finite, got 0\.0$"):
            make_task("puddle-static", **{key: 0.0})
    for key in ("noise_std", "time_cost", "puddle_weight"):
        with pytest.raises(ConfigError, match=rf"^puddle-static: {key} must be >= 0, got -1\.0$"):
            make_task("puddle-static", **{key: -1.0})
    with pytest.raises(ConfigError, match=r"^horizon_steps must be a positive integer, got 0$"):
        make_task("puddle-static", horizon_steps=0)
    for key, bad, shown in (("start", (1.5, 0.5), r"\[1\.5 0\.5\]"),
                            ("goal", (0.5, -0.1), r"\[ 0\.5 -0\.1\]"),
                            ("start", (0.5, 0.5, 0.5), r"\[0\.5 0\.5 0\.5\]")):
        with pytest.raises(ConfigError,
                           match=rf"^{key} must be a point of the unit square, got {shown}$"):
            make_task("puddle-static", **{key: bad})
    corner = make_task("puddle-static", start=(0, 1), goal=(1.0, 0.0))  # the corners are valid
    x0 = corner.initial_state(np.random.default_rng(0))
    assert x0.dtype == np.float64
    np.testing.assert_array_equal(x0, [0.0, 1.0])
    with pytest.raises(ConfigError, match=r"^puddles of the static world must be 2-D$"):
        make_task("puddle-static", puddles=(Puddle((0, 0, 0), (1, 1, 1)),))


def test_static_world_step_cost_walls_and_goal_by_hand() -> None:
    task = make_task("puddle-static", time_cost=2.0, dt=0.1)
    assert isinstance(task.dynamics, OdeDynamics)
    assert task.dynamics.integrator_name == "euler"  # p' = p + dt u (exact for x_dot = u)
    assert task.dynamics.step_function.name() == "puddle_static_step"
    np.testing.assert_allclose(task.dynamics.step(np.array([0.2, 0.4]), np.array([1.0, -0.5])),
                               [0.3, 0.35], rtol=1e-14)
    # (0.3, 0.36) is 0.03 from the first maze wall (y = 0.33, radius 0.06): depth 0.03
    x = np.array([0.3, 0.36])
    assert task.step_cost(x, np.zeros(2), 0) == pytest.approx(0.1 * (2.0 + 400 * 0.03), rel=1e-12)
    # the walls clip at 1 as well as at 0
    np.testing.assert_allclose(task.transition(np.array([0.98, 0.5]), np.array([1.0, 0.0]), 0),
                               [1.0, 0.5], rtol=1e-14)
    # the goal disc is closed: a point at exactly goal_radius has arrived
    disc = make_task("puddle-static", goal=(0.5, 0.5), goal_radius=0.25)
    assert disc.terminated(np.array([0.75, 0.5]))
    assert not disc.terminated(np.array([0.75 + 1e-9, 0.5]))


def test_dynamic_world_options_are_validated() -> None:
    with pytest.raises(ConfigError, match=r"^dynamic puddle world dim must be 2 or 3, got 4$"):
        DynamicPuddleWorld(dim=4)
    for key in ("mass", "max_force", "max_speed", "dt", "goal_margin"):
        with pytest.raises(ConfigError, match=rf"^puddle-dynamic-2d: {key} must be positive and "
                                              rf"finite, got 0\.0$"):
            make_task("puddle-dynamic-2d", **{key: 0.0})
    for key in ("c1", "c2", "velocity_weight", "puddle_weight", "border_cost", "noise_std"):
        with pytest.raises(ConfigError,
                           match=rf"^puddle-dynamic-3d: {key} must be >= 0, got -1\.0$"):
            make_task("puddle-dynamic-3d", **{key: -1.0})
    with pytest.raises(ConfigError, match=r"^horizon_steps must be a positive integer, got 0$"):
        make_task("puddle-dynamic-2d", horizon_steps=0)
    for bad in ((1.5, 0.5), (0.5, -0.1), (0.5, 0.5, 0.5)):
        shown = re.escape(str(bad))
        with pytest.raises(ConfigError,
                           match=rf"^start must be a point of \[0, 1\]\^2, got {shown}$"):
            make_task("puddle-dynamic-2d", start=bad)
    corner = make_task("puddle-dynamic-2d", start=(0, 1))  # the border is valid
    x0 = corner.initial_state(np.random.default_rng(0))
    assert x0.dtype == np.float64
    np.testing.assert_array_equal(x0, [0.0, 1.0, 0.0, 0.0])
    with pytest.raises(ConfigError, match=r"^puddles must be 3-D$"):
        make_task("puddle-dynamic-3d", puddles=SUTTON_PUDDLES)


def test_dynamic_world_uses_the_given_puddles() -> None:
    x, u = np.array([0.3, 0.75, 0.0, 0.0]), np.zeros(2)  # on Sutton's first puddle's axis
    quad = 0.7**2 + 0.25**2
    dry = make_task("puddle-dynamic-2d", puddles=())
    assert dry.step_cost(x, u, 0) == pytest.approx(0.1 * quad, rel=1e-12)
    own = make_task("puddle-dynamic-2d", puddles=[Puddle((0.3, 0.7), (0.3, 0.8), 0.2)])
    assert own.layout == (Puddle((0.3, 0.7), (0.3, 0.8), 0.2),)
    assert own.step_cost(x, u, 0) == pytest.approx(0.1 * (quad + 400 * 0.2), rel=1e-12)
    assert isinstance(own.dynamics, OdeDynamics) and own.dynamics.integrator_name == "rk4"
    assert own.dynamics.step_function.name() == "puddle_dynamic_2d_step"
    heavy = make_task("puddle-dynamic-3d", mass=2.0)  # p_ddot = F / m
    assert isinstance(heavy.dynamics, OdeDynamics)
    xdot = heavy.dynamics.continuous(np.array([0.2, 0.3, 0.4, 0.5, -0.6, 0.7]),
                                     np.array([1.0, -2.0, 0.5]))
    np.testing.assert_allclose(xdot, [0.5, -0.6, 0.7, 0.5, -1.0, 0.25], rtol=1e-14)


def test_dynamic_world_transition_inside_and_on_the_border() -> None:
    task = make_task("puddle-dynamic-2d")
    # inside: the exact double-integrator step, velocities kept (clipped to +-1)
    x, u = np.array([0.5, 0.4, -0.95, 0.3]), np.array([-2.0, 1.0])
    nxt = task.transition(x, u, 0)
    np.testing.assert_allclose(nxt, [0.5 - 0.095 - 0.01, 0.4 + 0.03 + 0.005, -1.0, 0.4],
                               atol=1e-14)
    assert task.event_cost(x, u, nxt, 0) == 0.0
    slow = make_task("puddle-dynamic-2d", max_speed=0.35)
    np.testing.assert_allclose(slow.transition(x, u, 0)[2:], [-0.35, 0.35], atol=1e-15)
    # moving along the border (a coordinate exactly 0 or 1) is no border event
    for along in (np.array([0.0, 0.5, 0.0, 0.5]), np.array([1.0, 0.5, 0.0, -0.5])):
        assert not task.leaves_area(along, np.zeros(2))
        np.testing.assert_allclose(task.transition(along, np.zeros(2), 0),
                                   along + [0.0, 0.1 * along[3], 0.0, 0.0], atol=1e-15)
    # leaving through 0 clips the position to 0 and stops
    low = np.array([0.01, 0.5, -0.5, 0.2])
    out = task.transition(low, np.array([-2.0, 0.0]), 0)
    np.testing.assert_allclose(out, [0.0, 0.52, 0.0, 0.0], atol=1e-14)
    assert task.event_cost(low, np.array([-2.0, 0.0]), out, 0) == 5.0


def test_dynamic_world_goal_and_random_start() -> None:
    task = make_task("puddle-dynamic-2d", goal_margin=0.5)
    assert task.in_goal(np.array([0.75, 0.75]))  # sum == dim - margin: the goal is closed
    assert not task.in_goal(np.array([0.75, 0.75 - 1e-9]))
    rand = make_task("puddle-dynamic-2d", random_start=True)
    rng = np.random.default_rng(4)
    starts = np.array([rand.initial_state(rng) for _ in range(200)])
    assert np.all(starts[:, :2] >= 0.0) and np.all(starts[:, :2] <= 1.0)
    assert np.all(starts[:, :2].sum(axis=1) < 1.9) and np.all(starts[:, 2:] == 0.0)
    assert np.all(starts[:, :2].max(axis=0) > 0.9)  # uniform on [0, 1]: the whole square
