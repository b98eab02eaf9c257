"""``ch3-reward-prediction``: the speed-up of reward prediction on a fixed graph (Fig. 3.3).

Thesis Sec. 3.4.2. One trial samples ``n_nodes`` states uniformly over the maze puddle world
(outside the goal disc) and learns on the graph over them twice, with and without reward
prediction (:class:`~ocskills.learn.graphs.fixed_graph.FixedGraphAgent`: no exploration, no
refinement, the edges' rewards initialized to the local controller's time cost). After every
episode the greedy policy's return is measured; the graph's optimum is the value of the start
with every edge's experienced reward (:func:`~ocskills.learn.graphs.fixed_graph.optimal_return`,
every edge executed once).

Metrics: ``edges_visited_fraction_with`` / ``_without``, the fraction of the graph's edges
traversed when the greedy return first comes within ``optimal_tolerance`` (relative) of the
optimum (mean over the trials; ``None`` if no trial gets there within ``max_episodes``), and
``return_with`` / ``return_without``, the greedy return at that episode (at the last one if it
never gets there).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from typing import Any

import numpy as np

from ocskills.control.local import StraightLineController
from ocskills.core.seeding import make_rng
from ocskills.core.types import FloatArray
from ocskills.experiments.ch03_graphs.figures import reward_prediction_figures
from ocskills.experiments.framework.experiment import Experiment
from ocskills.experiments.framework.registry import register
from ocskills.experiments.framework.results import trial_mean
from ocskills.experiments.framework.schema import Count, Flag, Number, Schema
from ocskills.learn.graphs import AsgConfig, PredictionConfig
from ocskills.learn.graphs.fixed_graph import (
    FixedGraphAgent,
    edge_outcomes,
    greedy_return,
    optimal_return,
)
from ocskills.tasks import make_task
from ocskills.tasks.puddle_static import StaticPuddleWorld

#: Budget values by content: nodes, the neighborhood radius, the episode bound, the tolerance.
SCHEMA: Schema = {
    "n_nodes": Count(10, 5000),
    "connect_radius": Number(positive=True, maximum=1.5),
    "max_episodes": Count(1, 100_000),
    "optimal_tolerance": Number(0.0, 1.0),
    "epsilon": Number(0.0, 1.0),
    "prediction_radius": Number(positive=True, maximum=1.5),
    "max_angle_deg": Number(positive=True, maximum=180.0),
    "beta": Number(0.0, 100.0),
    "initial_weight": Number(positive=True, maximum=100.0),
    "confidence_exploration": Flag(),
}

VARIANTS = {"with": True, "without": False}

#: Sec. 3.4's parameters (not given in the thesis; README): neighborhoods of half the
#: connection radius at 600 nodes, 45 degrees, ``beta`` 2, ``w_0`` 0.1.
PREDICTION = {"prediction_radius": 0.05, "max_angle_deg": 45.0, "beta": 2.0,
              "initial_weight": 0.1, "confidence_exploration": False}
#: At ``smoke`` (150 nodes, edges up to 0.15): again half the connection radius.
PREDICTION_SMOKE = {**PREDICTION, "prediction_radius": 0.075}


def sample_nodes(task: StaticPuddleWorld, n: int, rng: np.random.Generator) -> FloatArray:
    """``n`` positions uniform on the unit square outside the goal disc, shape (n, 2)."""
    out = np.zeros((0, 2))
    while out.shape[0] < n:
        x = rng.uniform(0.0, 1.0, (2 * n, 2))
        keep = np.linalg.norm(x - np.asarray(task.goal), axis=1) > task.goal_radius
        out = np.vstack([out, x[keep]])
    return out[:n]


def agent_config(config: Mapping[str, Any], prediction: bool) -> AsgConfig:
    """The learner's options from a budget: neighborhoods, ``epsilon`` and Sec. 3.4's parameters.

    ``prediction_radius`` is both ``eps_s`` and ``eps_t``, ``max_angle_deg`` the angle exclusion
    [deg], ``beta`` and ``initial_weight`` (``w_0``) those of the time-similarity and confidence
    weights; ``confidence_exploration`` lets the random actions favor edges of low confidence.
    """
    radius = float(config["prediction_radius"])
    pred = PredictionConfig(start_radius=radius, target_radius=radius,
                            beta=float(config["beta"]),
                            max_angle=math.radians(float(config["max_angle_deg"])),
                            initial_weight=float(config["initial_weight"]))
    return AsgConfig(connect_radius=float(config["connect_radius"]),
                     epsilon=float(config["epsilon"]),
                     confidence_exploration=bool(config["confidence_exploration"]),
                     use_prediction=prediction, prediction=pred)


def _learn(
    task: StaticPuddleWorld, nodes: FloatArray, config: Mapping[str, Any], prediction: bool,
    seed: int,
) -> dict[str, Any]:
    """Greedy episodes on the fixed graph until the greedy return is optimal (module docstring)."""
    cfg = agent_config(config, prediction)
    ctrl = StraightLineController(np.ones(2) * task.max_speed, task.dt)
    agent = FixedGraphAgent(task, ctrl, nodes, cfg, rng=seed)
    outcomes = edge_outcomes(agent)
    optimum = optimal_return(agent, outcomes)
    tol = float(config["optimal_tolerance"]) * abs(optimum)
    fractions, returns = [], []
    reached: int | None = None
    for k in range(int(config["max_episodes"])):
        agent.run_episode()
        fractions.append(agent.visited_fraction)
        returns.append(greedy_return(agent, outcomes))
        if returns[-1] >= optimum - tol:
            reached = k
            break
    return {"optimum": optimum, "fractions": fractions, "returns": returns,
            "optimal_episode": reached, "n_edges": agent.graph.n_edges,
            "nodes": agent.graph.states.tolist(),
            "path": agent.graph.states[agent.greedy_path()].tolist()}


def run_trial(config: Mapping[str, Any], trial_index: int, seed: int) -> dict[str, Any]:
    """Both variants on the same uniformly sampled nodes, for one seed."""
    task = make_task("puddle-static")
    nodes = sample_nodes(task, int(config["n_nodes"]), make_rng(seed))
    rec: dict[str, Any] = {"metrics": {}}
    for name, prediction in VARIANTS.items():
        run = _learn(task, nodes, config, prediction, seed)
        rec[name] = run
        done = run["optimal_episode"] is not None
        rec["metrics"][f"edges_visited_fraction_{name}"] = (
            float(run["fractions"][-1]) if done else None)
        rec["metrics"][f"return_{name}"] = float(run["returns"][-1])
    return rec


def aggregate(records: Sequence[Mapping[str, Any]], config: Mapping[str, Any]) -> dict[str, Any]:
    """Means over the trials (see the module docstring)."""
    return {f"{m}_{v}": trial_mean(records, f"{m}_{v}")
            for v in VARIANTS for m in ("edges_visited_fraction", "return")}


#: The budgets of ``ch3-reward-prediction``.
EXPERIMENT_BUDGETS: dict[str, dict[str, Any]] = {
    "smoke": {"trials": 1, "n_nodes": 150, "connect_radius": 0.15, "max_episodes": 300,
              "optimal_tolerance": 0.01, "epsilon": 0.05, **PREDICTION_SMOKE},
    "default": {"trials": 4, "n_nodes": 600, "connect_radius": 0.1, "max_episodes": 3000,
                "optimal_tolerance": 0.01, "epsilon": 0.05, **PREDICTION},
    "paper": {"trials": 5, "n_nodes": 600, "connect_radius": 0.1, "max_episodes": 10000,
              "optimal_tolerance": 0.01, "epsilon": 0.05, **PREDICTION},
}

register(
    Experiment(
        name="ch3-reward-prediction",
        description="reward prediction on a graph of uniformly sampled nodes (puddle world)",
        budgets=EXPERIMENT_BUDGETS,
        run_trial=run_trial,
        aggregate=aggregate,
        make_figures=reward_prediction_figures,
        schema=SCHEMA,
        reference={"edges_visited_fraction_with": "~0.5 x edges_visited_fraction_without"},
        thesis_location="ch. 3.4.2 (Fig. 3.3)",
    )
)
