"""3-link arm reaching (ch. 3.5.2): geometry, blocked motion, CoM penalty, goal."""

from __future__ import annotations

import re
import warnings

import numpy as np
import pytest
from scipy.optimize import least_squares

from ocskills.core.exceptions import ConfigError
from ocskills.tasks import make_task, rollout
from ocskills.tasks.arm3_reach import Arm3Reach, segment_hits_box, wall_obstacles

BOX = (0.0, 1.0, 0.0, 1.0)


@pytest.mark.parametrize(
    ("p0", "p1", "hit"),
    [
        ((-1, 0.5), (2, 0.5), True),   # crosses
        ((0.2, 0.2), (0.3, 0.3), True),  # inside
        ((-1, 2), (2, 2), False),  # above
        ((-1, -0.5), (0.4, 0.9), True),  # clips a corner region
        ((-1, 0.0), (-0.1, 3.0), False),  # passes left of the box
        ((1.0, 2.0), (1.0, -1.0), True),  # along the edge
    ],
)
def test_segment_box_intersection(p0: tuple[float, float], p1: tuple[float, float],
                                  hit: bool) -> None:
    assert segment_hits_box(np.array(p0, float), np.array(p1, float), BOX) is hit


def test_kinematics_and_com() -> None:
    task = make_task("arm3-reach")
    pts = task.joint_points(np.zeros(3))
    np.testing.assert_allclose(pts, [[0.0, 0.0], [0.0, 0.5], [0.0, 1.0], [0.0, 1.5]], atol=1e-12)
    # positive angles tilt backwards (-x)
    assert task.tip(np.array([0.3, 0.0, 0.0]))[0] < 0
    assert task.com_penalty(np.zeros(3)) == 0.0


def test_com_penalty_grows_quadratically() -> None:
    task = make_task("arm3-reach")
    # rotate the whole arm: c_x = -sin(q1) * 0.5833 m (CoM at 0.5833 m along the straight arm)
    for cx in (0.1, 0.2, 0.25, 0.3):
        q1 = -np.arcsin(cx / (3.5 / 6))
        expected = (max(0.0, cx - 0.15) / 0.1) ** 2
        assert task.com_penalty(np.array([q1, 0, 0])) == pytest.approx(expected, abs=1e-9)
    assert task.step_cost(np.array([-np.arcsin(0.2 / (3.5 / 6)), 0, 0]), np.zeros(3), 0) == \
        pytest.approx(0.05 * (1 + 10 * 0.25), rel=1e-9)


def _goal_configuration(task: Arm3Reach) -> np.ndarray:
    def res(q: np.ndarray) -> np.ndarray:
        p = task.joint_points(q)
        return np.concatenate([p[3] - [0.85, 0.45], p[2] - [0.35, 0.45]])

    return np.asarray(least_squares(res, [0.3, -1.9, 0.0]).x)


def test_goal_reachable_through_the_slot_only() -> None:
    task = make_task("arm3-reach")
    q_goal = _goal_configuration(task)
    assert not task.in_collision(q_goal)
    assert task.terminated(q_goal)
    # the straight joint-space path from the start collides with the wall
    path = [s * q_goal for s in np.linspace(0, 1, 50)]
    assert any(task.in_collision(q) for q in path)


def test_collision_blocks_motion() -> None:
    task = make_task("arm3-reach")
    # tilt the straight arm forwards (negative q1) into the wall's upper part
    r = rollout(task, np.tile([-1.0, 0.0, 0.0], (60, 1)), noise=False)
    q = r.trajectory.states
    assert not any(task.in_collision(x) for x in q)
    stuck = np.flatnonzero(np.all(np.diff(q, axis=0) == 0, axis=1))
    assert stuck.size > 0  # the arm stops at the wall
    assert q[-1, 0] > -np.pi / 2  # and never passes it
    assert np.all(np.abs(q) <= 2.8)


def test_bad_start_is_rejected() -> None:
    with pytest.raises(ConfigError,
                       match=r"start \(-1\.2, 0\.0, 0\.0\) must be a collision-free configuration"):
        make_task("arm3-reach", start=(-1.2, 0.0, 0.0))  # inside the wall


class JointWaypoints:
    """Straight joint-space motion through waypoints at the maximal joint speed."""

    def __init__(self, points: list[np.ndarray], dt: float, speed: float) -> None:
        self.points, self.dt, self.speed, self.i = points, dt, speed, 0

    def act(self, q: np.ndarray, t: int) -> np.ndarray:
        while self.i < len(self.points) - 1 and np.max(np.abs(self.points[self.i] - q)) < 1e-9:
            self.i += 1
        d = self.points[self.i] - q
        return d / max(self.dt, float(np.max(np.abs(d))) / self.speed)


