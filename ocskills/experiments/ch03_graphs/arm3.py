"""``ch3-arm3``: adaptive state graphs vs prioritized sweeping on the 3-link arm (Figs. 3.6, 3.7).

Thesis Sec. 3.5.2 on the task ``arm3-reach`` (joint-velocity control, obstacles that block the
motion, the CoM support-polygon penalty). The graph learner uses straight lines in joint space;
its goal node ``x^G`` is a configuration whose tip is at the task's goal position (budget key
``goal_node``: the one nearest to the start in straight-line time, or
:func:`goal_configuration`). Prioritized sweeping learns on ``n x n x n``
grids over the joint box with the 26 joint-velocity moves at full speed, each held for about one
cell width. At every checkpoint of training time the greedy policies' returns are measured.

Metrics: ``final_return_asg_mean``, ``final_return_ps<n>_mean`` (greedy return at the last
checkpoint, mean over trials), ``nodes_asg`` (final node count, mean) and ``passage_found_asg``
(mean over trials of 1/0: the graph learner's final greedy trajectory reaches the goal with the
tip passing the wall through the slot, :func:`through_passage`); the references
``optimal_return_grid`` and ``around_return_grid``: minus the cost of the cheapest route on a
0.1-rad joint grid with the full map, with the slot open and blocked (:mod:`.arm3_reference`;
null without a route), and ``widest_route_grid`` and ``around_width_grid``: the joint-space
width [rad] of the widest route with the slot open and blocked (:func:`.widest_route`; 0 without
a route), to compare with ``theta_min``. The budget key ``wall_top`` sets the height of the
wall's upper block.
"""

from __future__ import annotations

import dataclasses
import itertools
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np
from scipy.optimize import least_squares

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import ConfigError
from ocskills.core.types import FloatArray
from ocskills.experiments.ch03_graphs.arm3_goal import nearest_goal_configuration
from ocskills.experiments.ch03_graphs.arm3_reference import blocked_slot, grid_optimum, widest_route
from ocskills.experiments.ch03_graphs.curves import check_checkpoints, learning_curve
from ocskills.experiments.ch03_graphs.figures import arm3_figures
from ocskills.experiments.ch03_graphs.snapshots import greedy_trajectory
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.results import trial_mean
from ocskills.experiments.framework.schema import Choice, Count, ListOf, Number, Schema
from ocskills.learn.graphs import GOAL, AsgConfig, GraphAgent
from ocskills.learn.value.prioritized_sweeping import Grid, GridAgent, grid_actions
from ocskills.tasks import make_task
from ocskills.tasks.arm3_reach import Arm3Reach, Box, wall_obstacles

#: Options of the graph learner in joint space [rad] (the metric is the joint-angle distance).
ARM_ASG = AsgConfig(theta_min=0.25, successor_steps=8, connect_radius=0.5,
                    arrival_tolerance=0.02, refine_theta=0.08, resolution_time=200.0)

#: Budget values by content: training times [s] of interaction, grid sizes n (n^3 cells), the
#: graph learner's resolution: ``theta_min`` [rad], successor steps, neighbor radius [rad] and
#: the number of finer resolutions.
SCHEMA: Schema = {
    "checkpoints": ListOf(Number(positive=True, maximum=1e6), min_len=1, max_len=100),
    "grids": ListOf(Count(2, 60), max_len=10),
    "theta_min": Number(positive=True, maximum=3.0),
    "successor_steps": Count(1, 200),
    "connect_radius": Number(positive=True, maximum=6.0),
    "resolution_levels": Count(0, 10),
    "wall_top": Number(minimum=0.61, maximum=2.0),
    "goal_node": Choice(("nearest", "multistart")),
}

#: Height [m] of the upper wall block's top: at 0.75 the arm can also pass over the block, at a
#: grid cost of 3.14 against 1.7 through the slot (README "Adaptive state graphs"); at 1.2 (the
#: task's default geometry) only the slot leads to the goal.
WALL_TOP = 0.75

