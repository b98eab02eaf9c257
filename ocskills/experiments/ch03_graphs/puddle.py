"""``ch3-puddle``: adaptive state graphs vs prioritized sweeping on the static puddle world.

Thesis Sec. 3.5.1, Figs. 3.4 and 3.5. One trial (one seed of every learner) trains the graph
learner (:class:`~ocskills.learn.graphs.GraphAgent`, straight-line local controllers) and
prioritized sweeping on grids of ``n x n`` cells (8 compass moves at full speed, each held for
about one cell width) on the maze puddle world; at every checkpoint of training time (simulated
interaction seconds) the greedy policy's return is measured without learning. Snapshots of the
graph (nodes and greedy path) at ``snapshot_times`` give the three stages of Fig. 3.4.

Metrics: ``final_return_asg_mean``, ``final_return_ps<n>_mean`` (greedy return at the last
checkpoint, mean over trials), ``nodes_asg`` (final node count, mean) and
``training_time_to_ps<n>_final_asg``: the first checkpoint at which the graph learner's greedy
return reaches prioritized sweeping's final return on the ``n x n`` grid (mean over the trials;
``None`` if it never does).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import ConfigError
from ocskills.experiments.ch03_graphs.curves import (
    check_checkpoints,
    first_reaching,
    learning_curve,
)
from ocskills.experiments.ch03_graphs.figures import make_figures
from ocskills.experiments.ch03_graphs.snapshots import graph_snapshot
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.results import trial_mean as _mean
from ocskills.experiments.framework.schema import Count, ListOf, Number, Schema
from ocskills.learn.graphs import AsgConfig, GraphAgent
from ocskills.learn.value.prioritized_sweeping import Grid, GridAgent, grid_actions
from ocskills.tasks import make_task
from ocskills.tasks.puddle_static import StaticPuddleWorld

#: Budget values by content: training times [s] of interaction, grid sizes n (n x n cells).
SCHEMA: Schema = {
    "checkpoints": ListOf(Number(positive=True, maximum=1e6), min_len=1, max_len=100),
    "snapshot_times": ListOf(Number(positive=True, maximum=1e6), max_len=10),
    "grids": ListOf(Count(2, 500), max_len=10),
}


def check_config(config: Mapping[str, Any]) -> None:
    """Checkpoints strictly increasing; every snapshot within the training time."""
    check_checkpoints(config)
    times = [float(t) for t in config["checkpoints"]]
    late = [t for t in config["snapshot_times"] if float(t) > times[-1]]
    if late:
        raise ConfigError(f"snapshot_times must not exceed the last checkpoint {times[-1]:g} s, "
                          f"got {late[0]!r}")


def _asg_run(task: StaticPuddleWorld, config: Mapping[str, Any], seed: int) -> dict[str, Any]:
    agent = GraphAgent(task, StraightLineController(np.ones(2) * task.max_speed, task.dt),
                       AsgConfig(**config.get("asg", {})), rng=seed)
    snaps: list[dict[str, Any]] = []
    snap_times = sorted(float(t) for t in config["snapshot_times"])

    def snapshot() -> None:
        while snap_times and agent.training_time >= snap_times[0]:
            snap_times.pop(0)
            snaps.append(graph_snapshot(agent))

    returns = learning_curve(agent, config["checkpoints"], snapshot)
    return {"returns": returns, "nodes": agent.graph.n_nodes, "snapshots": snaps,
            "exploration_end": agent.exploration_end}


def _ps_run(task: StaticPuddleWorld, n: int, config: Mapping[str, Any], seed: int) -> list[float]:
    lo, hi = task.state_bounds
    steps = max(1, round((1.0 / n) / (task.max_speed * task.dt)))
    agent = GridAgent(task, Grid(lo, hi, (n, n)), grid_actions(*task.control_bounds),
                      action_steps=steps, rng=seed, **config.get("ps", {}))
    return learning_curve(agent, config["checkpoints"])


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """The graph learner and prioritized sweeping per grid size, for one seed."""
    task = make_task("puddle-static")
    asg = _asg_run(task, config, seed)
    rec: dict[str, Any] = {"checkpoints": [float(t) for t in config["checkpoints"]],
                           "asg": asg, "ps": {}, "metrics": {}}
    m = rec["metrics"]
    m["final_return_asg"] = float(asg["returns"][-1])
    m["nodes_asg"] = float(asg["nodes"])
    for n in config["grids"]:
        curve = _ps_run(task, int(n), config, seed + int(n))
        rec["ps"][str(n)] = curve
        m[f"final_return_ps{n}"] = float(curve[-1])
        m[f"training_time_to_ps{n}_final_asg"] = first_reaching(
            rec["checkpoints"], asg["returns"], curve[-1])
    return rec


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Means over the trials (see the module docstring; ``None`` where no trial has a value)."""
    out: dict[str, Any] = {
        "final_return_asg_mean": _mean(records, "final_return_asg"),
        "nodes_asg": _mean(records, "nodes_asg"),
    }
    for n in config["grids"]:
        out[f"final_return_ps{n}_mean"] = _mean(records, f"final_return_ps{n}")
        out[f"training_time_to_ps{n}_final_asg"] = _mean(
            records, f"training_time_to_ps{n}_final_asg")
    return out


register(
    Experiment(
        name="ch3-puddle",
        description="adaptive state graphs vs prioritized sweeping on the static puddle world",
        budgets={
            "smoke": {"trials": 1, "checkpoints": [20, 40, 60], "snapshot_times": [20, 40, 60],
                      "grids": [10]},
            "default": {"trials": 2, "checkpoints": [50, 100, 200, 400, 800, 1500],
                        "snapshot_times": [100, 400, 1500], "grids": [10, 20, 30, 50]},
            "paper": {"trials": 5,
                      "checkpoints": [50, 100, 200, 400, 700, 1000, 1500, 2000, 3000],
                      "snapshot_times": [100, 700, 3000], "grids": [10, 20, 30, 40, 50]},
        },
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=make_figures,
        check_config=check_config,
        schema=SCHEMA,
        thesis_location="ch. 3.5.1 (Figs. 3.4, 3.5)",
    )
)