def test_scripted_policy_reaches_the_goal_through_the_slot() -> None:
    task = make_task("arm3-reach")

    def ik(elbow: np.ndarray, q0: np.ndarray) -> np.ndarray:
        def res(q: np.ndarray) -> np.ndarray:
            p = task.joint_points(q)
            return np.concatenate([p[3] - elbow - [0.5, 0.0], p[2] - elbow])

        return np.asarray(least_squares(res, q0).x)

    # slide the horizontal last link into the slot: elbow 2 moves along z = 0.45
    points, q = [], np.array([0.3, -1.9, 0.0])
    for xe in np.linspace(-0.15, 0.35, 6):
        q = ik(np.array([xe, 0.45]), q)
        points.append(q)
    r = rollout(task, JointWaypoints(points, task.dt, 1.0), noise=False)
    assert r.trajectory.terminated  # the tip reached the goal region
    assert not any(task.in_collision(x) for x in r.trajectory.states)
    assert r.trajectory.n_steps < task.horizon
    # cost = time + CoM penalty; the penalty was active on the way (CoM left the neutral zone)
    assert r.cost > task.dt * r.trajectory.n_steps


def test_batch_geometry_matches_the_symbolic_model() -> None:
    # seed 0, 200 random configurations; positions and penalties to 1e-12, collisions exact
    task = make_task("arm3-reach", obstacles=wall_obstacles(0.75))
    q = np.random.default_rng(0).uniform(-2.8, 2.8, (200, 3))
    np.testing.assert_allclose(task.joint_points_many(q), [task.joint_points(x) for x in q],
                               atol=1e-12)
    np.testing.assert_array_equal(task.in_collision_many(q), [task.in_collision(x) for x in q])
    np.testing.assert_allclose(task.com_penalty_many(q), [task.com_penalty(x) for x in q],
                               atol=1e-12)


def test_wall_top_must_lie_above_the_slot() -> None:
    assert wall_obstacles(0.75)[1][3] == 0.75
    with pytest.raises(ConfigError, match="must exceed the slot's upper edge"):
        wall_obstacles(0.5)


def _hits_by_sampling(p0: np.ndarray, p1: np.ndarray, box: tuple[float, ...]) -> bool:
    """Brute force: 2001 points along the segment, inside the closed box."""
    s = np.linspace(0.0, 1.0, 2001)[:, None]
    pts = p0 + s * (p1 - p0)
    inside = ((pts[:, 0] >= box[0]) & (pts[:, 0] <= box[1]) & (pts[:, 1] >= box[2])
              & (pts[:, 1] <= box[3]))
    return bool(inside.any())


def test_batched_segment_test_matches_the_scalar_one_and_brute_force() -> None:
    from ocskills.tasks.arm3_reach import segments_hit_box

    rng = np.random.default_rng(11)
    p0, p1 = rng.uniform(-0.5, 1.5, (300, 2)), rng.uniform(-0.5, 1.5, (300, 2))
    # flat segments (horizontal, vertical, points) outside, inside and on the edges
    p1[:40, 1] = p0[:40, 1]
    p1[40:80, 0] = p0[40:80, 0]
    p1[80:90] = p0[80:90]
    p0[90:100, 0] = p1[90:100, 0] = 1.0  # vertical on the right edge x = 1
    p0[100:105, 1] = p1[100:105, 1] = 0.0  # horizontal on the lower edge z = 0
    p0[105:110], p1[105:110] = [1.0, 1.0], [2.0, 2.0]  # touch the corner (1, 1) only
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # flat segments divide by 0: no warning escapes
        batch = segments_hit_box(p0, p1, BOX)
    scalar = np.array([segment_hits_box(a, b, BOX) for a, b in zip(p0, p1, strict=True)])
    np.testing.assert_array_equal(batch, scalar)
    assert batch[90:110].all() and 0 < batch[:90].sum() < 90
    # brute force away from the tangent cases (sampling cannot see a corner touch exactly)
    brute = np.array([_hits_by_sampling(a, b, BOX) for a, b in zip(p0, p1, strict=True)])
    np.testing.assert_array_equal(batch[:105], brute[:105])