#: The resolution of :data:`ARM_ASG`, the wall top and the goal node as budget values.
ARM_RESOLUTION = {"theta_min": ARM_ASG.theta_min, "successor_steps": ARM_ASG.successor_steps,
                  "connect_radius": ARM_ASG.connect_radius,
                  "resolution_levels": ARM_ASG.resolution_levels, "wall_top": WALL_TOP,
                  "goal_node": "nearest"}


def arm_config(config: Mapping[str, Any]) -> AsgConfig:
    """:data:`ARM_ASG` with the budget's resolution (``theta_min``, successors, neighbors)."""
    return dataclasses.replace(
        ARM_ASG, theta_min=float(config["theta_min"]),
        successor_steps=int(config["successor_steps"]),
        connect_radius=float(config["connect_radius"]),
        resolution_levels=int(config["resolution_levels"]))


def goal_configuration(task: Arm3Reach, tol: float = 1e-6) -> FloatArray:
    """A collision-free ``q`` (3,) [rad] with the tip at ``task.goal``, by inverse kinematics.

    Least squares on ``tip(q) - goal`` within the joint box from the 8 starts at 1/3 and 2/3
    of every joint range; of the solutions (tip error below ``tol`` [m], no collision) the
    one with the smallest CoM penalty, then the nearest to the start configuration.

    Raises
    ------
    ConfigError
        If no start converges to a collision-free solution.
    """
    lo, hi = task.state_bounds
    goal = np.asarray(task.goal, dtype=np.float64)
    start = np.asarray(task.start, dtype=np.float64)
    best: tuple[float, float, FloatArray] | None = None
    for fr in itertools.product((1 / 3, 2 / 3), repeat=3):
        q0 = lo + np.asarray(fr) * (hi - lo)
        q = least_squares(lambda q: task.tip(q) - goal, q0, bounds=(lo, hi)).x
        if np.linalg.norm(task.tip(q) - goal) > tol or task.in_collision(q):
            continue
        key = (task.com_penalty(q), float(np.linalg.norm(q - start)), q)
        if best is None or key[:2] < best[:2]:
            best = key
    if best is None:
        raise ConfigError(f"no collision-free configuration reaches the goal {task.goal} of "
                          f"{task.name!r}")
    return best[2]


def goal_node(task: Arm3Reach, config: Mapping[str, Any]) -> FloatArray:
    """``x^G`` (3,) [rad] by the budget's ``goal_node``.

    ``"nearest"``: the collision-free configuration with the tip at the goal that the
    straight-line controller reaches soonest from the start
    (:func:`.arm3_goal.nearest_goal_configuration`); ``"multistart"``:
    :func:`goal_configuration`.
    """
    if config.get("goal_node", "nearest") == "multistart":
        return goal_configuration(task)
    return nearest_goal_configuration(task)


def arm_task(config: Mapping[str, Any]) -> Arm3Reach:
    """The task ``arm3-reach`` with the budget's wall top (``wall_top`` [m])."""
    return make_task("arm3-reach", obstacles=wall_obstacles(float(config["wall_top"])))


def through_passage(tips: FloatArray, reached: bool, obstacles: Sequence[Box]) -> bool:
    """Whether a tip path (n, 2) [m] that ``reached`` the goal passed the wall through the slot.

    The slot is the gap between the wall's lower and upper boxes (the first two
    ``obstacles``); the tip passes through it if it crosses the wall's middle ``x`` at least
    once and at every crossing (midpoint of the two steps) its height lies inside the gap.
    """
    if not reached or tips.shape[0] < 2:
        return False
    (x0, x1, _, z_lo), (_, _, z_hi, _) = obstacles[0], obstacles[1]
    mid = 0.5 * (x0 + x1)
    crosses = np.flatnonzero(np.diff(np.sign(tips[:, 0] - mid)) != 0)
    if crosses.size == 0:
        return False
    z = 0.5 * (tips[crosses, 1] + tips[crosses + 1, 1])
    return bool(np.all((z > z_lo) & (z < z_hi)))


