"""What the chapter 3 figures draw of a graph learner: nodes, greedy path, greedy trajectory."""

from __future__ import annotations

from typing import Any

import numpy as np

from ocskills.core.types import FloatArray
from ocskills.learn.graphs import GOAL, GraphAgent


def graph_snapshot(agent: GraphAgent) -> dict[str, Any]:
    """JSON-able snapshot: training time [s], phase, node states, greedy path's node states."""
    g = agent.graph
    path = agent.greedy_path()
    return {"training_time": agent.training_time, "phase": agent.phase,
            "nodes": g.states.tolist(), "path": g.states[path].tolist(),
            "reaches_goal": path[-1] == GOAL}


def greedy_trajectory(agent: GraphAgent) -> FloatArray:
    """States of the greedy path executed edge by edge in the environment, shape (n, n_x).

    Each edge's local plan runs from the state where the previous one ended (the agent and its
    graph are not changed); the trajectory stops at the goal region or after the task's horizon.
    """
    task, g = agent.task, agent.graph
    lo, hi = task.control_bounds
    x = agent.start.copy()
    states = [x]
    path = agent.greedy_path()
    for j in path[1:]:
        plan = agent.controller.plan(x, g.states[j])
        if plan is None:
            break
        for k, u in enumerate(plan.controls):
            x = np.asarray(task.transition(x, np.clip(u, lo, hi), k), dtype=np.float64)
            states.append(x)
            if task.terminated(x) or len(states) > task.horizon:
                return np.array(states)
    return np.array(states)