def test_transition_moves_to_the_clipped_target_in_free_space() -> None:
    task = make_task("arm3-reach", collision_checks=3)
    lo, hi = task.state_bounds
    x = np.array([0.1, -0.2, 0.3])
    u = np.array([1.0, -1.0, 0.5])
    np.testing.assert_allclose(task.transition(x, u, 0), x + 0.05 * u, rtol=0, atol=1e-15)
    # beyond the joint limits the target is clipped on both sides
    for limit, sign in ((hi[2], 1.0), (lo[2], -1.0)):  # the wrist is free at both limits
        near = np.array([0.0, 0.0, limit - sign * 0.01])
        out = task.transition(near, np.array([0.0, 0.0, sign]), 0)
        np.testing.assert_allclose(out, [0.0, 0.0, limit], atol=1e-15)
    with pytest.raises(ConfigError, match=r"^wall top 0\.6 must exceed the slot's upper edge "
                                          r"0\.6 m$"):
        wall_obstacles(0.6)
    from ocskills.tasks.arm3_reach import OBSTACLES

    assert wall_obstacles(0.9) == (OBSTACLES[0], (0.5, 0.6, 0.6, 0.9), OBSTACLES[2])


def test_arm3_options_are_validated() -> None:
    for key in ("dt", "max_joint_speed", "goal_radius"):
        with pytest.raises(ConfigError,
                           match=rf"^arm3-reach: {key} must be positive and finite, got 0\.0$"):
            make_task("arm3-reach", **{key: 0.0})
    for key in ("time_cost", "com_weight", "noise_std"):
        with pytest.raises(ConfigError, match=rf"^arm3-reach: {key} must be >= 0, got -1\.0$"):
            make_task("arm3-reach", **{key: -1.0})
    for widths in ((0.0, 0.25), (0.25, 0.25)):
        with pytest.raises(ConfigError,
                           match=r"^need 0 < neutral_half_width < support_half_width$"):
            make_task("arm3-reach", neutral_half_width=widths[0], support_half_width=widths[1])
    with pytest.raises(ConfigError, match=r"^horizon_steps must be a positive integer, got 0$"):
        make_task("arm3-reach", horizon_steps=0)
    for box in ((1.0, 0.5, 0.0, 1.0), (0.0, 1.0, 1.0, 0.5), (0.0, 1.0, 0.5)):
        with pytest.raises(ConfigError, match=rf"^obstacle {re.escape(str(box))} must be "
                                              r"\(x_min, x_max, z_min, z_max\)$"):
            make_task("arm3-reach", obstacles=(box,))
    flat = make_task("arm3-reach", obstacles=((0.5, 0.5, 2.0, 2.0),))  # a point box is valid
    assert flat.obstacles == ((0.5, 0.5, 2.0, 2.0),)
    x0 = make_task("arm3-reach", start=(0, 0, 1)).initial_state(np.random.default_rng(0))
    assert x0.dtype == np.float64  # integer joint angles: a float state
    np.testing.assert_array_equal(x0, [0.0, 0.0, 1.0])


def test_push_velocity_jump_names_bad_arguments() -> None:
    from ocskills.core.exceptions import ShapeError
    from ocskills.tasks.push import push_velocity_jump

    model = make_task("balance2-push").model
    with pytest.raises(ShapeError, match=r"^q must have shape \(2,\), got shape \(3,\)$"):
        push_velocity_jump(model, np.zeros(3), "torso_tip", [1.0, 0.0, 0.0])
    with pytest.raises(ShapeError, match=r"^impulse must have shape \(3,\), got shape \(2,\)$"):
        push_velocity_jump(model, np.zeros(2), "torso_tip", [1.0, 0.0])


def test_transition_checks_every_point_of_the_step() -> None:
    """An obstacle thinner than the check spacing is seen at each check point ``k / n``.

    Upright arm, ``u = (-1, 0, 0)``: the step tilts it by 0.05 rad towards +x; with 4 checks
    the tip of link 3 is at x = 0.019, 0.037, 0.056, 0.075 m. A sliver at x in
    [0.017, 0.019] m, z in [1.3, 1.6] m meets link 3 only at the first check point (k = 1):
    the arm does not move. A sliver met only at the third point stops it at the second.
    Exact comparisons (the check points are ``x + (target - x) k / n``).
    """
    x, u = np.zeros(3), np.array([-1.0, 0.0, 0.0])
    target = x + 0.05 * u
    free = Arm3Reach(obstacles=((5.0, 6.0, 5.0, 6.0),), collision_checks=4)
    np.testing.assert_array_equal(free.transition(x, u, 0), target)
    first = Arm3Reach(obstacles=((0.017, 0.019, 1.3, 1.6),), collision_checks=4)
    assert first.in_collision(target * 0.25) and not first.in_collision(target * 0.5)
    np.testing.assert_array_equal(first.transition(x, u, 0), x)
    # a sliver met only at the third check point (tip x = 0.056): the arm stops at the second
    third = Arm3Reach(obstacles=((0.05, 0.052, 1.3, 1.6),), collision_checks=4)
    hits = [third.in_collision(target * (k / 4)) for k in range(1, 5)]
    assert hits == [False, False, True, False]
    np.testing.assert_array_equal(third.transition(x, u, 0), target * 0.5)