def _ps_run(task: Arm3Reach, n: int, config: Mapping[str, Any], seed: int) -> list[float]:
    lo, hi = task.state_bounds
    width = float(np.min(hi - lo)) / n
    steps = max(1, round(width / (task.max_joint_speed * task.dt)))
    agent = GridAgent(task, Grid(lo, hi, (n, n, n)), grid_actions(*task.control_bounds),
                      action_steps=steps, rng=seed)
    return learning_curve(agent, config["checkpoints"])


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """The graph learner and prioritized sweeping per grid size, for one seed."""
    task = arm_task(config)
    ctrl = StraightLineController(np.full(3, task.max_joint_speed), task.dt)
    agent = GraphAgent(task, ctrl, arm_config(config), goal=goal_node(task, config), rng=seed)
    returns = learning_curve(agent, config["checkpoints"])
    traj = greedy_trajectory(agent)
    rec: dict[str, Any] = {
        "checkpoints": [float(t) for t in config["checkpoints"]],
        "asg": {"returns": returns, "nodes": agent.graph.n_nodes,
                "trajectory": traj.tolist(), "node_states": agent.graph.states.tolist(),
                "reaches_goal": agent.greedy_path()[-1] == GOAL},
        "ps": {}, "metrics": {}, "obstacles": [list(b) for b in task.obstacles],
    }
    m = rec["metrics"]
    m["final_return_asg"] = float(returns[-1])
    m["nodes_asg"] = float(agent.graph.n_nodes)
    tips = np.array([task.tip(q) for q in traj])
    m["passage_found_asg"] = float(through_passage(tips, task.terminated(traj[-1]), task.obstacles))
    for n in config["grids"]:
        curve = _ps_run(task, int(n), config, seed + int(n))
        rec["ps"][str(n)] = curve
        m[f"final_return_ps{n}"] = float(curve[-1])
    return rec


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Means over the trials and the grid references (see the module docstring)."""
    task = arm_task(config)
    best, around = grid_optimum(task).cost, grid_optimum(blocked_slot(task)).cost
    out: dict[str, Any] = {  # NaN (reported as null) where the grid has no route
        "optimal_return_grid": -best if np.isfinite(best) else float("nan"),
        "around_return_grid": -around if np.isfinite(around) else float("nan"),
        "final_return_asg_mean": trial_mean(records, "final_return_asg"),
        "nodes_asg": trial_mean(records, "nodes_asg"),
        "passage_found_asg": trial_mean(records, "passage_found_asg"),
        "widest_route_grid": widest_route(task),
        "around_width_grid": widest_route(blocked_slot(task)),
    }
    for n in config["grids"]:
        out[f"final_return_ps{n}_mean"] = trial_mean(records, f"final_return_ps{n}")
    return out


register(
    Experiment(
        name="ch3-arm3",
        description="adaptive state graphs vs prioritized sweeping on the 3-link arm",
        budgets={
            "smoke": {"trials": 1, "checkpoints": [10, 20], "grids": [4], **ARM_RESOLUTION},
            # one trial to 800 s: about 12 CPU-minutes here (README)
            "default": {"trials": 1, "checkpoints": [100, 200, 400, 800],
                        "grids": [10], **ARM_RESOLUTION},
            "paper": {"trials": 5,
                      "checkpoints": [100, 200, 400, 800, 1500, 2500, 4000],
                      "grids": [10, 15, 20, 25], **ARM_RESOLUTION},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=arm3_figures,
        check_config=check_checkpoints,
        schema=SCHEMA,
        reference={"passage_found_asg": 1.0},
        thesis_location="ch. 3.5.2 (Figs. 3.6, 3.7)",
    )
)
