"""``ch3-arm3``: the goal configuration, the passage test, the smoke run."""

from __future__ import annotations

import dataclasses
from pathlib import Path

import numpy as np
import pytest

from ocskills.core.exceptions import ConfigError
from ocskills.experiments import run_experiment
from ocskills.experiments.ch03_graphs.arm3 import (
    ARM_ASG,
    WALL_TOP,
    aggregate,
    arm_config,
    arm_task,
    goal_configuration,
    through_passage,
)
from ocskills.experiments.ch03_graphs.arm3_goal import goal_family, nearest_goal_configuration
from ocskills.experiments.ch03_graphs.arm3_reference import (
    blocked_slot,
    grid_optimum,
    widest_route,
)
from ocskills.tasks import make_task
from ocskills.tasks.arm3_reach import wall_obstacles


def test_goal_configuration_puts_the_tip_on_the_goal_without_collision() -> None:
    task = make_task("arm3-reach")
    q = goal_configuration(task)
    lo, hi = task.state_bounds
    assert np.all(q >= lo) and np.all(q <= hi)
    assert np.linalg.norm(task.tip(q) - np.asarray(task.goal)) < 1e-6  # the IK tolerance
    assert not task.in_collision(q)
    assert task.terminated(q)


def test_passage_means_crossing_the_wall_inside_the_slot() -> None:
    through = np.array([[0.3, 0.45], [0.55, 0.47], [0.8, 0.45]])
    over = np.array([[0.3, 1.3], [0.55, 1.35], [0.8, 0.45]])
    obs = wall_obstacles(WALL_TOP)
    assert through_passage(through, True, obs)
    assert not through_passage(through, False, obs)
    assert not through_passage(over, True, obs)  # around the top of the wall
    assert not through_passage(through[:1], True, obs)
    assert not through_passage(np.array([[0.3, 0.4], [0.4, 0.5]]), True, obs)  # no crossing


def test_lower_wall_opens_a_costlier_route_around_it() -> None:
    # Sec. 3.5.2: the route around the obstacle is worse than the one through the passage.
    # Grid spacing 0.1 rad, exact costs of that grid (deterministic; tolerance 1e-9).
    task = arm_task({"wall_top": WALL_TOP})
    best, around = grid_optimum(task), grid_optimum(blocked_slot(task))
    assert np.isfinite(around.cost) and around.cost > 1.5 * best.cost
    tips = task.joint_points_many(best.path)[:, -1]
    assert through_passage(tips, True, task.obstacles)
    assert not through_passage(task.joint_points_many(around.path)[:, -1], True, task.obstacles)
    assert not any(task.in_collision(q) for q in around.path)
    assert task.terminated(around.path[-1]) and task.terminated(best.path[-1])
    # the tall wall of the task's default geometry leaves only the slot
    tall = make_task("arm3-reach")
    assert grid_optimum(blocked_slot(tall)).cost == np.inf
    assert grid_optimum(tall).cost == pytest.approx(best.cost, abs=1e-9)


def test_ch3_arm3_smoke(tmp_path: Path) -> None:
    result = run_experiment("ch3-arm3", budget="smoke", executor="serial", out_dir=tmp_path,
                            progress=False)
    m = {k: v for k, v in result.metrics.items() if v is not None}  # every metric has a value
    assert set(m) == {"final_return_asg_mean", "nodes_asg", "passage_found_asg",
                      "final_return_ps4_mean", "optimal_return_grid", "around_return_grid",
                      "widest_route_grid", "around_width_grid"}
    assert m["around_return_grid"] < m["optimal_return_grid"] < -1.0
    assert m["passage_found_asg"] in (0.0, 1.0)
    # 10 s horizon at >= 1 cost per second: every return is at most -1 (the shortest reach
    # takes longer); holding still costs exactly -10
    assert m["final_return_asg_mean"] <= -1.0
    assert m["final_return_ps4_mean"] <= -1.0
    assert m["nodes_asg"] > 2
    assert sorted(p.name for p in result.figures) == ["ch3_arm3_curves.png",
                                                       "ch3_arm3_trajectory.png"]


