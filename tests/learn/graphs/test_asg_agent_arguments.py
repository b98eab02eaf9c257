"""The graph agent's pieces on hand-built graphs: the refinement score ``sigma_opt = R^S + V``
(Sec. 3.3.2), the greedy path where no action is left, and the confidence probabilities at
their boundaries (Sec. 3.4). Values by hand to 1e-12; seed 0.
"""

from __future__ import annotations

import numpy as np
import pytest

import ocskills.learn.graphs.agent as agent_module
from ocskills.control.local import StraightLineController
from ocskills.core.types import FloatArray, IntArray
from ocskills.learn.graphs import GOAL, START, AsgConfig, GraphAgent
from ocskills.learn.graphs.reward_prediction import confidence_probabilities
from ocskills.tasks import make_task


def _agent(config: AsgConfig | None = None) -> GraphAgent:
    task = make_task("puddle-static", puddles=())
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt), config, rng=0)
    agent.queue.items.clear()
    agent._dirty = True
    return agent


def test_refinement_selects_by_reward_from_start_plus_value(
    monkeypatch: pytest.MonkeyPatch,
) -> None:
    # S -> a (-1), a -> G (-2), S -> b (-0.5), b -> G (-4), r^goal = 10, gamma = 1:
    # R^S = (0, -1, -3, -0.5) for (S, G, a, b) and V = (7, 10, 8, 6): sigma_opt = R^S + V
    agent = _agent(AsgConfig(nodes_per_refinement=1))
    g = agent.graph
    a, b = g.add_node(np.array([0.5, 0.2])), g.add_node(np.array([0.2, 0.5]))
    g.add_edge(START, a, 1.0, -1.0, 0.1)
    g.add_edge(a, GOAL, 1.0, -2.0, 0.1)
    g.add_edge(START, b, 1.0, -0.5, 0.1)
    g.add_edge(b, GOAL, 1.0, -4.0, 0.1)
    agent.phase = "refine"
    seen: list[FloatArray] = []

    def spy(score: FloatArray, degree: IntArray, temperature: float) -> FloatArray:
        seen.append(score.copy())
        return np.zeros(score.size)  # select nothing

    monkeypatch.setattr(agent_module, "selection_probabilities", spy)
    assert agent.refine() == 0
    np.testing.assert_allclose(seen[0], [0 + 7, -3 + 10, -1 + 8, -0.5 + 6], atol=1e-12)


def test_greedy_path_without_any_edge_is_the_start() -> None:
    agent = _agent()
    assert agent.greedy_path() == [START]
    assert agent.greedy_path_on_live_edges() == [START]
    n = agent.graph.add_node(np.array([0.5, 0.5]))
    agent.graph.add_edge(START, n, 0.5, -0.5, 0.1)  # a dead end: no value, no action
    agent._dirty = True
    assert agent.greedy_path() == [START]


def test_confidence_probabilities_at_their_boundaries() -> None:
    # one visited edge: it is the only choice (P = 1); no edge: an empty distribution
    np.testing.assert_array_equal(confidence_probabilities(np.array([0.3]), np.array([True])),
                                  [1.0])
    np.testing.assert_array_equal(confidence_probabilities(np.array([0.3]), np.array([False])),
                                  [1.0])
    assert confidence_probabilities(np.zeros(0), np.zeros(0, dtype=bool)).shape == (0,)
