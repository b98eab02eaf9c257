"""The graph agent's acting steps on hand-built graphs (thesis Sec. 3.2.2, 3.3.1).

The static puddle world without puddles (``x' = x + dt u``, ``dt = 0.05`` s, ``|u_i| <= 1``,
reward ``-dt`` per step, goal disc of radius 0.06 at (0.9, 0.9)) and the straight-line local
controller, so every traversal is known by hand: ``n`` steps of ``u`` from ``x`` end at
``x + 0.05 n u`` with reward ``-0.05 n``. Positions and rewards to 1e-12; seed 0.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np
import pytest

from ocskills.control.local import StraightLineController
from ocskills.core.types import FloatArray
from ocskills.learn.graphs import GOAL, START, AsgConfig, GraphAgent
from ocskills.learn.graphs.environment import Traversal, execute_controls
from ocskills.learn.graphs.exploration import Candidate
from ocskills.tasks import make_task
from ocskills.tasks.puddle_static import StaticPuddleWorld


@dataclass(eq=False)
class HeldWorld(StaticPuddleWorld):
    """The empty world, but a step that would end right of ``x = 0.4`` leaves the state."""

    def transition(self, x: FloatArray, u: FloatArray, t: int) -> FloatArray:
        nxt = super().transition(x, u, t)
        return x.copy() if nxt[0] > 0.4 + 1e-9 else nxt


def _agent(task: StaticPuddleWorld | None = None, max_steps: int = 1000,
           **cfg: Any) -> GraphAgent:
    task = make_task("puddle-static", puddles=()) if task is None else task
    agent = GraphAgent(task, StraightLineController(np.ones(2), task.dt, max_steps),
                       AsgConfig(**cfg), rng=0)
    agent.queue.items.clear()
    agent._dirty = True
    return agent


def _steps(u: tuple[float, float], n: int) -> FloatArray:
    return np.tile(np.asarray(u, dtype=np.float64), (n, 1))


def _edge_from_start(agent: GraphAgent, x: tuple[float, float], t: float) -> tuple[int, int]:
    """A new node at ``x`` and a predicted edge ``x^S -> x`` of time ``t`` and reward ``-t``."""
    n = agent.graph.add_node(np.array(x))
    return n, agent.graph.add_edge(START, n, t, -t, 0.1)


def _cand(agent: GraphAgent, parent: int, controls: FloatArray, score: float) -> None:
    x = agent.graph.states[parent] + agent.task.dt * controls.sum(axis=0)
    agent.queue.items.append(Candidate(x, parent, controls, -0.05 * len(controls), score))
    agent._dirty = True


# -- arriving and recording ----------------------------------------------------------------
def test_arrival_within_the_tolerance_is_the_node_itself() -> None:
    # arrival_tolerance 0.25, node at (0.5, 0.5): at distance 0.25 exactly (binary) it is that
    # node, farther a new node
    agent = _agent(arrival_tolerance=0.25)
    n = agent.graph.add_node(np.array([0.5, 0.5]))
    assert agent._arrive(np.array([0.75, 0.5])) == n and agent.graph.n_nodes == 3
    assert agent._arrive(np.array([0.5, 0.75 + 2.0**-20])) == 3 and agent.graph.n_nodes == 4


def test_record_adds_an_experienced_edge_and_replans_on_surprise() -> None:
    agent = _agent()
    g = agent.graph
    n = g.add_node(np.array([0.5, 0.5]))
    agent._record(START, n, Traversal(np.array([0.5, 0.5]), -0.5, 0.0, False))
    e = g.find_edge(START, n)
    assert e is not None and g.visited[e] and g.weight[e] == 1.0
    assert g.reward[e] == -0.5 and g.time[e] == 1e-9  # no zero-time edge
    g.add_edge(n, GOAL, 0.5, -0.5, 0.1)
    agent._dirty = True
    v0 = agent.plan().values[START]
    assert v0 == pytest.approx(-1.0 + 10.0, abs=1e-12)
    # within replan_tolerance (1e-6) of the known reward: the values are not recomputed
    agent._record(START, n, Traversal(np.array([0.5, 0.5]), -0.5 - 5e-7, 0.5, False))
    assert agent.plan().values[START] == v0
    agent._record(START, n, Traversal(np.array([0.5, 0.5]), -0.75, 0.5, False))
    assert agent.plan().values[START] == pytest.approx(-1.25 + 10.0, abs=1e-12)


def test_a_change_of_exactly_the_replan_tolerance_is_no_surprise() -> None:
    # replan_tolerance 0.25, rewards -0.5 then -0.75 (binary exact): not re-planned
    agent = _agent(replan_tolerance=0.25)
    g = agent.graph
    n = g.add_node(np.array([0.5, 0.5]))
    g.add_edge(n, GOAL, 0.5, -0.5, 0.1)
    agent._record(START, n, Traversal(np.array([0.5, 0.5]), -0.5, 0.5, False))
    v0 = agent.plan().values[START]
    agent._record(START, n, Traversal(np.array([0.5, 0.5]), -0.75, 0.5, False))
    assert agent.plan().values[START] == v0 == -1.0 + 10.0


def test_record_uses_the_configured_experience_update() -> None:
    agent = _agent(experience_update="mean")
    g = agent.graph
    n = g.add_node(np.array([0.5, 0.5]))
    agent._record(START, n, Traversal(np.array([0.5, 0.5]), -0.5, 0.5, False))
    agent._record(START, n, Traversal(np.array([0.5, 0.5]), -1.0, 1.0, False))
    e = g.find_edge(START, n)
    assert e is not None and g.reward[e] == -0.75 and g.time[e] == 0.75


@pytest.mark.parametrize("use_prediction", [True, False])
def test_record_propagates_the_experience_to_unvisited_edges(use_prediction: bool) -> None:
    # case (a) of Fig. 3.2: an unvisited edge from near x^S to near n gets the experienced
    # reward -2 with the time-similarity weight 1 (same time): (0.1 (-0.5) + 1 (-2)) / 1.1
    agent = _agent(use_prediction=use_prediction)
    g = agent.graph
    n = g.add_node(np.array([0.5, 0.1]))
    a, b = g.add_node(np.array([0.15, 0.1])), g.add_node(np.array([0.55, 0.1]))
    other = g.add_edge(a, b, 0.5, -0.5, 0.1)
    agent._record(START, n, Traversal(np.array([0.5, 0.1]), -2.0, 0.5, False))
    expected = (0.1 * -0.5 + 1.0 * -2.0) / 1.1 if use_prediction else -0.5
    assert g.reward[other] == pytest.approx(expected, abs=1e-12)
    assert not g.visited[other]


# -- taking an edge --------------------------------------------------------------------------
def test_take_edge_that_arrives_records_it() -> None:
    agent = _agent()
    g = agent.graph
    n, e = _edge_from_start(agent, (0.3, 0.1), 0.2)
    node, x, trav = agent._take_edge(START, e, agent.start, 100)
    assert node == n and not trav.terminated
    np.testing.assert_allclose(x, [0.3, 0.1], atol=1e-12)
    assert trav.time == pytest.approx(0.2, abs=1e-12) and g.visited[e]
    assert g.reward[e] == pytest.approx(-0.2, abs=1e-12)
    assert agent.training_time == pytest.approx(0.2, abs=1e-12) and agent.n_traversals == 1
    back = g.add_edge(n, START, 0.2, -0.2, 0.1)
    node, _, _ = agent._take_edge(n, back, x, 100)
    assert node == START and agent.n_traversals == 2
    assert agent.training_time == pytest.approx(0.4, abs=1e-12)


def test_take_edge_into_the_goal_region() -> None:
    # to a node just beyond the goal center: the goal disc is entered on the way (16 steps)
    agent = _agent()
    g = agent.graph
    n, e = _edge_from_start(agent, (0.95, 0.95), 0.85)
    node, x, trav = agent._take_edge(START, e, agent.start, 100)
    assert node == GOAL and trav.terminated
    np.testing.assert_allclose(x, [0.9, 0.9], atol=1e-12)
    to_goal = g.find_edge(START, GOAL)
    assert to_goal is not None and g.visited[to_goal]
    assert g.reward[to_goal] == pytest.approx(-0.8, abs=1e-12) and not g.visited[e]


def test_take_edge_without_a_plan_deletes_it() -> None:
    agent = _agent(max_steps=3)  # the controller connects at most 3 steps (0.15 per axis)
    g = agent.graph
    n, e = _edge_from_start(agent, (0.5, 0.1), 0.4)
    agent.plan()
    node, x, trav = agent._take_edge(START, e, agent.start, 100)
    assert node == START and not g.alive[e]
    np.testing.assert_array_equal(x, agent.start)
    np.testing.assert_array_equal(trav.final_state, agent.start)
    assert (trav.reward, trav.time) == (0.0, 0.0) and trav.terminated is False
    assert agent.n_traversals == 0 and agent.plan().action[START] == -1  # re-planned


def test_take_edge_cut_by_the_horizon_keeps_it() -> None:
    agent = _agent()
    g = agent.graph
    n, e = _edge_from_start(agent, (0.5, 0.1), 0.4)
    node, x, trav = agent._take_edge(START, e, agent.start, 3)  # 3 of the 8 steps
    assert node == START and g.alive[e] and not g.visited[e]
    np.testing.assert_allclose(x, [0.25, 0.1], atol=1e-12)
    assert trav.time == pytest.approx(0.15, abs=1e-12) and g.n_nodes == 3


def test_a_blocked_edge_is_deleted_and_the_stop_becomes_a_node() -> None:
    # HeldWorld stops at x = 0.4: of 8 steps to (0.5, 0.1), 6 move; the stop (0.4, 0.1) is a
    # new node with the experienced edge x^S -> stop (all 8 steps: reward -0.4, 0.4 s)
    agent = _agent(HeldWorld(puddles=()))
    g = agent.graph
    n, e = _edge_from_start(agent, (0.5, 0.1), 0.4)
    node, x, trav = agent._take_edge(START, e, agent.start, 8)  # the horizon allows all 8
    assert not g.alive[e] and node == 3
    np.testing.assert_allclose(x, [0.4, 0.1], atol=1e-12)
    np.testing.assert_allclose(g.states[node], [0.4, 0.1], atol=1e-12)
    stop = g.find_edge(START, node)
    assert stop is not None and g.visited[stop]
    assert g.reward[stop] == pytest.approx(-0.4, abs=1e-12)
    assert g.time[stop] == pytest.approx(0.4, abs=1e-12)


def test_a_blocked_edge_that_ends_at_its_start_records_nothing() -> None:
    # from (0.4, 0.1) every step right is held: the agent stays at its node, no self loop
    agent = _agent(HeldWorld(puddles=()))
    g = agent.graph
    i = g.add_node(np.array([0.4, 0.1]))
    n = g.add_node(np.array([0.5, 0.1]))
    e = g.add_edge(i, n, 0.1, -0.1, 0.1)
    g.add_edge(n, GOAL, 0.5, -0.5, 0.1)
    assert agent.plan().action[i] == e
    node, x, _ = agent._take_edge(i, e, g.states[i].copy(), 100)
    assert agent.plan().action[i] == -1  # re-planned without the deleted edge
    assert node == i and not g.alive[e] and g.n_edges == 1 and g.n_nodes == 4
    np.testing.assert_array_equal(x, [0.4, 0.1])


# -- taking an exploration edge ------------------------------------------------------------
def test_take_exit_pops_the_selected_candidate_and_explores_from_where_it_ended() -> None:
    # two candidates of x^S; the better one (index 1 of the queue) is exploration edge 0
    agent = _agent()
    g = agent.graph
    _cand(agent, START, _steps((0.0, 1.0), 3), 1.0)
    _cand(agent, START, _steps((1.0, 0.0), 3), 5.0)
    assert agent.plan().action[START] == -2
    assert list(agent._exits) == [1, 0]
    node, x, trav = agent._take_exit(0, agent.start, 100)
    np.testing.assert_allclose(x, [0.25, 0.1], atol=1e-12)
    assert node == 2 and trav.time == pytest.approx(0.15, abs=1e-12)
    assert agent.queue.items[0].controls[0, 1] == 1.0  # the other one is left first
    e = g.find_edge(START, node)
    assert e is not None and g.visited[e]
    assert node in agent.visited_nodes
    assert any(c.parent == node for c in agent.queue.items)  # its successor candidates


def test_take_exit_stops_at_max_steps_and_into_the_goal() -> None:
    agent = _agent()
    _cand(agent, START, _steps((1.0, 1.0), 20), 5.0)  # 16 steps reach the goal disc
    agent.plan()
    node, x, trav = agent._take_exit(0, agent.start, 100)
    assert node == GOAL and trav.terminated and trav.time == pytest.approx(0.8, abs=1e-12)
    e = agent.graph.find_edge(START, GOAL)
    assert e is not None and agent.graph.visited[e]
    # the values are re-planned: the exploration edge is gone, the new edge is the action
    assert agent.plan().action[START] == e
    agent2 = _agent()
    _cand(agent2, START, _steps((1.0, 1.0), 20), 5.0)
    agent2.plan()
    node, x, trav = agent2._take_exit(0, agent2.start, 2)  # the horizon leaves 2 steps
    np.testing.assert_allclose(x, [0.2, 0.2], atol=1e-12)
    assert node == 2 and trav.time == pytest.approx(0.1, abs=1e-12)


def test_take_exit_back_to_its_parent_records_nothing() -> None:
    agent = _agent()
    _cand(agent, START, np.zeros((2, 2)), 5.0)  # holds still: ends at x^S
    agent.plan()
    node, x, _ = agent._take_exit(0, agent.start, 100)
    assert node == START and agent.graph.n_edges == 0 and len(agent.queue) == 0
    assert agent.plan().action[START] == -1  # re-planned without the popped candidate


def test_an_edge_found_into_the_goal_region_is_planned_with() -> None:
    # x^S -> n (n beyond the goal center, -0.85) -> x^G (-0.05): V(x^S) = 9.1 on clean values.
    # Traversing x^S -> n enters the goal disc after 16 steps: the new edge x^S -> x^G (-0.8)
    # must be in the next values (9.2); "values are re-planned whenever nodes, edges ... arrive"
    agent = _agent()
    g = agent.graph
    n, e = _edge_from_start(agent, (0.95, 0.95), 0.85)
    g.add_edge(n, GOAL, 0.05, -0.05, 0.1)
    assert agent.plan().values[START] == pytest.approx(9.1, abs=1e-12)
    node, _, _ = agent._take_edge(START, e, agent.start, 100)
    new = g.find_edge(START, GOAL)
    assert node == GOAL and new is not None
    assert agent.plan().values[START] == pytest.approx(9.2, abs=1e-12)
    assert agent.plan().action[START] == new


def test_an_execution_ending_exactly_at_the_arrival_tolerance_arrives() -> None:
    # HeldWorld stops the edge x^S -> (0.5, 0.1) at x = 0.4; with arrival_tolerance set to
    # that distance (0.1 up to round-off) the traversal counts as arrived and is recorded
    task = HeldWorld(puddles=())
    probe = _agent(task)
    plan = probe.controller.plan(probe.start, np.array([0.5, 0.1]))
    assert plan is not None
    end = execute_controls(task, probe.start, plan.controls).final_state
    tol = probe.graph.distance(end, np.array([0.5, 0.1]))
    agent = _agent(task, arrival_tolerance=tol)
    g = agent.graph
    n, e = _edge_from_start(agent, (0.5, 0.1), 0.4)
    node, _, _ = agent._take_edge(START, e, agent.start, 100)
    assert node == n and g.alive[e] and g.visited[e]