def test_budget_sets_the_graph_learners_resolution() -> None:
    cfg = arm_config({"theta_min": 0.1, "successor_steps": 4, "connect_radius": 0.3,
                      "resolution_levels": 1})
    assert (cfg.theta_min, cfg.successor_steps, cfg.connect_radius, cfg.resolution_levels) == (
        0.1, 4, 0.3, 1)
    assert cfg.refine_theta == ARM_ASG.refine_theta  # the rest stays


def test_grid_spacing_is_checked() -> None:
    with pytest.raises(ConfigError, match=r"grid spacing must lie in \[0.04, 1\] rad"):
        grid_optimum(make_task("arm3-reach"), spacing=0.01)


def test_no_route_around_the_tall_wall_is_a_missing_metric() -> None:
    rec = {"metrics": {"final_return_asg": -10.0, "nodes_asg": 3.0, "passage_found_asg": 0.0,
                       "final_return_ps4": -10.0}}
    out = aggregate([rec], {"wall_top": 1.2, "grids": [4]})
    assert np.isnan(out["around_return_grid"])  # reported as null
    assert out["around_width_grid"] == 0.0
    assert out["optimal_return_grid"] == pytest.approx(-1.7, abs=1e-9)  # 17 grid moves of 0.1 s


def test_goal_family_puts_the_tip_on_the_goal_and_the_nearest_member_is_found() -> None:
    task = arm_task({"wall_top": WALL_TOP})
    family = goal_family(task)
    assert family.shape[0] > 100  # both elbow branches over 1440 angles of link 3
    tips = task.joint_points_many(family)[:, -1]
    assert np.max(np.linalg.norm(tips - np.asarray(task.goal), axis=1)) < 1e-9
    assert not np.any(task.in_collision_many(family))
    lo, hi = task.state_bounds
    assert np.all((family >= lo) & (family <= hi))
    q = nearest_goal_configuration(task)
    time = np.max(np.abs(family), axis=1)  # start upright at q = 0, 1 rad/s
    assert np.max(np.abs(q)) == pytest.approx(time.min(), abs=1e-12)
    # the multistart inverse kinematics ends 0.5 s of straight-line time farther away
    assert np.max(np.abs(goal_configuration(task))) > np.max(np.abs(q)) + 0.5
    with pytest.raises(ConfigError, match="n_angles must be at least 8"):
        goal_family(task, n_angles=4)


def test_widest_route_is_the_bottleneck_clearance() -> None:
    # 0.05-rad grid, exact Euclidean distance transform: widths are 0.05 sqrt(k) (tol 1e-9)
    task = arm_task({"wall_top": WALL_TOP})
    slot = widest_route(task)
    around = widest_route(blocked_slot(task))
    assert slot == pytest.approx(0.05 * np.sqrt(13), abs=1e-9)  # 0.18 rad through the slot
    assert 0.0 < around < slot  # the route over the block is narrower still
    tall = make_task("arm3-reach")  # the upper block up to 1.2 m: only the slot
    assert widest_route(blocked_slot(tall)) == 0.0  # no route at all
    assert widest_route(tall) == pytest.approx(slot, abs=1e-9)
    (x0, x1, z0, _), (_, _, _, z3) = tall.obstacles[0], tall.obstacles[1]
    wide = dataclasses.replace(tall, obstacles=((x0, x1, z0, 0.2), (x0, x1, 0.75, z3),
                                                tall.obstacles[2]))
    assert widest_route(wide) > slot + 0.1  # a 0.55-m slot instead of 0.25 m: 0.30 rad
    with pytest.raises(ConfigError, match=r"grid spacing must lie in \[0.04, 1\] rad"):
        widest_route(task, spacing=0.01)
