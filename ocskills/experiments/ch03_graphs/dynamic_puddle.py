"""``ch3-dynamic-puddle``: graphs vs RBF value functions on the 4-D puddle world (Fig. 3.8).

Thesis Sec. 3.5.3 on the task ``puddle-dynamic-2d`` (state ``(x, y, x_dot, y_dot)``, force
control, velocity limits and border events in the environment only). The graph learner uses the
synchronized bang-bang controller (:class:`~ocskills.control.local.BangBangController`) under the
double-integrator model, its goal node the task's goal state (the goal corner at rest); the
baseline is Q-learning on normalized Gaussian RBFs (``rbf_centers`` = centers per position and
per velocity dimension) with the 8 force directions at full force held for one step. At every
checkpoint of training time the greedy policies' returns are measured.

Metrics: ``final_return_asg_mean``, ``final_return_rbf_mean`` (greedy return at the last
checkpoint, mean over trials; the graph learner's greedy policy uses the edges of the budget
key ``greedy_edges``, by default only the experienced ones) and
``training_time_to_90pct_<m>`` for ``m`` in ``asg``, ``rbf``: the first checkpoint at which
the learner's return has made 90 % of its improvement from the first checkpoint to the last,
``R(t) >= R_0 + 0.9 (R_final - R_0)`` (mean over trials).
"""

from __future__ import annotations

import dataclasses
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.control.local import BangBangController
from ocskills.experiments.ch03_graphs.curves import (
    check_checkpoints,
    first_reaching,
    learning_curve,
)
from ocskills.experiments.ch03_graphs.figures import dynamic_puddle_figures
from ocskills.experiments.ch03_graphs.snapshots import greedy_trajectory
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.results import trial_mean
from ocskills.experiments.framework.schema import Choice, Count, ListOf, Number, Schema
from ocskills.learn.graphs import AsgConfig, GraphAgent
from ocskills.learn.graphs.config import GREEDY_EDGES
from ocskills.learn.value.prioritized_sweeping import grid_actions
from ocskills.learn.value.rbf_value import RbfAgent, RbfFeatures
from ocskills.tasks import make_task

#: Options of the graph learner in the 4-D state space (positions [m], velocities [m/s]).
DYNAMIC_ASG = AsgConfig(theta_min=0.1, successor_steps=3, connect_radius=0.3,
                        arrival_tolerance=0.02, refine_theta=0.04)

#: Learners compared, in the order of the metrics.
LEARNERS = ("asg", "rbf")

#: Budget values by content: training times [s] of interaction, RBF centers per dimension.
SCHEMA: Schema = {
    "checkpoints": ListOf(Number(positive=True, maximum=1e6), min_len=1, max_len=100),
    "rbf_centers": ListOf(Count(1, 40), min_len=2, max_len=2),
    "greedy_edges": Choice(GREEDY_EDGES),
}


def time_to_fraction(
    checkpoints: Sequence[float], returns: Sequence[float], fraction: float = 0.9
) -> float | None:
    """First checkpoint with ``R(t) >= R_0 + fraction (R_final - R_0)`` (module docstring)."""
    r0, r1 = float(returns[0]), float(returns[-1])
    return first_reaching(checkpoints, returns, r0 + fraction * (r1 - r0))


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """The graph learner and RBF Q-learning, for one seed."""
    task = make_task("puddle-dynamic-2d")
    acc = np.full(2, task.max_force / task.mass)
    ctrl = BangBangController(acc, task.dt, task.mass, task.max_speed)
    cfg = dataclasses.replace(DYNAMIC_ASG, greedy_edges=str(config["greedy_edges"]))
    agent = GraphAgent(task, ctrl, cfg, rng=seed)
    lo, hi = task.state_bounds
    n_p, n_v = (int(c) for c in config["rbf_centers"])
    rbf = RbfAgent(task, RbfFeatures(lo, hi, (n_p, n_p, n_v, n_v)),
                   grid_actions(*task.control_bounds), rng=seed + 1)
    checkpoints = [float(t) for t in config["checkpoints"]]
    curves = {"asg": learning_curve(agent, checkpoints), "rbf": learning_curve(rbf, checkpoints)}
    rec: dict[str, Any] = {
        "checkpoints": checkpoints, "curves": curves, "nodes_asg": agent.graph.n_nodes,
        "nodes": agent.graph.states.tolist(),
        "trajectory": greedy_trajectory(agent).tolist(), "metrics": {},
    }
    for m in LEARNERS:
        rec["metrics"][f"final_return_{m}"] = float(curves[m][-1])
        rec["metrics"][f"training_time_to_90pct_{m}"] = time_to_fraction(checkpoints, curves[m])
    return rec


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Means over the trials (see the module docstring)."""
    out: dict[str, Any] = {}
    for m in LEARNERS:
        out[f"final_return_{m}_mean"] = trial_mean(records, f"final_return_{m}")
    for m in LEARNERS:
        out[f"training_time_to_90pct_{m}"] = trial_mean(records, f"training_time_to_90pct_{m}")
    return out


register(
    Experiment(
        name="ch3-dynamic-puddle",
        description="adaptive state graphs vs RBF value functions on the 4-D dynamic puddle world",
        budgets={
            "smoke": {"trials": 1, "checkpoints": [10, 20, 30], "rbf_centers": [5, 3],
                      "greedy_edges": "experienced"},
            "default": {"trials": 2, "checkpoints": [50, 100, 200, 400, 800, 1500],
                        "rbf_centers": [10, 7], "greedy_edges": "experienced"},
            "paper": {"trials": 5,
                      "checkpoints": [50, 100, 200, 400, 800, 1500, 3000, 5000],
                      "rbf_centers": [20, 10], "greedy_edges": "experienced"},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=dynamic_puddle_figures,
        check_config=check_checkpoints,
        schema=SCHEMA,
        thesis_location="ch. 3.5.3 (Fig. 3.8)",
    )
)
