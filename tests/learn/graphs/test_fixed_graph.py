"""The graph learner on a fixed node set: its optimum, its greedy return, no growth."""

from __future__ import annotations

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.core.exceptions import BoundsError
from ocskills.learn.graphs import AsgConfig
from ocskills.learn.graphs.fixed_graph import (
    FixedGraphAgent,
    edge_outcomes,
    greedy_return,
    optimal_return,
)
from ocskills.tasks import make_task
from ocskills.tasks.puddle_static import StaticPuddleWorld


def _agent(task: StaticPuddleWorld, prediction: bool, seed: int = 0) -> FixedGraphAgent:
    nodes = np.random.default_rng(seed).uniform(0.05, 0.85, (40, 2))
    cfg = AsgConfig(connect_radius=0.3, epsilon=0.0, use_prediction=prediction)
    return FixedGraphAgent(task, StraightLineController(np.ones(2), task.dt), nodes, cfg, rng=seed)


def test_without_puddles_the_time_estimates_are_exact_and_greedy_is_optimal() -> None:
    # seed 0; no puddles: every edge costs its duration, which is the controller's estimate,
    # so the untrained greedy policy is already optimal (round-off tolerance 1e-9)
    task = make_task("puddle-static", puddles=())
    agent = _agent(task, prediction=True)
    out = edge_outcomes(agent)
    best = optimal_return(agent, out)
    assert np.isfinite(best)
    # (0.1, 0.1) to the goal disc around (0.9, 0.9) at speed 1 per axis takes >= 0.74 s
    assert best <= -0.74
    assert greedy_return(agent, out) == pytest.approx(best, abs=1e-9)
    assert agent.visited_fraction == 0.0


def test_optimistic_learning_reaches_the_optimum_and_adds_no_nodes() -> None:
    # seed 0; puddles only add cost, so the time estimates are optimistic and greedy learning
    # without prediction must end at the graph's optimum (exact, 1e-9) within 200 episodes
    task = make_task("puddle-static")
    agent = _agent(task, prediction=False)
    n_nodes = agent.graph.n_nodes
    out = edge_outcomes(agent)
    best = optimal_return(agent, out)
    first = greedy_return(agent, out)
    for _ in range(200):
        agent.run_episode()
        if greedy_return(agent, out) >= best - 1e-9:
            break
    assert greedy_return(agent, out) == pytest.approx(best, abs=1e-9)
    assert first < best - 1e-3  # the maze's puddles made the untrained policy worse
    assert 0.0 < agent.visited_fraction < 1.0
    assert agent.graph.n_nodes == n_nodes == 42
    assert agent.phase == "fixed"


def test_nodes_outside_the_state_bounds_are_refused() -> None:
    task = make_task("puddle-static")
    with pytest.raises(BoundsError, match=r"nodes\[1\]"):
        FixedGraphAgent(task, StraightLineController(np.ones(2), task.dt),
                        np.array([[0.5, 0.5], [1.5, 0.5]]))
